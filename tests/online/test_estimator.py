"""The online estimator equals the batch path sample by sample (1e-9), and rejects bad input."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from contactlog import online
from contactlog.errors import DataError, UsageError
from contactlog.estimators.params import ProbParams
from contactlog.estimators.registry import run_estimator
from contactlog.io.recording import Recording
from contactlog.pipeline import PreparedLog, prepare_log, run_estimators
from contactlog.reconstruct.pipeline import ReconstructOptions, reconstruct
from contactlog.robot import compute_terms
from contactlog.robot.scales import log_scales

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
TOL = 1e-9


def _online(est: online.Estimator, samples: list[online.Sample]) -> list[online.StepResult]:
    return [est.step(s) for s in samples]


def _check_equal(results: list[online.StepResult], batch_p: np.ndarray,
                 batch_flag: np.ndarray, est: online.Estimator) -> None:
    """Steps 1.. equal batch as returned; step 0 is not ready, and `est.first` equals it."""
    assert not results[0].ready
    assert all(r.ready for r in results[1:])
    assert [r.index for r in results] == list(range(len(results)))
    p = np.array([r.probability for r in results[1:]])
    np.testing.assert_allclose(p, batch_p[1:], rtol=0.0, atol=TOL)
    np.testing.assert_array_equal(np.array([r.contact for r in results[1:]]), batch_flag[1:])
    assert est.first is not None
    np.testing.assert_allclose(est.first.probability, batch_p[0], rtol=0.0, atol=TOL)


def _prepared(name: str, end: float) -> PreparedLog:
    return prepare_log(SAMPLES / name, end=end)


@pytest.mark.parametrize("name", ["rail_leg_hop.csv", "trot_solo12.mcap"])
def test_step_equals_batch_on_sample_logs(name: str) -> None:
    prepared = _prepared(name, end=1.5)
    (batch,), _ = run_estimators(prepared, ["prob"])
    est, samples = online.estimator_for_log(prepared)
    results = _online(est, list(samples))
    _check_equal(results, batch.probability, batch.contact, est)
    # The other outputs too: terms, transitions, force.
    mid = results[len(results) // 2]
    for key, value in batch.terms.items():
        np.testing.assert_allclose(mid.terms[key], value[mid.index], atol=TOL)
    np.testing.assert_allclose(mid.transition_from_air, batch.transition_from_air[mid.index],
                               atol=TOL)
    assert batch.force is not None and mid.force is not None
    np.testing.assert_allclose(mid.force, batch.force[mid.index], atol=1e-6)
    settled = np.array([r.settled for r in results])
    assert np.all(~prepared.state.valid | settled)  # batch's valid samples are settled
    assert not settled[1] and settled[-1]


@pytest.fixture(scope="module")
def solo() -> PreparedLog:
    """A second of the solo12 trot, without calibration: the variants below change the signals."""
    return prepare_log(SAMPLES / "trot_solo12.mcap", end=0.8, calibrate=False)


def _variant(rec: Recording, kind: str) -> tuple[Recording, ReconstructOptions]:
    """`rec` with some signals taken away (each a different path of the reconstruction)."""
    base, imu = rec.base, rec.imu
    assert base is not None and imu is not None
    pose = dataclasses.replace(base, linear_velocity=None, angular_velocity=None)
    opts = ReconstructOptions()
    replace = dataclasses.replace
    variants = {
        # the kinematic-inertial velocity filter and the position from the legs
        "imu only": lambda: replace(rec, base=None),
        # angular rate from the gyro, velocity from the filter
        "pose without twist": lambda: replace(rec, base=pose),
        # no IMU: everything differentiated from the pose
        "pose only": lambda: replace(rec, base=pose, imu=None),
        "no joint velocity, no torque": lambda: replace(rec, joint_velocity=None,
                                                        joint_torque=None),
        "nothing on the base": lambda: replace(rec, base=None, imu=None),
        # the pose from odometry, gyro and accelerometer from the IMU
        "imu without orientation": lambda: replace(rec, imu=replace(imu, orientation=None)),
        # no accelerometer: the velocity from the pose
        "gyro only, pose": lambda: replace(rec, base=pose, imu=replace(
            imu, orientation=None, linear_acceleration=None)),
        "cutoff 25 Hz": lambda: rec,
    }
    if kind == "cutoff 25 Hz":
        opts = replace(opts, cutoff_hz=25.0, velocity_filter_hz=3.0)
    return variants[kind](), opts


@pytest.mark.parametrize("kind", ["imu only", "pose without twist", "pose only",
                                  "no joint velocity, no torque", "nothing on the base",
                                  "imu without orientation", "gyro only, pose",
                                  "cutoff 25 Hz"])
def test_every_reconstruction_path_equals_batch(solo: PreparedLog, kind: str) -> None:
    robot = solo.robot
    rec, opts = _variant(solo.recording, kind)
    state = reconstruct(rec, robot, opts)
    terms = compute_terms(robot, state.q, state.v, state.a, t=state.t)
    scales = log_scales(robot, state.q, state.t)
    batch = run_estimator("prob", robot, terms, state, ProbParams(), scales=scales)
    params = online.online_params(robot, scales=scales)
    est = online.Estimator(robot, params, sample_rate=rec.rate, reconstruction=opts)
    samples = list(online.samples_from_recording(rec, robot))
    _check_equal(_online(est, samples), batch.probability, batch.contact, est)
    assert est.notes == tuple(n for n in batch.notes if "blind" not in n)


def test_the_low_pass_alignment_equals_batch(solo: PreparedLog) -> None:
    """`align_dynamics: filter` carries its filter state across samples as batch filters once."""
    robot, rec = solo.robot, solo.recording
    state = reconstruct(rec, robot, ReconstructOptions())
    terms = compute_terms(robot, state.q, state.v, state.a, t=state.t)
    scales = log_scales(robot, state.q, state.t)
    given = ProbParams(align_dynamics="filter")
    batch = run_estimator("prob", robot, terms, state, given, scales=scales)
    delayed = run_estimator("prob", robot, terms, state, ProbParams(align_dynamics="delay"),
                            scales=scales)
    assert np.abs(batch.terms["dynamics"] - delayed.terms["dynamics"]).max() > 1e-6  # it acts
    params = online.online_params(robot, given, scales=scales)
    est = online.Estimator(robot, params, sample_rate=rec.rate)
    samples = list(online.samples_from_recording(rec, robot))
    _check_equal(_online(est, samples), batch.probability, batch.contact, est)


def test_simulated_go1_log_equals_batch(tmp_path: Path) -> None:
    from contactlog.sim import SimConfig, simulate, write_log

    path = tmp_path / "go1.mcap"
    write_log(simulate(SimConfig(scenario="trot", robot="go1", duration=0.7, seed=11)), path)
    prepared = prepare_log(path)
    (batch,), _ = run_estimators(prepared, ["prob"])
    est, samples = online.estimator_for_log(prepared)
    _check_equal(_online(est, list(samples)), batch.probability, batch.contact, est)


def test_blocks_equal_steps(solo: PreparedLog) -> None:
    """`run` over blocks of samples gives what `step` gives, whatever the block sizes."""
    est, samples = online.estimator_for_log(solo)
    all_samples = list(samples)[:200]
    steps = _online(est, all_samples)
    est.reset()
    got: list[online.StepResult] = []
    for lo, hi in ((0, 1), (1, 2), (2, 39), (39, 40), (40, 200)):
        got.extend(est.run(all_samples[lo:hi]))
    assert [r.index for r in got] == list(range(200))
    np.testing.assert_allclose([r.probability for r in got[1:]],
                               [r.probability for r in steps[1:]], atol=1e-12)
    assert est.first is not None and got[0].ready is False


# -- bad input -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def rail() -> tuple[online.Estimator, list[online.Sample]]:
    prepared = prepare_log(SAMPLES / "rail_leg_hop.csv", end=0.1, calibrate=False)
    est, samples = online.estimator_for_log(prepared)
    return est, list(samples)


def test_wrong_sizes_non_monotonic_time_and_nan_are_data_errors(
    rail: tuple[online.Estimator, list[online.Sample]],
) -> None:
    est, samples = rail
    est.reset()
    good = samples[0]
    with pytest.raises(DataError, match=r"q \(joint positions\) has shape \(5,\); it needs"):
        est.step(dataclasses.replace(good, q=np.zeros(5)))
    with pytest.raises(DataError, match=r"tau .* is not finite"):
        est.step(dataclasses.replace(good, tau=np.array([np.nan, 0.0])))
    with pytest.raises(DataError, match="time stamp nan is not finite"):
        est.step(dataclasses.replace(good, t=float("nan")))
    est.step(samples[0])
    est.step(samples[1])
    with pytest.raises(DataError, match="does not increase"):
        est.step(samples[1])
    with pytest.raises(DataError, match="other signals than the first sample"):
        est.step(dataclasses.replace(samples[2], tau=None))
    with pytest.raises(DataError, match=r"base_q .* has shape"):
        est.step(dataclasses.replace(samples[2], base_q=np.zeros(3)))
    # After the errors the estimator goes on as if they had not been offered.
    assert est.step(samples[2]).index == 2


def test_unsupported_choices_are_usage_errors(
    rail: tuple[online.Estimator, list[online.Sample]],
) -> None:
    est, _ = rail
    robot, params = est.robot, est.params
    with pytest.raises(UsageError, match="zero-phase differentiator needs the future"):
        online.Estimator(robot, params, sample_rate=400.0,
                         reconstruction=ReconstructOptions(causal=False))
    with pytest.raises(UsageError, match="footholds terrain"):
        online.Estimator(robot, params.model_copy(update={
            "terrain": params.terrain.model_copy(update={"model": "footholds"})}),
            sample_rate=400.0)
    with pytest.raises(UsageError, match="montecarlo"):
        online.Estimator(robot, params.model_copy(update={
            "impact": params.impact.model_copy(update={"method": "montecarlo"})}),
            sample_rate=400.0)
    with pytest.raises(UsageError, match="dynamics_source momentum is not supported"):
        online.Estimator(robot, params.model_copy(update={"dynamics_source": "momentum"}),
                         sample_rate=400.0)
    with pytest.raises(UsageError, match="sigma_d is not resolved"):
        online.Estimator(robot, ProbParams(), sample_rate=400.0)
    with pytest.raises(UsageError, match="sample_rate must be a positive rate"):
        online.Estimator(robot, params, sample_rate=0.0)


def test_the_documented_example_runs_without_a_log() -> None:
    """docs/online.md's example: a preset, scaled defaults, samples built by hand."""
    import contactlog

    robot = contactlog.load_robot(contactlog.RobotSpec(preset="anymal_b"))
    params = online.online_params(robot, sample_rate=400.0)
    est = online.Estimator(robot, params, sample_rate=400.0)
    J = len(robot.joint_names)
    q = robot.neutral()[robot.joint_q_idx]
    imu = online.ImuSample((0, 0, 0, 1), (0, 0, 0), (0, 0, 9.81))
    base = online.BaseSample((0, 0, 0.5), (0, 0, 0, 1), (0, 0, 0), (0, 0, 0))
    results = [est.step(online.Sample(t=k / 400.0, q=q, v=np.zeros(J), tau=np.zeros(J),
                                      imu=imu, base=base)) for k in range(20)]
    assert results[-1].feet == robot.feet
    assert results[-1].probability.shape == (4,) and results[-1].ready
    assert np.all((results[-1].probability >= 0.0) & (results[-1].probability <= 1.0))


def test_an_imu_without_orientation_and_no_odometry_is_a_usage_error(solo: PreparedLog) -> None:
    """The batch path's Mahony filter has no step-by-step form yet: say so, do not differ."""
    imu = solo.recording.imu
    assert imu is not None
    rec = dataclasses.replace(solo.recording, base=None,
                              imu=dataclasses.replace(imu, orientation=None))
    est = online.Estimator(solo.robot, online.online_params(solo.robot, scales=solo.scales),
                           sample_rate=rec.rate)
    with pytest.raises(UsageError, match="must give its orientation and its accelerometer"):
        est.step(next(online.samples_from_recording(rec, solo.robot)))
