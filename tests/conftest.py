"""Fixtures shared by every test folder: running the command line in a fresh interpreter."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

_PROBE = """
import atexit, json, sys
_OUT = sys.argv[1]
def _dump():
    with open(_OUT, "w") as fh:
        json.dump(sorted(sys.modules), fh)
atexit.register(_dump)
sys.argv = ["contactlog", *sys.argv[2:]]
from contactlog.cli import main
main()
"""

CliModules = Callable[..., tuple[set[str], "subprocess.CompletedProcess[str]"]]


@pytest.fixture
def cli_modules(tmp_path: Path) -> CliModules:
    """`run(*args)`: `contactlog ARGS` in a fresh interpreter (this test process has imported
    everything already), returning the modules it imported (dotted names; each package's
    top-level name among them) and the process."""

    def run(*args: str) -> tuple[set[str], subprocess.CompletedProcess[str]]:
        out = tmp_path / "modules.json"
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE, str(out), *args],
            capture_output=True, text=True, cwd=tmp_path, check=False,
        )
        return set(json.loads(out.read_text())), proc

    return run
