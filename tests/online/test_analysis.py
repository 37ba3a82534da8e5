"""The block-wise analysis equals the whole-log one: calibration, estimates, events, reports."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from contactlog.calibration import calibrate
from contactlog.cli import app
from contactlog.config import Config, parse_config
from contactlog.errors import ConfigError, UsageError
from contactlog.estimators.defaults import resolve_params
from contactlog.estimators.params import GMParams
from contactlog.estimators.registry import run_estimator
from contactlog.online.analysis import (
    BLOCK_STEPS,
    calibrate_in_blocks,
    estimate_in_blocks,
    terms_blocks,
    terms_bytes_per_step,
)
from contactlog.pipeline import Analysis, analyze_log, block_size, prepare_log
from contactlog.robot import compute_terms, load_robot
from contactlog.robot.spec import RobotSpec

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
LOGS = ["rail_leg_hop.csv", "trot_anymal_b.mcap", "trot_solo12.mcap", "walk_anymal_b.bag",
        "walk_rough_added_mass"]


def _same_analysis(got: Analysis, want: Analysis) -> None:
    """Calibrated values to 1e-9, estimates to 1e-9 with identical flags, identical scores."""
    cal_got, cal_want = got.prepared.calibration, want.prepared.calibration
    assert cal_got is not None and cal_want is not None
    assert cal_got.values.keys() == cal_want.values.keys()
    for key, value in cal_want.values.items():
        assert cal_got.values[key].value == pytest.approx(value.value, rel=1e-9, abs=1e-15)
        assert cal_got.values[key].detail == value.detail
    assert cal_got.counts == cal_want.counts
    assert [e.name for e in got.estimates] == [e.name for e in want.estimates]
    for a, b in zip(got.estimates, want.estimates, strict=True):
        np.testing.assert_allclose(a.probability, b.probability, rtol=0.0, atol=1e-9)
        np.testing.assert_array_equal(a.contact, b.contact)
        assert a.terms.keys() == b.terms.keys()
        for key, value in b.terms.items():
            np.testing.assert_allclose(a.terms[key], value, rtol=0.0, atol=1e-9)
        assert (a.force is None) == (b.force is None)
        if a.force is not None and b.force is not None:
            np.testing.assert_allclose(a.force, b.force, rtol=1e-9, atol=1e-9)
        assert (a.notes, a.blind_terms, a.parameters, a.sources) == (
            b.notes, b.blind_terms, b.parameters, b.sources)
    np.testing.assert_array_equal(got.foot_world, want.foot_world)
    assert got.evaluations.keys() == want.evaluations.keys()
    for source, evals in want.evaluations.items():
        for a_eval, b_eval in zip(got.evaluations[source], evals, strict=True):
            assert a_eval.events == b_eval.events
            assert a_eval.failure_events == b_eval.failure_events
            assert repr(a_eval) == repr(b_eval)  # every score (NaN compares by its repr)


@pytest.fixture(scope="module", params=LOGS)
def whole(request: pytest.FixtureRequest) -> tuple[str, Analysis]:
    analysis = analyze_log(SAMPLES / request.param, overrides=["block_steps=0"])
    assert analysis.prepared.block_steps is None and analysis.prepared.terms is not None
    return request.param, analysis


def test_every_sample_log_in_blocks_equals_the_whole_log(whole: tuple[str, Analysis]) -> None:
    """Blocks of 613 steps (1.5 s at 400 Hz) end inside stances and swings."""
    name, want = whole
    got = analyze_log(SAMPLES / name, overrides=["block_steps=613"])
    assert got.prepared.block_steps == 613 and got.prepared.terms is None
    assert "rigid-body terms computed in blocks of 613 steps (block_steps: 613)" in got.notes
    assert any(e.contact.any() and not e.contact.all() for e in got.estimates)
    _same_analysis(got, want)


@pytest.mark.parametrize("extra", [["calibration=off"], ["reconstruction.torque=none"],
                                   ["reconstruction.torque=commanded"]])
def test_blocks_equal_the_whole_log_without_calibration_or_torques(extra: list[str]) -> None:
    log, names = SAMPLES / "trot_anymal_b.mcap", ("prob", "constant-transition", "gm")
    want = analyze_log(log, estimators=names, overrides=["block_steps=0", *extra], end=5.0)
    got = analyze_log(log, estimators=names, overrides=["block_steps=333", *extra], end=5.0)
    assert [e.name for e in got.estimates] == [e.name for e in want.estimates]
    assert ("gm" in [e.name for e in got.estimates]) == (extra != ["reconstruction.torque=none"])
    for a, b in zip(got.estimates, want.estimates, strict=True):
        np.testing.assert_allclose(a.probability, b.probability, rtol=0.0, atol=1e-9)
        np.testing.assert_array_equal(a.contact, b.contact)
        assert (a.notes, a.blind_terms, a.parameters, a.sources) == (
            b.notes, b.blind_terms, b.parameters, b.sources)


def test_short_ragged_blocks_equal_the_whole_log() -> None:
    """Blocks of 37 steps, the last one shorter, with the calibration on the first 6 s."""
    log = SAMPLES / "trot_anymal_b.mcap"
    want = analyze_log(log, overrides=["block_steps=0"], calibrate_until=6.0)
    got = analyze_log(log, overrides=["block_steps=37"], calibrate_until=6.0)
    assert got.prepared.state.steps % 37 != 0
    _same_analysis(got, want)


def test_the_reports_differ_only_by_the_block_note(tmp_path: Path) -> None:
    log = str(SAMPLES / "walk_anymal_b.bag")
    runner = CliRunner()
    for name, steps in (("whole", "0"), ("blocks", "500")):
        result = runner.invoke(app, ["analyze", log, "--no-figures", "-o", str(tmp_path / name),
                                     "--set", f"block_steps={steps}"])
        assert result.exit_code == 0, result.output
    events = [(tmp_path / d / "events.csv").read_text() for d in ("whole", "blocks")]
    assert events[0] == events[1] and events[0].count("\n") > 10
    reports = [(tmp_path / d / "report.md").read_text().splitlines() for d in ("whole", "blocks")]
    extra = [line for line in reports[1] if line not in reports[0]]
    missing = [line for line in reports[0] if line not in reports[1]]
    assert any("blocks of 500 steps" in line for line in extra)
    assert all("block" in line or "s)" in line or " s" in line for line in extra + missing)


def test_gm_in_blocks_equals_the_whole_log_with_uneven_steps() -> None:
    """Jittered time stamps: the observer takes each step's own decay (its loop form)."""
    prepared = prepare_log(SAMPLES / "trot_anymal_b.mcap", end=3.0)
    state = prepared.state
    rng = np.random.default_rng(0)
    t = state.t + rng.uniform(-2e-4, 2e-4, state.steps)
    state = dataclasses.replace(state, t=t)
    robot = prepared.robot
    terms = compute_terms(robot, state.q, state.v, state.a, t=t)
    want = run_estimator("gm", robot, terms, state, scales=prepared.scales)
    params, _ = resolve_params(GMParams(), prepared.scales, None, "gm")
    got = estimate_in_blocks(robot, state, [("gm", params)], steps=101).estimates[0]
    np.testing.assert_array_equal(got.contact, want.contact)
    assert want.force is not None and got.force is not None
    np.testing.assert_allclose(got.force, want.force, rtol=1e-9, atol=1e-9)
    assert got.contact.any() and not got.contact.all()


