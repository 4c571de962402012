# SPDX-License-Identifier: BSD-3-Clause
"""Fixtures of the Python module's tests: the bundled real pair and spherenet_register's results on it.

Run with the module installed (scripts/test.sh does: pip install . into build/py-venv, then pytest).
spherenet_register is $SPHERENET_REGISTER or build/spherenet_register; without it the CLI comparisons
skip, except under SPHERENET_REQUIRE_DATA=1 (CI), where they fail.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

import spherenet

ROOT = Path(__file__).resolve().parents[2]
PAIR = ROOT / "examples" / "redkitchen"
SOURCE, TARGET = PAIR / "cloud_bin_6.ply", PAIR / "cloud_bin_5.ply"


@pytest.fixture(scope="session")
def pair():
    return spherenet.read_cloud(str(SOURCE)), spherenet.read_cloud(str(TARGET))


def register_cli() -> Path | None:
    path = Path(os.environ.get("SPHERENET_REGISTER", ROOT / "build" / "spherenet_register"))
    if path.is_file():
        return path
    if os.environ.get("SPHERENET_REQUIRE_DATA") == "1":
        pytest.fail(f"spherenet_register not found at {path} (SPHERENET_REQUIRE_DATA=1)")
    pytest.skip(f"spherenet_register not found at {path}")


@pytest.fixture(scope="session")
def cli_run(tmp_path_factory):
    """spherenet_register on the pair with some flags: its --output JSON and stdout (each run once)."""
    runs: dict[tuple[str, ...], tuple[dict, str]] = {}

    def run(*flags: str) -> tuple[dict, str]:
        if flags not in runs:
            out = tmp_path_factory.mktemp("cli") / "result.json"
            cmd = [str(register_cli()), str(SOURCE), str(TARGET), *flags, "--output", str(out)]
            done = subprocess.run(cmd, capture_output=True, text=True, check=True)
            runs[flags] = (json.loads(out.read_text()), done.stdout)
        return runs[flags]

    return run
