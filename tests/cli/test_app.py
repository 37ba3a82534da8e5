"""The CLI skeleton: version, global flags, the robots table, and error mapping."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from contactlog import __version__, native
from contactlog.cli import app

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
