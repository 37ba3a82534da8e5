"""Start-up: `--version` and `--help` load none of the heavy libraries, commands only theirs.

Each case runs the command line in a fresh interpreter (the test process has imported
everything already) and lists the modules it imported.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from contactlog import native

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_logs" / "trot_anymal_b.mcap"

HEAVY = frozenset(
    {
        "matplotlib", "mcap", "numpy", "pandas", "pinocchio", "pyarrow", "pybullet",
        "pydantic", "rerun", "rosbags", "scipy", "yaml",
    }
)
"""Libraries that take tenths of a second or more to import."""

@pytest.fixture
def imported(cli_modules: Any) -> Any:
    """`imported(*args)`: the top-level packages `contactlog ARGS` imported, and its stdout."""

    def run(*args: str) -> tuple[set[str], str]:
        modules, proc = cli_modules(*args)
        assert proc.returncode == 0, proc.stderr
        return modules, proc.stdout

    return run


@pytest.mark.parametrize("args", [("--version",), ("--help",)])
def test_version_and_help_load_no_heavy_library(imported: Any, args: tuple[str, ...]) -> None:
    modules, stdout = imported(*args)
    assert modules & HEAVY == set()
    assert stdout.startswith("contactlog ") or "Usage" in stdout


def test_version_still_reports_the_compiled_loops(imported: Any) -> None:
    _, stdout = imported("--version")
    assert "(compiled: " in stdout


def _commands() -> list[str]:
    """Every command of the app (a new command is checked without editing this test)."""
    from contactlog.cli import app

    names = [c.name or (c.callback.__name__ if c.callback else "") for c in app.registered_commands]
    assert "analyze" in names
    return names


@pytest.mark.parametrize("command", _commands())
def test_command_help_loads_no_heavy_library(imported: Any, command: str) -> None:
    modules, stdout = imported(command, "--help")
    # typer itself validates parameter values with pydantic (TypeAdapters) once a command's
    # parameters are built; everything else waits until the command runs
    assert modules & HEAVY <= {"pydantic"}
    assert "Usage" in stdout


def test_analyze_without_figures_or_recording_loads_no_matplotlib_rerun_or_pandas(
    imported: Any, tmp_path: Path
) -> None:
    modules, stdout = imported(
        "--quiet", "analyze", str(SAMPLE), "--no-figures", "--out", str(tmp_path / "o")
    )
    assert {"pinocchio", "numpy"} <= modules  # it did run the analysis
    assert modules & {"matplotlib", "pandas", "rerun", "pybullet"} == set()  # pandas: CSV only
    if native.load("contactlog.estimators._foot_terms") is not None:
        assert "scipy" not in modules  # contactlog.estimators.special has its functions
    assert "pyarrow.compute" not in modules  # only the Arrow (rerun) MCAP reader needs it
    # the time printed is the whole run's, imports and writing included
    found = re.search(r"analysed in ([0-9.]+) s \(reading to evaluation ([0-9.]+) s\)", stdout)
    assert found is not None, stdout
    assert float(found.group(1)) > float(found.group(2)) > 0.0


def test_the_process_clock_counts_from_the_interpreter_start() -> None:
    code = (
        "import time; time.sleep(0.3); from contactlog.cli._clock import process_elapsed_s; "
        "print(process_elapsed_s())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert 0.3 <= float(out.stdout) < 30.0  # the sleep came before the import
