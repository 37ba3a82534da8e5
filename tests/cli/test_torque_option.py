"""`--torque measured|commanded|none` on analyze, compare and tune; a bad value is one line,
exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from contactlog.cli import app

runner = CliRunner()
SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "rail_leg_hop.csv"


@pytest.mark.parametrize("command", [["analyze"], ["compare"], ["tune", "-e", "gm"]])
def test_bad_torque_value(command: list[str], tmp_path: Path) -> None:
    result = runner.invoke(app, [*command, str(SAMPLE), "--torque", "estimated"])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert lines == ["error: --torque 'estimated': choose one of: measured, commanded, none"]


def test_analyze_with_commanded_torque(tmp_path: Path) -> None:
    result = runner.invoke(app, ["analyze", str(SAMPLE), "-e", "gm", "--torque", "commanded",
                                 "--no-figures", "--out", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    assert "note: joint torque: commanded (rail_leg_hop.csv (effort))" in result.stdout
    none = runner.invoke(app, ["analyze", str(SAMPLE), "-e", "prob", "--torque", "none",
                               "--no-figures", "--out", str(tmp_path / "none")])
    assert none.exit_code == 0, none.output
    assert "note: joint torque: none (reconstruction.torque: none)" in none.stdout
