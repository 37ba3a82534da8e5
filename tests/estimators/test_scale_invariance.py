"""Known answers of scale invariance: a robot scaled in mass or in size, moving the same way,
gets the same estimates from the defaults.

Mass: every link's mass and inertia times k; the same joint motion needs k times the torques.
Size: every length times s, masses kept (inertias times s^2); the same motion is the Froude-
similar one: time (and the sample period) times sqrt(s), torques times s. Either way the
dynamics are exactly similar, so defaults that are multiples of the robot's scales must give
the same probabilities; an absolute default (a threshold in newtons, a noise in N m or m)
would not. The logs come from the tests' own pinocchio forward dynamics (conftest.py).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from contactlog.calibration import calibrate
from contactlog.estimators import estimator_params, run_estimator
from contactlog.robot import RobotModel, RobotSpec, load_robot
from contactlog.robot.presets import get_preset

TOLERANCE = 1e-6
"""Largest |p - p_reference| allowed: the similarity is exact, so only rounding differs."""

CASES = [(0.1, 1.0), (10.0, 1.0), (1.0, 0.1), (1.0, 10.0), (3.0, 0.3)]
"""(k, s): mass and length factors over the issue's range 0.1-10."""


def _times(text: str | None, factor: float) -> str:
    return " ".join(repr(float(x) * factor) for x in (text or "0 0 0").split())


def scaled_urdf(src: Path, dst: Path, mass: float, length: float) -> Path:
    """`src` with masses times `mass` and lengths times `length` (inertias follow both)."""
    tree = ET.parse(src)
    for node in tree.iter():
        if node.tag == "origin":
            node.set("xyz", _times(node.get("xyz"), length))
        elif node.tag == "mass":
            node.set("value", repr(float(node.get("value", "0")) * mass))
        elif node.tag == "inertia":
            for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                node.set(key, repr(float(node.get(key, "0")) * mass * length**2))
        elif node.tag == "sphere":
            node.set("radius", repr(float(node.get("radius", "0")) * length))
        elif node.tag == "box":
            node.set("size", _times(node.get("size"), length))
        elif node.tag == "cylinder":
            for key in ("radius", "length"):
                node.set(key, repr(float(node.get(key, "0")) * length))
        elif node.tag == "limit" and node.get("effort") is not None:
            node.set("effort", repr(float(node.get("effort", "0")) * mass * length))
    tree.write(dst)
    return dst


def _robot(tmp: Path, k: float, s: float) -> RobotModel:
    preset = get_preset("anymal_b")
    path = scaled_urdf(preset.urdf_path(), tmp / f"anymal_k{k}_s{s}.urdf", k, s)
    return load_robot(RobotSpec(preset=None, urdf=path, feet=preset.feet, base="floating",
                                foot_radius=preset.foot_radius * s))


def _takeoff(sim: ModuleType, robot: RobotModel, k: float, s: float) -> Any:
    """The take-off scenario of test_probabilistic, Froude-similar for (k, s)."""
    return sim.takeoff_log(robot, stance=30, steps=52, lift=150.0,
                           gains=(150.0 * k * s, 5.0 * k * s**1.5), dt=sim.DT * math.sqrt(s))


def _fall(sim: ModuleType, robot: RobotModel, k: float, s: float) -> Any:
    """A fall from 0.3 leg heights with a leg swinging: air throughout."""
    q = sim.lifted_q(robot, 0.2 * s)
    v0 = np.zeros(robot.nv)
    v0[robot.legs[0].v_idx] = 2.0 / math.sqrt(s)  # rad/s: the same motion, Froude time
    return sim.simulate(robot, q, 50, sim.pd(robot, q, 100.0 * k * s, 4.0 * k * s**1.5),
                        lambda i: [], v0=v0, dt=sim.DT * math.sqrt(s))


@pytest.fixture(scope="module")
def reference(sim: ModuleType, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    robot = _robot(tmp_path_factory.mktemp("ref"), 1.0, 1.0)
    return {"takeoff": _takeoff(sim, robot, 1.0, 1.0), "fall": _fall(sim, robot, 1.0, 1.0),
            "robot": robot}


def _estimates(robot: RobotModel, log: Any, calibrated: bool) -> dict[str, Any]:
    cal = calibrate(robot, log.terms, log.state).values if calibrated else None
    return {name: run_estimator(name, robot, log.terms, log.state, calibrated=cal if
                                name == "prob" else None)
            for name in ("prob", "gm", "force-threshold")}


@pytest.mark.parametrize(("k", "s"), CASES)
def test_default_estimates_do_not_depend_on_the_robot_scale(
    sim: ModuleType, reference: dict[str, Any], tmp_path: Path, k: float, s: float
) -> None:
    robot = _robot(tmp_path, k, s)
    assert robot.total_mass == pytest.approx(k * reference["robot"].total_mass)
    for scenario, make in (("takeoff", _takeoff), ("fall", _fall)):
        ref_log, log = reference[scenario], make(sim, robot, k, s)
        # The scenario really is the same motion, scaled.
        np.testing.assert_allclose(log.state.q[:, 7:], ref_log.state.q[:, 7:], atol=1e-8)
        assert log.state.tau is not None and ref_log.state.tau is not None
        np.testing.assert_allclose(log.state.tau, ref_log.state.tau * k * s,
                                   atol=1e-9 * k * s * np.abs(ref_log.state.tau).max())
        for calibrated in (False, True):
            ref = _estimates(reference["robot"], ref_log, calibrated)
            got = _estimates(robot, log, calibrated)
            for name in ref:
                dp = np.abs(got[name].probability - ref[name].probability).max()
                assert dp < TOLERANCE, (scenario, name, calibrated, dp)
                np.testing.assert_array_equal(got[name].contact, ref[name].contact)
            assert ref["prob"].contact.any() or scenario == "fall"


def test_an_absolute_threshold_is_what_breaks_it(
    sim: ModuleType, reference: dict[str, Any], tmp_path: Path
) -> None:
    """The control: GM's old 30 N threshold on a robot a tenth of the mass detects nothing."""
    robot = _robot(tmp_path, 0.1, 1.0)
    log = _takeoff(sim, robot, 0.1, 1.0)
    scaled = run_estimator("gm", robot, log.terms, log.state)
    fixed = run_estimator("gm", robot, log.terms, log.state,
                          estimator_params("gm", {"threshold_on": 30.0}))
    ref = run_estimator("gm", reference["robot"], reference["takeoff"].terms,
                        reference["takeoff"].state)
    np.testing.assert_array_equal(scaled.contact, ref.contact)
    assert ref.contact.mean() > 0.5 and not fixed.contact.any()
