"""The calibration as a YAML file: `contactlog calibrate --out`, `contactlog analyze --params`."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from contactlog.calibration.calibrate import CALIBRATED_KEYS, Calibration
from contactlog.errors import ConfigError
from contactlog.estimators.defaults import CalibratedValue
from contactlog.report.atomic import atomic_write_text

__all__ = ["PARAMS_FORMAT", "params_yaml", "read_params", "write_params"]

PARAMS_FORMAT = "contactlog-calibration"
_VERSION = 1


def params_yaml(calibration: Calibration, log: str, robot: str) -> str:
    """The calibration as YAML: its `estimators.prob` section is also valid configuration."""
    part = ("the whole log" if calibration.until_s is None
            else f"its first {calibration.until_s:g} s")
    header = [
        f"# contactlog calibrate {log}: the noise levels found in {part}",
        "# (contactlog analyze --params this-file uses them; pasted into a configuration",
        "# under `estimators:` they become given values)",
    ]
    data: dict[str, Any] = {
        "format": PARAMS_FORMAT,
        "format_version": _VERSION,
        "log": log,
        "robot": robot,
        "until_s": calibration.until_s,
        "seconds_used": round(calibration.seconds_used, 6),
        "confident_steps": {"contact": calibration.counts[0], "air": calibration.counts[1]},
        "passes": calibration.passes,
        "estimators": {"prob": {k: float(f"{v.value:.6g}")
                                for k, v in calibration.values.items()}},
        "how": {k: v.detail for k, v in calibration.values.items()},
        "notes": list(calibration.notes),
    }
    return "\n".join(header) + "\n" + yaml.safe_dump(data, sort_keys=False, width=1000)


def write_params(path: Path, calibration: Calibration, log: str, robot: str) -> Path:
    """Write `params_yaml` to `path` atomically; returns the path."""
    return atomic_write_text(path, params_yaml(calibration, log, robot))


def _bad(path: Path, why: str) -> ConfigError:
    return ConfigError(f"{path}: {why}; give a file written by `contactlog calibrate --out`")


def read_params(path: Path, robot: str | None = None) -> Calibration:
    """Read a calibration file; a `ConfigError` (one line) if it is not one, or if it was
    calibrated on another robot than `robot`."""
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise _bad(path, f"cannot read it ({err.strerror})") from None
    except (yaml.YAMLError, UnicodeDecodeError):
        raise _bad(path, "not valid YAML") from None
    if not isinstance(data, dict) or data.get("format") != PARAMS_FORMAT:
        raise _bad(path, f'not a calibration file (no "format: {PARAMS_FORMAT}")')
    if data.get("format_version") != _VERSION:
        raise _bad(path, f"format version {data.get('format_version')!r}, expected {_VERSION}")
    if robot is not None and data.get("robot") != robot:
        msg = (f"{path}: calibrated on robot {data.get('robot')!r}, but the log is {robot!r}; "
               "calibrate this log instead (contactlog calibrate LOG --out FILE)")
        raise ConfigError(msg)
    section = (data.get("estimators") or {}).get("prob")
    how = data.get("how") or {}
    if not isinstance(section, dict) or not isinstance(how, dict):
        raise _bad(path, "no estimators.prob mapping")
    values: dict[str, CalibratedValue] = {}
    for key, value in section.items():
        if key not in CALIBRATED_KEYS:
            raise _bad(path, f"estimators.prob.{key} is not a calibrated parameter "
                             f"(those are: {', '.join(CALIBRATED_KEYS)})")
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
            value
        ) or (key != "terrain.height" and value <= 0):
            raise _bad(path, f"estimators.prob.{key} = {value!r} is not a positive number")
        values[key] = CalibratedValue(float(value), f"from {path.name}: {how.get(key, '')}")
    until = data.get("until_s")
    counts = data.get("confident_steps") or {}
    return Calibration(
        values=values,
        until_s=None if until is None else float(until),
        seconds_used=float(data.get("seconds_used") or 0.0),
        counts=(int(counts.get("contact", 0)), int(counts.get("air", 0))),
        passes=int(data.get("passes") or 0),
        seconds=0.0,
        notes=tuple(str(n) for n in data.get("notes") or ()),
        source=str(path),
    )
