"""`contactlog analyze`: outputs, report validity, evaluation, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pandas as pd
import pytest
from typer.testing import CliRunner

from contactlog.cli import app

runner = CliRunner()
SCHEMA = Path(__file__).resolve().parents[2] / "schemas" / "report.schema.json"


@pytest.fixture(scope="module")
def analysed(trot_log: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("out") / "trot"
    rrd = out.parent / "trot.rrd"
    result = runner.invoke(app, ["analyze", str(trot_log), "--out", str(out), "--rerun", str(rrd)])
    assert result.exit_code == 0, result.output
    assert "prob" in result.output and "gm" in result.output
    assert "touch-down ms" in result.output
    return out


def test_analyze_writes_every_output(analysed: Path) -> None:
    names = {p.name for p in analysed.iterdir()}
    assert {"report.json", "report.md", "events.csv", "estimates.parquet", "figures"} <= names
    assert len(list((analysed / "figures").glob("*.png"))) == 4
    assert (analysed.parent / "trot.rrd").stat().st_size > 10_000


def test_report_is_valid_and_evaluates_both_estimators(analysed: Path) -> None:
    report = json.loads((analysed / "report.json").read_text())
    jsonschema.validate(report, json.loads(SCHEMA.read_text()))
    assert report["log"]["rate_hz"] == pytest.approx(400.0)
    assert report["log"]["duration_s"] == pytest.approx(3.0, abs=0.01)
    for name in ("prob", "gm"):
        est = report["estimators"][name]
        assert est["touchdown"]["count"] > 0
        assert set(est["touchdown"]["delay_ms"]) >= {"mean", "std", "median", "p95", "max"}
        assert 0.0 <= est["samples"]["f1"] <= 1.0
        assert set(est["per_foot"]) == {"LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"}
    assert report["timing"]["wall_s"] > 0


def test_report_lists_every_effective_parameter_with_its_source(analysed: Path) -> None:
    report = json.loads((analysed / "report.json").read_text())
    scales = report["scales"]
    assert scales["weight_per_foot_N"] == pytest.approx(30.48 * 9.81 / 4, rel=1e-3)
    assert scales["sample_rate_hz"] == pytest.approx(400.0)
    for est in report["estimators"].values():
        assert set(est["parameter_sources"]) == set(est["parameters"])
    gm = report["estimators"]["gm"]
    assert gm["parameter_sources"]["threshold_on"]["source"] == "scaled"
    assert gm["parameter_sources"]["threshold_on"]["detail"].startswith("0.4 x weight per foot")
    assert gm["parameters"]["threshold_on"] == pytest.approx(0.4 * scales["weight_per_foot_N"])
    text = (analysed / "report.md").read_text()
    assert "| parameter | value | source |" in text
    assert "| threshold_on | 29.9 | scaled: 0.4 x weight per foot (74.74 N) |" in text


def test_a_given_value_wins_and_says_so(trot_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "o"
    result = runner.invoke(app, ["analyze", str(trot_log), "-e", "gm", "--no-figures",
                                 "--set", "estimators.gm.threshold_on=40", "--out", str(out)])
    assert result.exit_code == 0, result.output
    gm = json.loads((out / "report.json").read_text())["estimators"]["gm"]
    assert gm["parameters"]["threshold_on"] == 40.0
    assert gm["parameter_sources"]["threshold_on"] == {"source": "given", "detail": ""}


def test_estimates_table_has_probabilities_and_truth(analysed: Path) -> None:
    table = pd.read_parquet(analysed / "estimates.parquet")
    assert len(table) > 0
    probability = [c for c in table.columns if "prob" in c and "probability" in c]
    assert probability, table.columns
    assert table[probability[0]].between(0.0, 1.0).all()


def test_rerun_output_must_be_rrd(trot_log: Path, tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["analyze", str(trot_log), "--out", str(tmp_path / "o"), "--rerun", "x.txt"]
    )
    assert result.exit_code == 2
    assert "must end in .rrd" in result.output
    assert not (tmp_path / "o").exists()


def test_unknown_estimator_lists_the_valid_names(trot_log: Path, tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["analyze", str(trot_log), "-e", "magic", "--out", str(tmp_path / "o")]
    )
    assert result.exit_code == 2
    assert "valid names: prob, gm" in result.output
    assert not (tmp_path / "o").exists()


def test_unknown_parameter_is_an_error_not_ignored(trot_log: Path, tmp_path: Path) -> None:
    result = runner.invoke(
        app,
        ["analyze", str(trot_log), "--set", "estimators.gm.gian=3", "--out", str(tmp_path / "o")],
    )
    assert result.exit_code == 2
    assert "estimators.gm.gian" in result.output


def test_missing_log_is_one_line(tmp_path: Path) -> None:
    result = runner.invoke(app, ["analyze", str(tmp_path / "none.mcap")])
    assert result.exit_code == 2
    assert result.output.strip() == f"error: {tmp_path / 'none.mcap'}: no such log file or folder"


def test_failed_run_leaves_the_earlier_output_untouched(analysed: Path, trot_log: Path) -> None:
    before = (analysed / "report.json").read_bytes()
    result = runner.invoke(
        app, ["analyze", str(trot_log), "--out", str(analysed), "--set", "clock=nonsense"]
    )
    assert result.exit_code == 2
    assert (analysed / "report.json").read_bytes() == before


def test_without_ground_truth_it_still_writes_estimates(trot_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "nogt"
    result = runner.invoke(
        app,
        [
            "analyze",
            str(trot_log),
            "--out",
            str(out),
            "--no-figures",
            "--set",
            "topics.foot_forces={}",
            "--set",
            "topics.contact_truth=null",
            "--set",  # the simulated log also has switches, mocap and the exact forces
            "topics.foot_contact={}",
            "--set",
            "topics.mocap={}",
            "--set",
            "topics.truth_forces={}",
        ],
    )
    assert result.exit_code == 0, result.output
    assert "no evaluation" in result.output.lower()
    report = json.loads((out / "report.json").read_text())
    assert report["evaluation"]["possible"] is False
    assert (out / "estimates.parquet").is_file()


def test_same_log_gives_the_same_report_bytes(trot_log: Path, tmp_path: Path) -> None:
    reports = []
    for name in ("a", "b"):
        result = runner.invoke(
            app, ["analyze", str(trot_log), "--out", str(tmp_path / name), "--no-figures"]
        )
        assert result.exit_code == 0, result.output
        data = json.loads((tmp_path / name / "report.json").read_text())
        data.pop("timing")
        reports.append(json.dumps(data, sort_keys=True))
    assert reports[0] == reports[1]


def test_out_onto_a_folder_with_other_files_changes_nothing(trot_log: Path, tmp_path: Path) -> None:
    victim = tmp_path / "victim"
    (victim / "mydata").mkdir(parents=True)
    (victim / "mydata" / "thesis.tex").write_text("years of work")
    log_copy = victim / "trot.mcap"
    log_copy.write_bytes(trot_log.read_bytes())
    result = runner.invoke(app, ["analyze", str(log_copy), "--out", str(victim), "--no-figures"])
    assert result.exit_code == 2
    assert "not contactlog output" in result.output
    assert (victim / "mydata" / "thesis.tex").read_text() == "years of work"
    assert log_copy.read_bytes() == trot_log.read_bytes()


def test_rerun_into_a_missing_folder_fails_before_any_output(
    trot_log: Path, tmp_path: Path
) -> None:
    out = tmp_path / "o"
    result = runner.invoke(
        app,
        ["analyze", str(trot_log), "--out", str(out), "--rerun", str(tmp_path / "no" / "x.rrd")],
    )
    assert result.exit_code == 2
    assert "does not exist" in result.output
    assert not out.exists()


RAIL_SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "rail_leg_hop.csv"


def test_reports_print_the_labelling_values_used(tmp_path: Path) -> None:
    """Item 8: the report says which minimum phase durations (and thresholds) were used."""
    out = tmp_path / "r"
    result = runner.invoke(app, ["analyze", str(RAIL_SAMPLE), "-o", str(out), "--no-figures",
                                 "-e", "gm"])
    assert result.exit_code == 0, result.output
    report = json.loads((out / "report.json").read_text())
    forces = report["ground_truth"]["sources"]["forces"]
    assert "min contact 10 ms (4 samples), min air 10 ms (4 samples)" in forces
    assert "foot on > " in forces and "(auto: air" in forces
    assert "min contact 10 ms (4 samples)" in (out / "report.md").read_text()
    given = tmp_path / "g"
    result = runner.invoke(app, ["analyze", str(RAIL_SAMPLE), "-o", str(given), "--no-figures",
                                 "-e", "gm", "--set", "ground_truth.min_air_s=0.05"])
    assert result.exit_code == 0, result.output
    forces = json.loads((given / "report.json").read_text())["ground_truth"]["sources"]["forces"]
    assert "min air 50 ms)" in forces  # given: no "(4 samples)"


def test_a_foot_without_stance_is_a_warning_in_the_terminal_and_the_report(
    tmp_path: Path,
) -> None:
    """Issue 12: labels without stance are never a silent F1 of 0."""
    out = tmp_path / "w"
    result = runner.invoke(app, [
        "analyze", str(RAIL_SAMPLE), "-o", str(out), "--no-figures", "-e", "gm",
        "--set", "ground_truth.f_on=2000", "--set", "ground_truth.f_off=1500",
    ])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "foot has no stance in its labels" in result.output
    report = json.loads((out / "report.json").read_text())
    assert any("foot has no stance" in n for n in report["ground_truth"]["notes"])
    assert any("foot has no stance" in n for n in report["notes"])
