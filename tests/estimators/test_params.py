"""Estimator parameters: scaled defaults, their sources, the real profile, validation."""

from __future__ import annotations

from types import ModuleType

import numpy as np
import pytest

from contactlog.errors import ConfigError, UsageError
from contactlog.estimators import (
    ESTIMATORS,
    ConstantTransitionParams,
    ForceThresholdParams,
    GMParams,
    ProbParams,
    estimator_params,
    run_estimator,
)
from contactlog.estimators.defaults import CalibratedValue, resolve_params
from contactlog.estimators.params import flatten_params, required
from contactlog.estimators.result import ParameterSource
from contactlog.robot import RobotModel, RobotSpec, load_robot
from contactlog.robot.scales import RobotScales, robot_scales


def _anymal_scales() -> RobotScales:
    return robot_scales(load_robot(RobotSpec(preset="anymal_b")), sample_rate=400.0)


def test_defaults_are_multiples_of_the_robot_scales() -> None:
    scales = _anymal_scales()
    given = estimator_params("prob")
    assert isinstance(given, ProbParams)
    assert given.sigma_d is None and given.terrain.sigma is None  # nothing absolute
    p, sources = resolve_params(given, scales)
    L, g, W, tau = scales.leg_length, scales.gravity, scales.weight_per_foot, scales.torque
    assert p.sigma_d == pytest.approx(0.15 * tau)
    assert p.sigma_qdd == pytest.approx(7.0 * g / L)
    assert p.sigma_qd_joint == pytest.approx(0.07 * np.sqrt(g / L))
    assert p.sigma_qd_base_linear == pytest.approx(0.08 * np.sqrt(g * L))
    assert p.force_noise_floor == pytest.approx(0.015 * W)
    assert p.joint_speed_limit == pytest.approx(0.8 * np.sqrt(g / L))
    assert p.stance_duration == pytest.approx(2.0 * np.sqrt(L / g))
    assert p.takeoff_acceleration == pytest.approx(5.0 * g)
    assert p.terrain.sigma == pytest.approx(0.3 * L)
    # On anymal_b (the robot Table II's values were tuned on) they stay near Table II.
    assert p.sigma_qdd == pytest.approx(100.0, rel=0.05)
    assert p.sigma_d == pytest.approx(2.0, rel=0.05)
    assert p.terrain.sigma == pytest.approx(0.2, rel=0.05)
    assert p.joint_speed_limit == pytest.approx(3.0, rel=0.05)
    # Every effective value says where it came from.
    assert sources["sigma_d"] == ParameterSource("scaled", f"0.15 x stance torque ({tau:.4g} N m)")
    assert sources["terrain.sigma"].kind == "scaled"
    assert sources["clamp_differential"] == ParameterSource("default")
    assert set(sources) == set(flatten_params(p))
    # Dimensionless defaults stay (the paper's clamp, the flag hysteresis).
    assert (p.clamp_differential, p.clamp_differential_contact) == (0.9, 0.75)
    assert (p.threshold_on, p.threshold_off) == (0.9, 0.2)
    assert p.impact.method == "deterministic" and p.impact.samples == 500


def test_thresholds_in_newtons_follow_the_weight() -> None:
    small = robot_scales(load_robot(RobotSpec(preset="solo12")), sample_rate=1000.0)
    for scales in (small, _anymal_scales()):
        gm, _ = resolve_params(GMParams(), scales)
        ft, _ = resolve_params(ForceThresholdParams(), scales)
        assert gm.threshold_on == pytest.approx(0.4 * scales.weight_per_foot)
        assert (ft.force_on, ft.force_off) == pytest.approx(
            (0.4 * scales.weight_per_foot, 0.2 * scales.weight_per_foot)
        )
    # The per-step switching probability of the ablation follows the sample rate.
    ct, _ = resolve_params(ConstantTransitionParams(), small)
    assert ct.switch_probability == pytest.approx(2.0 * small.angular_rate / 1000.0)


