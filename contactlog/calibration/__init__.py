"""Self-calibration: the noise levels the estimators need, found in the log itself.

`calibrate` runs the probabilistic estimator once, takes the phases it is confident about
and fits the filter's own noise model there by maximum likelihood (docs/estimators.md,
"Calibration"). `write_params` and `read_params` store what it found as a YAML file that
`contactlog analyze --params` reads back.
"""

from __future__ import annotations

from contactlog.calibration.calibrate import CALIBRATED_KEYS, PROB_FAMILY, Calibration, calibrate

__all__ = ["CALIBRATED_KEYS", "PROB_FAMILY", "Calibration", "calibrate"]
