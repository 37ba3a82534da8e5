"""contactlog: when was each foot on the ground, and how good is my contact estimator?

The public Python API, for notebooks and scripts (imported lazily, so that `import
contactlog` stays cheap):

    analyze_log(path, config=None, estimators=("prob", "gm"), overrides=())  -> Analysis
    prepare_log(path, config=None, overrides=())      -> PreparedLog (state + rigid-body terms)
    analyze_prepared(prepared, estimators, overrides) -> Analysis
    read_recording(path, config=None)                 -> Recording
    reconstruct(recording, robot)                     -> RobotState
    load_robot(RobotSpec(preset="anymal_b"))          -> RobotModel
    compute_terms(robot, q, v, a, t=t)                -> RigidBodyTerms
    run_estimator(name, robot, terms, state, params)  -> ContactEstimate
"""

from __future__ import annotations

from typing import Any

from contactlog._lazy import lazy_attribute

__version__ = "0.1.0"

_LAZY = {
    "analyze_log": "contactlog.pipeline",
    "analyze_prepared": "contactlog.pipeline",
    "prepare_log": "contactlog.pipeline",
    "read_recording": "contactlog.io.read",
    "reconstruct": "contactlog.reconstruct.pipeline",
    "load_robot": "contactlog.robot.model",
    "RobotSpec": "contactlog.robot.spec",
    "compute_terms": "contactlog.robot.terms",
    "run_estimator": "contactlog.estimators.registry",
}

__all__ = [
    "RobotSpec",
    "__version__",
    "analyze_log",
    "analyze_prepared",
    "compute_terms",
    "load_robot",
    "prepare_log",
    "read_recording",
    "reconstruct",
    "run_estimator",
]


def __getattr__(name: str) -> Any:
    """Import the public API on first use."""
    return lazy_attribute(__name__, _LAZY, name)