def test_the_calibration_in_blocks_finds_the_whole_logs_values() -> None:
    prepared = prepare_log(SAMPLES / "trot_solo12.mcap", calibrate=False)
    terms = prepared.whole_terms()
    want = calibrate(prepared.robot, terms, prepared.state)
    got = calibrate_in_blocks(prepared.robot, prepared.state, steps=250)
    assert got.values.keys() == want.values.keys() and len(want.values) >= 5
    for key, value in want.values.items():
        assert got.values[key].value == pytest.approx(value.value, rel=1e-9)


def test_auto_takes_blocks_only_for_long_logs_and_streamed_estimators() -> None:
    robot = load_robot(RobotSpec(preset="anymal_b"))
    cfg = Config()
    long = 2 * (256 * 2**20) // terms_bytes_per_step(robot)
    assert block_size(cfg, ["prob", "gm"], robot, 4000) is None
    assert block_size(cfg, ["prob", "gm"], robot, long) == BLOCK_STEPS
    assert block_size(cfg, ["prob", "dynamics-only"], robot, long) is None
    footholds = cfg.model_copy(update={"estimators": {"prob": {"terrain": {"model": "footholds"}}}})
    assert block_size(footholds, ["prob"], robot, long) is None
    assert block_size(cfg.model_copy(update={"block_steps": 0}), ["prob"], robot, long) is None
    assert block_size(cfg.model_copy(update={"block_steps": 99}), ["prob"], robot, 10) == 99


