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


class CliRun:
    """One spherenet_register run with --output, started at once; result() waits for it."""

    def __init__(self, out: Path, flags: tuple[str, ...]) -> None:
        self.out = out
        cmd = [str(register_cli()), str(SOURCE), str(TARGET), *flags, "--output", str(out)]
        self.process = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.done: tuple[dict, str] | None = None

    def result(self) -> tuple[dict, str]:
        """Its --output JSON and its stdout."""
        if self.done is None:
            stdout, _ = self.process.communicate()
            assert self.process.returncode == 0, stdout
            self.done = (json.loads(self.out.read_text()), stdout)
        return self.done


@pytest.fixture(scope="session")
def cli_start(tmp_path_factory):
    """spherenet_register on the pair with some flags, each set run once, in the background."""
    runs: dict[tuple[str, ...], CliRun] = {}

    def start(*flags: str) -> CliRun:
        if flags not in runs:
            runs[flags] = CliRun(tmp_path_factory.mktemp("cli") / "result.json", flags)
        return runs[flags]

    return start


@pytest.fixture(scope="session")
def cli_run(cli_start):
    """spherenet_register on the pair with some flags: its --output JSON and stdout."""
    return lambda *flags: cli_start(*flags).result()
