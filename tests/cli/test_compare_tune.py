"""`contactlog compare` and `contactlog tune`: tables from logs and reports, the tune objective."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from contactlog.cli import app
from contactlog.errors import UsageError
from contactlog.tune import Trial, parse_grid

runner = CliRunner()


def test_compare_variants_on_a_log_gives_one_row_each(trot_log: Path, tmp_path: Path) -> None:
    result = runner.invoke(
        app,
        ["compare", str(trot_log), "-e", "gm",
         "--variant", "low:estimators.gm.threshold_on=20",
         "--variant", "high:estimators.gm.threshold_on=80",
         "--out", str(tmp_path / "table")],
    )
    assert result.exit_code == 0, result.output
    assert "| gm (low) |" in result.output and "| gm (high) |" in result.output
    for suffix in (".md", ".csv", ".tex"):
        assert (tmp_path / f"table{suffix}").is_file()
    assert "\\begin{tabular}" in (tmp_path / "table.tex").read_text()


def test_compare_reads_saved_reports(trot_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    analysed = runner.invoke(app, ["analyze", str(trot_log), "--out", str(out), "--no-figures"])
    assert analysed.exit_code == 0, analysed.output
    from_log = runner.invoke(app, ["compare", str(trot_log), "--format", "csv"])
    from_report = runner.invoke(app, ["compare", str(out / "report.json"), "--format", "csv"])
    from_folder = runner.invoke(app, ["compare", str(out), "--format", "csv"])
    assert from_report.exit_code == 0, from_report.output
    table = from_report.stdout.splitlines()  # stdout: the table (progress, warnings: stderr)
    assert table == from_folder.stdout.splitlines()
    assert table == from_log.stdout.splitlines()


def test_compare_rejects_a_foreign_json(tmp_path: Path) -> None:
    foreign = tmp_path / "package.json"
    foreign.write_text(json.dumps({"name": "left-pad"}))
    result = runner.invoke(app, ["compare", str(foreign)])
    assert result.exit_code != 0
    assert str(foreign) in result.output
    assert "Traceback" not in result.output


def test_compare_rejects_a_corrupt_report(tmp_path: Path) -> None:
    broken = tmp_path / "report.json"
    broken.write_text("{ not json")
    result = runner.invoke(app, ["compare", str(broken)])
    assert result.exit_code == 1
    assert str(broken) in result.output


def test_compare_bad_variant_and_metric_are_usage_errors(trot_log: Path) -> None:
    result = runner.invoke(app, ["compare", str(trot_log), "--variant", "nolabel"])
    assert result.exit_code == 2 and "LABEL:key=value" in result.output
    result = runner.invoke(app, ["compare", str(trot_log), "--metric", "speed"])
    assert result.exit_code == 2 and "touchdown or takeoff" in result.output


def test_tune_writes_a_fragment_that_analyze_accepts(trot_log: Path, tmp_path: Path) -> None:
    fragment = tmp_path / "gm.yaml"
    result = runner.invoke(
        app,
        ["tune", str(trot_log), "-e", "gm", "--grid", "threshold_on=20,60",
         "--grid", "gain=50", "--out", str(fragment)],
    )
    assert result.exit_code == 0, result.output
    data = yaml.safe_load(fragment.read_text())
    assert set(data["estimators"]["gm"]) == {"threshold_on", "gain"}
    assert data["estimators"]["gm"]["threshold_on"] in (20, 60)
    chosen = data["estimators"]["gm"]["threshold_on"]
    again = runner.invoke(
        app,
        ["analyze", str(trot_log), "-e", "gm", "--no-figures", "--out", str(tmp_path / "a"),
         "--set", f"estimators.gm.threshold_on={chosen}"],
    )
    assert again.exit_code == 0, again.output


def test_tune_bad_grid_and_estimator(trot_log: Path) -> None:
    result = runner.invoke(app, ["tune", str(trot_log), "--grid", "gain"])
    assert result.exit_code == 2 and "key=v1,v2" in result.output
    result = runner.invoke(app, ["tune", str(trot_log), "-e", "nope"])
    assert result.exit_code == 2 and "valid names" in result.output


def test_objective_prefers_zero_failures_then_delay_then_missed_then_f1() -> None:
    def trial(failures: int, delay: float | None, missed: int, f1: float) -> Trial:
        return Trial({}, failures, missed, delay, 0 if delay is None else 10, 10, f1)

    ranked = sorted(
        [trial(1, 1.0, 0, 0.99), trial(0, 9.0, 0, 0.9), trial(0, 5.0, 2, 0.9),
         trial(0, 5.0, 1, 0.8), trial(0, 5.0, 1, 0.85), trial(0, None, 0, 0.99)],
        key=Trial.key,
    )
    assert [(t.failures, t.touchdown_mean_ms, t.missed, t.f1) for t in ranked] == [
        (0, 5.0, 1, 0.85), (0, 5.0, 1, 0.8), (0, 5.0, 2, 0.9), (0, 9.0, 0, 0.9),
        (0, None, 0, 0.99), (1, 1.0, 0, 0.99),
    ]


def test_parse_grid_reads_numbers_and_defaults() -> None:
    assert parse_grid("gm", ["gain=10,20.5", "solve=leg,all"]) == {
        "gain": [10, 20.5], "solve": ["leg", "all"]
    }
    assert "gain" in parse_grid("gm", [])
    with pytest.raises(UsageError):
        parse_grid("dynamics-only", [])


def test_objective_ranks_unmatched_touchdowns_before_delay() -> None:
    stuck = Trial({}, 0, 0, 1.0, 6, 10, 0.9)
    slower = Trial({}, 0, 0, 20.0, 10, 10, 0.9)
    assert sorted([stuck, slower], key=Trial.key) == [slower, stuck]


def test_objective_does_not_reward_firing_early() -> None:
    early = Trial({}, 0, 0, -20.0, 10, 10, 0.9, touchdown_mean_abs_ms=20.0)
    prompt = Trial({}, 0, 0, 2.0, 10, 10, 0.9, touchdown_mean_abs_ms=2.5)
    assert sorted([early, prompt], key=Trial.key) == [prompt, early]
