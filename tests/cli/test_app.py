"""The CLI skeleton: version, global flags, the robots table, and error mapping."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from contactlog import __version__, native
from contactlog.cli import app
from contactlog.cli._common import (
    EXIT_INTERRUPTED,
    EXIT_TERMINATED,
    Terminated,
    configure_logging,
    echo,
    guarded,
    install_signal_handlers,
    log,
)

runner = CliRunner()


def test_version() -> None:
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output.startswith(f"contactlog {__version__} (compiled: ")


def test_robots_table_lists_every_preset_with_sizes() -> None:
    result = runner.invoke(app, ["robots"])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert lines[0].split()[:4] == ["preset", "base", "nq", "nv"]
    anymal = next(line for line in lines if line.startswith("anymal_b"))
    assert anymal.split()[:5] == ["anymal_b", "floating", "19", "18", "30.48"]
    rail = next(line for line in lines if line.startswith("rail_leg"))
    assert "foot:2" in rail


def test_robots_describes_one_preset() -> None:
    result = runner.invoke(app, ["robots", "--preset", "rail_leg"])
    assert result.exit_code == 0
    assert "base coordinates [0]" in result.output
    assert "hip,knee" in result.output


def test_unknown_preset_is_one_line_and_exit_2() -> None:
    result = runner.invoke(app, ["robots", "--preset", "nope"])
    assert result.exit_code == 2
    assert result.output.strip().count("\n") == 0
    assert result.output.startswith("error: unknown robot preset 'nope'")
    assert "Traceback" not in result.output


def test_bad_urdf_path_is_exit_2(tmp_path: Path) -> None:
    result = runner.invoke(app, ["robots", "--urdf", str(tmp_path / "x.urdf"), "--foot", "f"])
    assert result.exit_code == 2
    assert "URDF file not found" in result.output


def test_unknown_frame_is_exit_2() -> None:
    result = runner.invoke(app, ["robots", "--preset", "anymal_b", "--foot", "LF_TOE"])
    assert result.exit_code == 2
    assert "frame 'LF_TOE' is not in the URDF" in result.output


def test_debug_shows_the_traceback() -> None:
    result = runner.invoke(app, ["--debug", "robots", "--preset", "nope"])
    assert result.exit_code != 0
    assert result.exception is not None
    assert type(result.exception).__name__ == "RobotModelError"


def test_version_names_a_loop_that_did_not_build(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(native.NATIVE_MODULES, "foot terms", "contactlog.no_such_module")
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert "in Python, slower: foot terms" in result.output


def _tiny_app(fn: object) -> typer.Typer:
    tiny = typer.Typer()
    tiny.command()(guarded(fn))  # type: ignore[arg-type]

    @tiny.callback()
    def _cb() -> None:
        configure_logging(0, False, False)

    return tiny


def test_sigterm_unwinds_with_exit_143_and_ctrl_c_with_130() -> None:
    def terminated() -> None:
        raise Terminated(signal.SIGTERM)

    def interrupted() -> None:
        raise KeyboardInterrupt

    result = runner.invoke(_tiny_app(terminated), ["terminated"])
    assert result.exit_code == EXIT_TERMINATED == 143
    assert "terminated (SIGTERM)" in result.output
    result = runner.invoke(_tiny_app(interrupted), ["interrupted"])
    assert result.exit_code == EXIT_INTERRUPTED == 130


def test_install_signal_handlers_turns_sigterm_into_terminated() -> None:
    old = signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        install_signal_handlers()
        with pytest.raises(Terminated):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1.0)
    finally:
        signal.signal(signal.SIGTERM, old)


def test_a_warning_prints_once(capsys: pytest.CaptureFixture[str]) -> None:
    configure_logging(0, False, False)
    for _ in range(3):
        log.warning("x.mcap: 3 NaN samples excluded")
    log.warning("another")
    assert capsys.readouterr().err.count("3 NaN samples excluded") == 1


def test_echo_survives_a_closed_pipe(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(*_a: object, **_k: object) -> None:
        raise BrokenPipeError

    monkeypatch.setattr(typer, "echo", broken)
    echo("a table nobody reads")  # no exception: the command goes on to write its files


def test_output_into_a_closed_pipe_is_not_an_internal_error(tmp_path: Path) -> None:
    # `contactlog robots | head -0`: the reader is gone before anything is printed.
    proc = subprocess.Popen(
        [sys.executable, "-c", "from contactlog.cli import main; main()", "robots"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])},
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 0, err
    assert "internal error" not in err and "Traceback" not in err and "BrokenPipe" not in err


@pytest.mark.parametrize(
    "command", [[], ["inspect"], ["analyze"], ["simulate"], ["compare"], ["robots"], ["view"]]
)
def test_help_shows_no_type_on_flags(command: list[str]) -> None:
    """Flags take no value: `--help` must not show `<bool>` or `<int>` after them."""
    result = runner.invoke(app, [*command, "--help"])
    assert result.exit_code == 0, result.output
    assert "<bool>" not in result.output
    verbose = [line for line in result.output.splitlines() if "--verbose" in line]
    assert all("<int>" not in line for line in verbose)


def test_a_rail_urdf_without_base_joint_names_the_flag(tmp_path: Path) -> None:
    from contactlog.robot.presets import get_preset

    urdf = get_preset("rail_leg").urdf_path()
    result = runner.invoke(
        app, ["robots", "--urdf", str(urdf), "--foot", "foot", "--base", "rail"]
    )
    assert result.exit_code == 2
    assert "--base-joint" in result.output and "robot.base_joints" not in result.output