def test_given_wins_over_calibrated_over_scaled() -> None:
    scales = _anymal_scales()
    found = {"sigma_d": CalibratedValue(0.7, "air phases"),
             "sigma_qdd": CalibratedValue(40.0, "air phases")}
    p, sources = resolve_params(ProbParams(sigma_d=5.0), scales, found)
    assert (p.sigma_d, p.sigma_qdd) == (5.0, 40.0)
    assert sources["sigma_d"] == ParameterSource("given")
    assert sources["sigma_qdd"] == ParameterSource("calibrated", "air phases")
    assert sources["sigma_qd_joint"].kind == "scaled"


def test_real_profile_raises_the_scaled_noise_but_not_given_or_calibrated_values() -> None:
    scales = _anymal_scales()
    sim, _ = resolve_params(estimator_params("prob"), scales)
    real_given = estimator_params("prob", profile="real")
    real, sources = resolve_params(
        real_given, scales, {"sigma_qdd": CalibratedValue(40.0, "air phases")}
    )
    assert isinstance(sim, ProbParams) and isinstance(real, ProbParams)
    assert real.clamp_differential == 0.9
    assert real.sigma_d == pytest.approx(4.0 * sim.sigma_d)
    assert real.sigma_qdd == 40.0
    assert sources["sigma_d"].detail.startswith("4 (real profile) x 0.15 x stance torque")
    mine = estimator_params("prob", {"clamp_differential": 0.95}, profile="real")
    assert isinstance(mine, ProbParams)
    assert mine.clamp_differential == 0.95


def test_a_pair_made_inconsistent_by_scaling_names_the_estimator() -> None:
    given = estimator_params("force-threshold", {"force_off": 1000.0})
    with pytest.raises(ConfigError, match=r"estimators\.force-threshold: .*force_off"):
        resolve_params(given, _anymal_scales(), name="force-threshold")


def test_unresolved_parameters_are_refused_by_the_core() -> None:
    with pytest.raises(UsageError, match="sigma_d has no value"):
        required(ProbParams().sigma_d, "sigma_d")


def test_every_parameter_is_settable_and_nested_sections_validate() -> None:
    p = estimator_params(
        "prob", {"sigma_d": 5, "terrain": {"model": "footholds", "roughness": 0.02},
                 "impact": {"method": "montecarlo", "seed": 3}},
    )
    assert isinstance(p, ProbParams)
    assert p.sigma_d == 5.0
    assert p.terrain.model == "footholds"
    assert p.impact.seed == 3


def test_unknown_key_lists_the_valid_keys() -> None:
    with pytest.raises(ConfigError, match=r"estimators\.prob\.sigma_dd: unknown parameter; "
                                          r"valid keys: .*sigma_d"):
        estimator_params("prob", {"sigma_dd": 3})
    with pytest.raises(ConfigError, match=r"estimators\.prob\.terrain\.hieght.*valid keys: model"):
        estimator_params("prob", {"terrain": {"hieght": 0.1}})
    with pytest.raises(ConfigError, match=r"estimators\.gm\.gain"):
        estimator_params("gm", {"gain": -1})


def test_inconsistent_hysteresis_is_rejected() -> None:
    with pytest.raises(ConfigError, match="threshold_off"):
        estimator_params("prob", {"threshold_on": 0.4, "threshold_off": 0.6})
    with pytest.raises(ConfigError, match="force_off"):
        estimator_params("force-threshold", {"force_on": 10, "force_off": 20})


def test_a_negative_takeoff_hold_is_rejected_and_zero_is_off() -> None:
    with pytest.raises(ConfigError, match="takeoff_hold"):
        estimator_params("prob", {"takeoff_hold": -0.01})
    assert estimator_params("prob", {"takeoff_hold": 0}).takeoff_hold == 0.0


