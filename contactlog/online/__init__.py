"""The streaming step API: the probabilistic contact estimator one sample at a time.

    import contactlog.online as online
    robot = contactlog.load_robot(contactlog.RobotSpec(preset="anymal_b"))
    est = online.Estimator(robot, online.online_params(robot), sample_rate=400.0)
    p = est.step(online.Sample(t=t, q=q, v=v, tau=tau, imu=imu, base=base))
    p.probability, p.contact          # per foot, as contactlog analyze computes them

See docs/online.md. The numbers equal the batch path's (`contactlog.pipeline`) to 1e-9,
sample by sample; `online_params_for_log` and `samples_from_recording` replay a log.
"""

from __future__ import annotations

from contactlog.online.estimator import Estimator
from contactlog.online.params import online_params, online_params_for_log
from contactlog.online.replay import estimator_for_log, samples_from_recording
from contactlog.online.sample import BaseSample, ImuSample, Sample, StepResult

__all__ = [
    "BaseSample",
    "Estimator",
    "ImuSample",
    "Sample",
    "StepResult",
    "estimator_for_log",
    "online_params",
    "online_params_for_log",
    "samples_from_recording",
]