def test_blocks_asked_for_an_estimator_without_them_is_a_usage_error() -> None:
    robot = load_robot(RobotSpec(preset="anymal_b"))
    cfg = Config().model_copy(update={"block_steps": 500})
    with pytest.raises(UsageError, match="dynamics-only has no block-wise form"):
        block_size(cfg, ["prob", "dynamics-only"], robot, 4000)
    mc = cfg.model_copy(update={"estimators": {"prob": {"impact": {"method": "montecarlo"}}}})
    with pytest.raises(UsageError, match="montecarlo"):
        block_size(mc, ["prob"], robot, 4000)


def test_blocks_for_an_estimator_without_them_fail_before_the_log_is_read(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from contactlog import pipeline

    def read(*_: object, **__: object) -> None:
        raise AssertionError("the log was read before the configuration was checked")

    monkeypatch.setattr(pipeline, "prepare_log", read)
    with pytest.raises(UsageError, match="dynamics-only has no block-wise form"):
        analyze_log(SAMPLES / "rail_leg_hop.csv", estimators=["prob", "dynamics-only"],
                    overrides=["block_steps=400"])


def test_the_whole_terms_of_a_log_prepared_in_blocks_are_a_usage_error() -> None:
    prepared = prepare_log(SAMPLES / "rail_leg_hop.csv", overrides=["block_steps=500"],
                           estimators=["prob"], calibrate=False)
    assert prepared.terms is None
    with pytest.raises(UsageError, match="block_steps: 0"):
        prepared.whole_terms()


@pytest.mark.parametrize("value", ["1", "-5", "many", "2.5"])
def test_a_bad_block_size_is_a_config_error(value: str) -> None:
    with pytest.raises(ConfigError, match="block_steps"):
        parse_config({"block_steps": value if value == "many" else float(value)}, "test")


@pytest.mark.parametrize(("setting", "message"), [
    (["--set", "block_steps=1"], "block_steps"),
    (["--set", "block_steps=400", "--estimator", "dynamics-only"], "no block-wise form"),
])
def test_bad_blocks_on_the_command_line_are_one_line_and_exit_non_zero(
    tmp_path: Path, setting: list[str], message: str
) -> None:
    result = CliRunner().invoke(app, ["analyze", str(SAMPLES / "rail_leg_hop.csv"), "-o",
                                      str(tmp_path / "out"), "--no-figures", *setting])
    assert result.exit_code != 0
    assert message in result.output
    assert len([line for line in result.output.splitlines() if "error" in line.lower()]) == 1
    assert not (tmp_path / "out").exists()


def test_prefetched_blocks_are_the_blocks_in_order_and_stop_when_dropped() -> None:
    prepared = prepare_log(SAMPLES / "rail_leg_hop.csv", end=2.0, calibrate=False)
    robot, state = prepared.robot, prepared.state
    plain = list(terms_blocks(robot, state, 97, prefetch=False))
    ahead = list(terms_blocks(robot, state, 97, prefetch=True))
    assert [rows for rows, _ in ahead] == [rows for rows, _ in plain] and len(plain) > 3
    assert plain[-1][0].stop == state.steps
    for (_, a), (_, b) in zip(ahead, plain, strict=True):
        np.testing.assert_array_equal(a.M, b.M)
        np.testing.assert_array_equal(a.CTv, b.CTv)
    whole = prepared.whole_terms()
    np.testing.assert_array_equal(np.concatenate([b.CTv for _, b in ahead]), whole.CTv)
    blocks = terms_blocks(robot, state, 97)
    next(blocks)
    blocks.close()  # the worker thread is joined, nothing hangs


@pytest.mark.parametrize("preset", ["anymal_b", "solo12", "rail_leg"])
def test_the_terms_size_per_step_is_what_the_pass_allocates(preset: str) -> None:
    import pinocchio as pin

    robot = load_robot(RobotSpec(preset=preset))
    n = 5
    q = np.tile(pin.neutral(robot.model), (n, 1))
    zeros = np.zeros((n, robot.nv))
    terms = compute_terms(robot, q, zeros, zeros, t=np.arange(n) * 0.0025)
    held = sum(getattr(terms, f.name).nbytes for f in dataclasses.fields(terms)
               if isinstance(getattr(terms, f.name), np.ndarray))
    assert held == n * terms_bytes_per_step(robot)
