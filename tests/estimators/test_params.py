"""Estimator parameters: Table II defaults, the real profile, validation, the registry."""

from __future__ import annotations

from types import ModuleType

import pytest

from contactlog.errors import ConfigError, UsageError
from contactlog.estimators import (
    ESTIMATORS,
    ConstantTransitionParams,
    GMParams,
    ProbParams,
    estimator_params,
    run_estimator,
)
from contactlog.estimators.params import flatten_params
from contactlog.robot import RobotModel


def test_defaults_are_table_ii() -> None:
    p = estimator_params("prob")
    assert isinstance(p, ProbParams)
    assert p.sigma_qdd == 100.0  # w_qdd, joints
    assert (p.sigma_qd_base_linear, p.sigma_qd_joint) == (0.2, 0.3)  # w_qd
    assert (p.sigma_q_base_linear, p.sigma_q_joint) == (0.04, 0.02)  # w_q
    assert p.sigma_d == 2.0  # w_d, joints
    assert p.force_noise_scale == 1.0  # w_f = F_f
    assert p.terrain.sigma == 0.2  # w_pi
    # Not Table II: the free-foot speed prior (Table I's 25 rad/s actuator limit made a slow
    # swing foot look like contact) and the paper's 90 % clamp; see docs/estimators.md.
    assert p.joint_speed_limit == 3.0
    assert p.clamp_differential == 0.9
    assert p.clamp_differential_contact == 0.75
    assert (p.threshold_on, p.threshold_off) == (0.8, 0.2)
    assert p.impact.method == "deterministic"
    assert p.impact.samples == 500


def test_real_profile_is_noisier_and_clamps_the_differential_term() -> None:
    sim = estimator_params("prob")
    real = estimator_params("prob", profile="real")
    assert isinstance(sim, ProbParams) and isinstance(real, ProbParams)
    assert real.clamp_differential == 0.9
    assert real.sigma_d > sim.sigma_d
    assert real.sigma_qdd > sim.sigma_qdd
    # The user's mapping wins over the profile.
    mine = estimator_params("prob", {"clamp_differential": 0.95}, profile="real")
    assert isinstance(mine, ProbParams)
    assert mine.clamp_differential == 0.95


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
    flat = flatten_params(ProbParams())
    assert flat["sigma_d"] == 2.0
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
