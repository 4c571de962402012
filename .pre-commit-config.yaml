# SPDX-License-Identifier: BSD-3-Clause
# Checks on every commit: `pre-commit install` once per clone (Debian: apt-get install pre-commit; ruff
# from PyPI: pip install ruff). Local hooks only: they call the tools installed on the machine, so nothing
# is downloaded and they work offline. CI runs the same format check (scripts/format.sh --check) and
# scripts/tidy.sh.
repos:
  - repo: local
    hooks:
      - id: clang-format
        name: clang-format (.clang-format)
        entry: clang-format -i
        language: system
        types_or: [c, c++]
        exclude: ^tests/fuzz/corpus/
      - id: ruff
        name: ruff (the Python under training/, scripts/, python/, tests/python/, examples/python/)
        entry: ruff check --force-exclude
        language: system
        types: [python]
        files: ^(training|scripts|python|tests/python|examples/python)/
