"""`contactlog calibrate`, `analyze --params` / `--calibrate-until`, and what calibration reads."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from contactlog import pipeline
from contactlog.calibration import calibrate
from contactlog.cli import app
from contactlog.io.recording import ContactTruth, FootForces, Recording
from contactlog.pipeline import given_prob_params, prepare_log

runner = CliRunner()


@pytest.fixture(scope="module")
def params_file(trot_log: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cal") / "params.yaml"
    result = runner.invoke(app, ["calibrate", str(trot_log), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "values found in the whole log" in result.output
    assert "sigma_d" in result.output
    return out


def test_analyze_uses_the_params_file_and_reports_it(
    trot_log: Path, params_file: Path, tmp_path: Path
) -> None:
    out = tmp_path / "o"
    result = runner.invoke(app, ["analyze", str(trot_log), "--params", str(params_file),
                                 "--no-figures", "-e", "prob", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert f"calibration: 10 values read from {params_file}" in result.output
    report = json.loads((out / "report.json").read_text())
    assert report["calibration"]["mode"] == "file"
    assert report["timing"]["calibration_s"] is None
    source = report["estimators"]["prob"]["parameter_sources"]["sigma_d"]
    assert source["source"] == "calibrated"
    assert source["detail"].startswith("from params.yaml: maximum likelihood")
    stored = report["calibration"]["values"]["sigma_d"]["value"]
    assert report["estimators"]["prob"]["parameters"]["sigma_d"] == pytest.approx(stored)
    assert "## Calibration" in (out / "report.md").read_text()


def test_analyze_calibrates_by_default_and_a_given_value_wins(
    trot_log: Path, tmp_path: Path
) -> None:
    out = tmp_path / "o"
    result = runner.invoke(app, ["analyze", str(trot_log), "--no-figures", "-e", "prob",
                                 "--set", "estimators.prob.sigma_d=3.5", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "calibration: 10 values found in the whole log" in result.output
    report = json.loads((out / "report.json").read_text())
    assert report["calibration"]["mode"] == "auto"
    assert report["timing"]["calibration_s"] > 0
    prob = report["estimators"]["prob"]
    assert prob["parameters"]["sigma_d"] == 3.5
    assert prob["parameter_sources"]["sigma_d"]["source"] == "given"
    assert prob["parameter_sources"]["sigma_qdd"]["source"] == "calibrated"


def test_calibration_off_uses_the_scaled_defaults(trot_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "o"
    result = runner.invoke(app, ["analyze", str(trot_log), "--no-figures", "-e", "prob",
                                 "--set", "calibration=off", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "calibration: off" in result.output
    report = json.loads((out / "report.json").read_text())
    assert report["calibration"]["mode"] == "off"
    kinds = {s["source"] for s in report["estimators"]["prob"]["parameter_sources"].values()}
    assert "calibrated" not in kinds and "scaled" in kinds


def test_a_blind_term_is_named_in_the_terminal_and_the_report(
    trot_log: Path, tmp_path: Path
) -> None:
    out = tmp_path / "o"
    result = runner.invoke(app, ["analyze", str(trot_log), "--no-figures", "-e", "prob",
                                 "--set", "estimators.prob.sigma_d=20000", "--set",
                                 "estimators.prob.sigma_qdd=100000", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "warning: prob: dynamics term blind on 100 % of the log: torque noise 2e+04 N m" in (
        result.output
    )
    blind = json.loads((out / "report.json").read_text())["estimators"]["prob"]["blind_terms"]
    assert [b["term"] for b in blind] == ["dynamics"]
    assert "against joint torques of at most" in blind[0]["reason"]
    assert "dynamics term blind" in (out / "report.md").read_text()


def _scrambled(rec: Recording, rng: np.random.Generator) -> Recording:
    assert rec.truth is not None and rec.foot_forces is not None
    truth = ContactTruth(rec.truth.feet, rng.permutation(rec.truth.contact),
                         rng.normal(size=rec.truth.normal_force.shape))
    forces = FootForces(rec.foot_forces.feet, rng.normal(size=rec.foot_forces.force.shape))
    return dataclasses.replace(rec, truth=truth, foot_forces=forces)


def test_the_calibration_never_reads_the_ground_truth(
    trot_log: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    honest = prepare_log(trot_log).calibration
    assert honest is not None and honest.values
    original = pipeline.read_recording
    rng = np.random.default_rng(0)
    for change in (lambda r: dataclasses.replace(r, truth=None, foot_forces=None),
                   lambda r: _scrambled(r, rng)):
        monkeypatch.setattr(pipeline, "read_recording",
                            lambda *a, change=change, **k: change(original(*a, **k)))
        blind = prepare_log(trot_log).calibration
        assert blind is not None
        assert blind.values == honest.values
        assert blind.counts == honest.counts


def test_calibrate_until_uses_only_the_start_and_is_deterministic(trot_log: Path) -> None:
    prepared = prepare_log(trot_log, calibrate=False)
    given = given_prob_params(prepared.config)
    robot, terms, state = prepared.robot, prepared.terms, prepared.state
    head = calibrate(robot, terms, state, given, until_s=1.5)
    assert head.until_s == 1.5 and head.seconds_used == pytest.approx(1.5, abs=0.003)
    # The rest of the log replaced by other data: the numbers do not move.
    late = state.t > state.t[0] + 1.5
    rng = np.random.default_rng(1)
    noisy_v = state.v.copy()
    noisy_v[late] += rng.normal(0.0, 5.0, noisy_v[late].shape)
    other = dataclasses.replace(state, v=noisy_v)
    other_terms = dataclasses.replace(terms, v_f=np.where(late[:, None, None], 9.0, terms.v_f))
    again = calibrate(robot, other_terms, other, given, until_s=1.5)
    assert again.values == head.values
    whole = calibrate(robot, terms, state, given)
    assert whole.values != head.values
    assert calibrate(robot, terms, state, given).values == whole.values  # deterministic


def test_bad_calibration_input_is_one_line_and_exit_2(
    trot_log: Path, params_file: Path, tmp_path: Path
) -> None:
    cases = [
        (["calibrate", str(trot_log), "--out", str(params_file)], "exists; pass --force"),
        (["calibrate", str(trot_log), "--out", str(tmp_path / "x.yaml"),
          "--calibrate-until", "-1"], "give a positive number of seconds"),
        (["calibrate", str(tmp_path / "nope.mcap"), "--out", str(tmp_path / "x.yaml")],
         "no such log"),
        (["calibrate", str(trot_log), "--out", str(tmp_path / "no" / "x.yaml")],
         "does not exist"),
        (["analyze", str(trot_log), "--params", str(params_file), "--calibrate-until", "2"],
         "give one"),
    ]
    garbage = tmp_path / "garbage.yaml"
    garbage.write_text("- just\n- a list\n")
    cases.append((["analyze", str(trot_log), "--params", str(garbage)], "not a calibration"))
    other = tmp_path / "other.yaml"
    other.write_text(params_file.read_text().replace("robot: anymal_b", "robot: go1"))
    cases.append((["analyze", str(trot_log), "--params", str(other)], "calibrated on robot"))
    bad = tmp_path / "bad.yaml"
    bad.write_text(params_file.read_text().replace("    sigma_d:", "    sigma_dd:"))
    cases.append((["analyze", str(trot_log), "--params", str(bad)], "not a calibrated"))
    negative = tmp_path / "negative.yaml"
    text = params_file.read_text()
    line = next(t for t in text.splitlines() if t.startswith("    sigma_qdd:"))
    negative.write_text(text.replace(line, "    sigma_qdd: -4"))
    cases.append((["analyze", str(trot_log), "--params", str(negative)], "not a positive"))
    for args, message in cases:
        result = runner.invoke(app, [*args, "--out", str(tmp_path / "o")]
                               if args[0] == "analyze" else args)
        assert result.exit_code == 2, (args, result.output)
        assert message in result.output, (args, result.output)
        assert len(result.output.strip().splitlines()) == 1, result.output
    assert not (tmp_path / "o").exists()