def test_unknown_estimator_and_profile() -> None:
    with pytest.raises(UsageError, match="valid names: prob, gm, force-threshold"):
        estimator_params("kalman")
    with pytest.raises(ConfigError, match="valid profiles: sim, real"):
        estimator_params("prob", profile="lab")


def test_registry_names_and_types() -> None:
    assert list(ESTIMATORS) == [
        "prob", "gm", "force-threshold", "constant-transition", "dynamics-only"
    ]
    assert isinstance(estimator_params("gm"), GMParams)
    assert isinstance(estimator_params("constant-transition"), ConstantTransitionParams)
    for name, info in ESTIMATORS.items():
        assert isinstance(estimator_params(name), info.params)


def test_run_estimator_rejects_unknown_names_and_wrong_params() -> None:
    with pytest.raises(UsageError, match="valid names"):
        run_estimator("nope", None, None, None)  # type: ignore[arg-type]
    with pytest.raises(UsageError, match="GMParams"):
        run_estimator("gm", None, None, None, ProbParams())  # type: ignore[arg-type]


def test_flatten_params_for_the_report() -> None:
    flat = flatten_params(resolve_params(ProbParams(), _anymal_scales())[0])
    assert flat["sigma_d"] == pytest.approx(0.15 * _anymal_scales().torque)
    assert flat["terrain.model"] == "flat"
    assert flat["terrain.path"] == "none"
    assert flat["use_dynamics"] is True


def test_params_from_the_config_section_and_set_overrides() -> None:
    from contactlog.config import Config, apply_overrides
    from contactlog.estimators import params_from_config

    config = Config.model_validate({"estimators": {"profile": "real", "prob": {"sigma_d": 4}}})
    config = apply_overrides(config, ["estimators.prob.terrain.model=footholds"])
    p = params_from_config("prob", config.estimators)
    assert isinstance(p, ProbParams)
    assert (p.sigma_d, p.clamp_differential, p.terrain.model) == (4.0, 0.9, "footholds")
    assert p.profile == "real"
    bad = apply_overrides(config, ["estimators.prob.sigma_dd=3"])
    with pytest.raises(ConfigError, match=r"estimators\.prob\.sigma_dd: unknown parameter"):
        params_from_config("prob", bad.estimators)
    with pytest.raises(ConfigError, match=r"estimators\.porb: unknown estimator; valid keys"):
        params_from_config("prob", {"porb": {}})
    assert isinstance(params_from_config("gm", None), GMParams)


def test_estimator_unavailable_names_the_missing_torques(
    sim: ModuleType, rail: RobotModel
) -> None:
    import dataclasses

    from contactlog.estimators import estimator_unavailable

    log = sim.static_log(rail, sim.standing_q(rail), 3, [0])
    no_tau = dataclasses.replace(log.state, tau=None)
    assert estimator_unavailable("prob", no_tau) is None
    assert estimator_unavailable("gm", log.state) is None
    for name in ("gm", "force-threshold", "dynamics-only"):
        reason = estimator_unavailable(name, no_tau)
        assert reason is not None and "torques" in reason


def test_align_dynamics_takes_a_mode_or_the_old_flag() -> None:
    assert estimator_params("prob").align_dynamics == "filter"
    assert estimator_params("prob", {"align_dynamics": "delay"}).align_dynamics == "delay"
    assert estimator_params("prob", {"align_dynamics": True}).align_dynamics == "delay"
    assert estimator_params("prob", {"align_dynamics": False}).align_dynamics == "none"
    with pytest.raises(ConfigError, match="align_dynamics"):
        estimator_params("prob", {"align_dynamics": "late"})


def test_the_light_name_list_is_the_registry() -> None:
    from contactlog.estimators.params import DEFAULT_ESTIMATORS, ESTIMATOR_NAMES
    from contactlog.estimators.registry import ESTIMATORS

    assert tuple(ESTIMATORS) == ESTIMATOR_NAMES
    assert set(DEFAULT_ESTIMATORS) <= set(ESTIMATOR_NAMES)
