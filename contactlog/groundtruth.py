"""Ground-truth contact labels from every source a log may have (method.md section 5).

Sources: measured foot forces (thresholds from each foot's own force distribution, or
multiples of the robot's weight per foot), contact switches (debounced), motion-capture foot
heights (within a multiple of the foot radius of the stance level), hand labels, and a
simulator's exact flags or forces. Parameters: `contactlog.evalparams.GroundTruthParams`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.evalparams import (
    SOURCE_FORCES,
    SOURCE_HEIGHT,
    SOURCE_LABELS,
    SOURCE_SIMULATOR,
    SOURCE_SWITCH,
    SOURCES,
    GroundTruthParams,
)
from contactlog.io.recording import ContactTruth, FootForces, FootSignal, Recording

if TYPE_CHECKING:
    from contactlog.robot.model import RobotModel

__all__ = [
    "SOURCE_FORCES",
    "SOURCE_HEIGHT",
    "SOURCE_LABELS",
    "SOURCE_SIMULATOR",
    "SOURCE_SWITCH",
    "ContactLabels",
    "FootEvents",
    "ForceLevels",
    "GroundTruth",
    "GroundTruthParams",
    "LabelScales",
    "enforce_min_durations",
    "events",
    "force_levels",
    "ground_truth",
    "hysteresis",
    "labels_from_forces",
    "labels_from_hand",
    "labels_from_height",
    "labels_from_switch",
    "labels_from_truth",
    "min_duration_filter",
    "phases",
    "recording_feet",
    "remove_bias",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class LabelScales:
    """The robot's scales the label defaults are multiples of."""

    weight_per_foot: float
    """N: mass g / number of feet (`contactlog.robot.scales`)."""
    foot_radius: float
    """m: the foot sphere's radius."""

    @classmethod
    def from_robot(cls, robot: RobotModel) -> LabelScales:
        """From a robot model (its weight per foot by `contactlog.robot.scales`)."""
        from contactlog.robot.scales import robot_scales

        return cls(robot_scales(robot).weight_per_foot, robot.foot_radius)


@dataclass(frozen=True)
class ContactLabels:
    """Labelled contact per step and foot. Shapes: T steps, F feet."""

    feet: tuple[str, ...]
    t: FloatArray
    """(T,) seconds."""
    contact: BoolArray
    """(T, F) True = foot on the ground."""
    source: str
    """One of `contactlog.evalparams.SOURCES`."""
    description: str = ""
    """How the labels were made, one line, with the values used."""
    valid: BoolArray | None = None
    """(T, F) False where the label is unknown (no truth there), excluded from evaluation."""
    details: Mapping[str, Mapping[str, float | str]] = field(default_factory=dict)
    """Per foot, the effective labelling values (thresholds, levels, how they were found)."""

    def foot_index(self, foot: str) -> int:
        """Column of `foot`; DataError if the labels do not have it."""
        if foot not in self.feet:
            raise DataError(
                f"ground truth ({self.source}) has no foot {foot!r}; it has {list(self.feet)}"
            )
        return self.feet.index(foot)


@dataclass(frozen=True)
class FootEvents:
    """Touch-down (rising edge) and take-off (falling edge) of one foot's contact sequence."""

    foot: str
    touchdown_idx: IntArray
    """Indices k with contact[k] and not contact[k-1]."""
    takeoff_idx: IntArray
    """Indices k with not contact[k] and contact[k-1]."""
    touchdown_t: FloatArray
    takeoff_t: FloatArray


@dataclass(frozen=True)
class GroundTruth:
    """Every label set a log gives, and which one is the default ground truth."""

    labels: Mapping[str, ContactLabels]
    """Source name -> labels."""
    primary: str | None
    """Key of the default ground truth, None if the log has none."""
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    """The notes that are warnings (a foot without stance or air): also logged."""

    @property
    def default(self) -> ContactLabels | None:
        """The default ground truth, or None."""
        return None if self.primary is None else self.labels[self.primary]


def phases(contact: BoolArray) -> tuple[IntArray, IntArray]:
    """Runs of True in a 1-D bool array as (starts, ends), ends exclusive."""
    c = np.asarray(contact, dtype=np.int8)
    d = np.diff(np.concatenate(([0], c, [0])))
    starts = np.flatnonzero(d == 1).astype(np.int64)
    ends = np.flatnonzero(d == -1).astype(np.int64)
    return starts, ends


def hysteresis(signal: FloatArray, f_on: float, f_off: float) -> BoolArray:
    """Contact when `signal` rises above `f_on`, air when it falls below `f_off`.

    Between the thresholds (and at NaN samples) the previous state is held; samples before
    the first decisive one take that one's state.
    """
    s = np.asarray(signal, dtype=np.float64)
    on = s > f_on
    off = s < f_off
    decisive = on | off
    if not decisive.any():
        return np.zeros(s.shape, dtype=np.bool_)
    idx = np.where(decisive, np.arange(s.size), -1)
    idx = np.maximum.accumulate(idx)
    idx[idx < 0] = int(np.flatnonzero(decisive)[0])
    result: BoolArray = on[idx]
    return result


def min_duration_filter(
    contact: BoolArray, t: FloatArray, min_contact_s: float, min_air_s: float
) -> tuple[BoolArray, int, int]:
    """Fill air gaps shorter than `min_air_s`, then drop contacts shorter than `min_contact_s`;
    returns the labels and how many gaps were filled and contacts dropped.

    A phase's duration is t[end] - t[start] (end exclusive; the last sample counts one step).
    Phases touching either end of the record are kept: their true length is unknown. A
    filled gap keeps the stance's first touch-down (no edge is moved).
    """
    c = np.array(contact, dtype=np.bool_, copy=True)
    n = c.size
    if n < 2:
        return c, 0, 0
    step = float(np.median(np.diff(t)))

    def duration(start: int, end: int) -> float:
        return float(t[end] - t[start]) if end < n else float(t[n - 1] - t[start]) + step

    filled = dropped = 0
    if min_air_s > 0.0:
        starts, ends = phases(~c)
        for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
            if s > 0 and e < n and duration(s, e) < min_air_s:
                c[s:e] = True
                filled += 1
    if min_contact_s > 0.0:
        starts, ends = phases(c)
        for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
            if s > 0 and e < n and duration(s, e) < min_contact_s:
                c[s:e] = False
                dropped += 1
    return c, filled, dropped


def enforce_min_durations(
    contact: BoolArray, t: FloatArray, min_contact_s: float, min_air_s: float
) -> BoolArray:
    """`min_duration_filter` without the counts."""
    return min_duration_filter(contact, t, min_contact_s, min_air_s)[0]


def _unit(normal: tuple[float, float, float]) -> FloatArray:
    e = np.asarray(normal, dtype=np.float64)
    unit: FloatArray = e / np.linalg.norm(e)
    return unit


def remove_bias(
    force: FloatArray, t: FloatArray, params: GroundTruthParams
) -> tuple[FloatArray, FloatArray]:
    """Subtract each foot's sensor bias (`bias: initial | air`); returns (corrected (T,F,3),
    bias (F,3)). `none` and `auto` subtract nothing here (auto levels carry their own)."""
    f = np.asarray(force, dtype=np.float64)
    bias = np.zeros((f.shape[1], 3))
    if params.bias == "initial":
        window = t <= t[0] + params.bias_window_s
        with np.errstate(invalid="ignore"):
            bias = np.nanmean(f[window], axis=0) if window.any() else bias
    elif params.bias == "air":
        normal = f @ _unit(params.normal)
        for i in range(f.shape[1]):
            col = normal[:, i]
            finite = np.isfinite(col)
            if not finite.any():
                continue
            cut = np.quantile(col[finite], params.bias_quantile)
            low = finite & (col <= cut)
            bias[i] = np.median(f[low, i, :], axis=0)
    bias = np.nan_to_num(bias)
    corrected: FloatArray = f - bias[None, :, :]
    return corrected, bias


@dataclass(frozen=True)
class ForceLevels:
    """One foot's air and stance levels, from its own force distribution."""

    air: float
    """Median reading in the air: the sensor's bias."""
    noise: float
    """1.4826 x MAD of the air readings (at least half the reading's quantization step)."""
    stance: float
    """Median reading in stance."""
    split: float
    """The reading that separates the two."""
    stance_fraction: float


def _otsu(x: FloatArray, bins: int = 256) -> float | None:
    """Otsu's threshold (largest between-class variance) of a 1-D sample, or None."""
    lo, hi = np.quantile(x, [0.001, 0.999])
    if not hi > lo:
        return None
    hist, edges = np.histogram(np.clip(x, lo, hi), bins=bins, range=(lo, hi))
    centers = 0.5 * (edges[:-1] + edges[1:])
    w0 = np.cumsum(hist).astype(np.float64)
    w1 = w0[-1] - w0
    m0 = np.cumsum(hist * centers)
    with np.errstate(divide="ignore", invalid="ignore"):
        between = w0 * w1 * (m0 / w0 - (m0[-1] - m0) / w1) ** 2
    between = np.nan_to_num(between[:-1], nan=-1.0)
    return float(edges[int(np.argmax(between)) + 1])


def _noise(x: FloatArray) -> float:
    """Robust spread: 1.4826 MAD, at least half the smallest step between distinct values."""
    med = float(np.median(x))
    mad = 1.4826 * float(np.median(np.abs(x - med)))
    distinct = np.unique(x)
    step = float(np.min(np.diff(distinct))) if distinct.size > 1 else 0.0
    return max(mad, 0.5 * step, 1e-12 * max(1.0, abs(med)))


def force_levels(
    signal: FloatArray,
    separation: float = 10.0,
    min_fraction: float = 0.02,
    *,
    at_bottom: bool = True,
) -> ForceLevels | None:
    """The air and stance levels of a foot's force signal, or None when it has no two.

    Otsu's threshold splits the readings, and again the lower part, down to parts smaller
    than `min_fraction` of the samples. Going back up from the deepest, the first split whose
    lower part is a tight cluster at the bottom of the readings is the edge of the air: with
    that part's median `a` and noise `s` (1.4826 MAD), the split lies at least 3 s above `a`
    (it does not cut the air noise in two), the median of every reading above it lies at least
    `separation` s above `a`, and no more than 0.5 % of the readings lie below `a - 6 s` (the
    cluster holds the lowest readings: a loaded foot's lower load level is not air). Its lower
    part gives the air level and noise, every reading above it the stance level; both must
    hold `min_fraction` of the samples. `at_bottom=False` drops the last condition (heights:
    a foot pressing into soft ground reads a little below its stance level).
    """
    x = np.asarray(signal, dtype=np.float64)
    x = x[np.isfinite(x)]
    n = x.size
    if n < 20:
        return None
    chain: list[tuple[float, FloatArray]] = []
    cur = x
    while True:
        split = _otsu(cur)
        if split is None:
            break
        low, high = cur[cur < split], cur[cur >= split]
        if low.size < min_fraction * n or high.size < min_fraction * n:
            break
        chain.append((split, low))
        cur = low
    bottom = float(np.quantile(x, 0.005))
    for split, low in reversed(chain):
        noise = _noise(low)
        air = float(np.median(low))
        stance = x[x >= split]
        if (
            (split - air) / noise >= 3.0
            and (float(np.median(stance)) - air) / noise >= separation
            and (not at_bottom or bottom >= air - 6.0 * noise)
        ):
            return ForceLevels(air, noise, float(np.median(stance)), split, stance.size / n)
    return None


def _force_signal(
    forces: FootForces, corrected: FloatArray, i: int, p: GroundTruthParams
) -> FloatArray:
    """The scalar a foot's labels threshold: a one-axis reading as is, else the normal
    component or the norm of the force vector."""
    f = corrected[:, i, :]
    axes = forces.foot_axes(i)
    if len(axes) == 1:
        return np.asarray(f[:, "xyz".index(axes)], dtype=np.float64)
    if p.component == "normal":
        return np.asarray(f @ _unit(p.normal), dtype=np.float64)
    return np.asarray(np.linalg.norm(f, axis=1), dtype=np.float64)


def _dt(t: FloatArray) -> float:
    return float(np.median(np.diff(t))) if t.size > 1 else 0.0


def _merge_note(
    name: str, foot: str, *, filled: int, dropped: int, c: float, a: float
) -> str | None:
    if not (filled or dropped):
        return None
    parts = []
    if filled:
        parts.append(f"{filled} air gaps shorter than {a * 1e3:.3g} ms filled")
    if dropped:
        parts.append(f"{dropped} contacts shorter than {c * 1e3:.3g} ms dropped")
    return f"{name} {foot}: {', '.join(parts)} (min_air_s / min_contact_s)"


def labels_from_forces(
    t: FloatArray,
    forces: FootForces,
    params: GroundTruthParams | None = None,
    scales: LabelScales | None = None,
) -> ContactLabels:
    """Labels from measured foot forces: per foot thresholds, hysteresis, minimum durations.

    Thresholds: `f_on`/`f_off` when the configuration gives them; else `thresholds: auto`
    takes each foot's air and stance levels from its readings (`force_levels`) and sets
    `f_on = air + auto_on (stance - air)`, `f_off = air + auto_off (stance - air)` (at least
    `auto_noise` noise deviations above the air level); a foot without two levels, and
    `thresholds: scaled`, use `f_on_weight` / `f_off_weight` times the weight per foot.
    """
    p = params or GroundTruthParams()
    f = np.asarray(forces.force, dtype=np.float64)
    if f.ndim != 3 or f.shape[0] != t.shape[0] or f.shape[2] != 3:
        raise DataError(
            f"foot forces have shape {f.shape}, expected ({t.shape[0]}, F, 3) on the log's clock"
        )
    tt = np.asarray(t, dtype=np.float64)
    corrected, bias = remove_bias(f, tt, p)
    min_c, min_a = p.min_durations(_dt(tt))
    contact = np.zeros(f.shape[:2], dtype=np.bool_)
    details: dict[str, dict[str, float | str]] = {}
    valid = np.ones(f.shape[:2], dtype=bool) if forces.valid is None else forces.valid.copy()
    merges: list[str] = []
    per_foot: list[str] = []
    for i, foot in enumerate(forces.feet):
        signal = _force_signal(forces, corrected, i, p)
        signal = np.where(valid[:, i], signal, np.nan)
        valid[:, i] &= np.isfinite(signal)
        f_on, f_off, how = _thresholds(signal, p, scales, foot)
        raw = hysteresis(signal, f_on, f_off)
        contact[:, i], filled, dropped = min_duration_filter(raw, tt, min_c, min_a)
        note = _merge_note("force labels", foot, filled=filled, dropped=dropped, c=min_c, a=min_a)
        if note:
            merges.append(note)
        details[foot] = {"f_on": f_on, "f_off": f_off, "thresholds": how}
        if p.bias in ("initial", "air"):
            details[foot]["bias"] = float(bias[i] @ _unit(p.normal))
        axes = forces.foot_axes(i)
        if len(axes) == 1:
            details[foot]["sensor"] = "one-axis"
        per_foot.append(f"{foot} on > {f_on:.4g}, off < {f_off:.4g} ({how})")
    signal_name = "normal component" if p.component == "normal" else "force norm"
    if forces.axes and all(len(a) == 1 for a in forces.axes):
        signal_name = "one-axis normal reading"
    description = (
        f"force sensors ({signal_name}, bias {p.bias}; {'; '.join(per_foot)}; "
        f"{p.describe_durations(_dt(tt))})"
    )
    if p.bias in ("initial", "air"):
        worst = float(np.max(np.abs(bias))) if bias.size else 0.0
        description += f"; largest removed bias {worst:.3g} N"
    if merges:
        description += "; " + "; ".join(merges)
    return ContactLabels(
        feet=tuple(forces.feet),
        t=tt,
        contact=contact,
        source=SOURCE_FORCES,
        description=description,
        valid=None if bool(valid.all()) else valid,
        details=details,
    )


def _thresholds(
    signal: FloatArray, p: GroundTruthParams, scales: LabelScales | None, foot: str
) -> tuple[float, float, str]:
    """(f_on, f_off, how) of one foot, in the signal's units."""
    if p.f_on is not None and p.f_off is not None:
        return p.f_on, p.f_off, "given, N"
    if p.thresholds == "auto":
        lv = force_levels(signal, p.auto_separation, p.auto_min_fraction)
        if lv is not None:
            load = lv.stance - lv.air
            off = lv.air + max(p.auto_off * load, p.auto_noise * lv.noise)
            on = max(lv.air + p.auto_on * load, off + (p.auto_on - p.auto_off) * load)
            return (
                on,
                off,
                f"auto: air {lv.air:.3g} +- {lv.noise:.2g}, stance {lv.stance:.4g}",
            )
    if scales is None:
        raise DataError(
            f"foot forces of {foot}: no separate air and stance levels in the readings, and no "
            "robot scales for the fallback thresholds; give ground_truth.f_on and f_off (N)"
        )
    w = scales.weight_per_foot
    why = "scaled" if p.thresholds == "scaled" else "fallback, the readings show no two levels"
    return (
        p.f_on_weight * w,
        p.f_off_weight * w,
        f"{why}: {p.f_on_weight:g}/{p.f_off_weight:g} x weight per foot {w:.4g} N",
    )


def _debounced(
    name: str, t: FloatArray, sig: FootSignal, p: GroundTruthParams
) -> tuple[BoolArray, list[str]]:
    """0/1 per-foot signal held through invalid samples, with the minimum durations applied."""
    min_c, min_a = p.min_durations(_dt(t))
    out = np.zeros(sig.valid.shape, dtype=np.bool_)
    notes: list[str] = []
    for i, foot in enumerate(sig.feet):
        raw = np.where(sig.valid[:, i], sig.values[:, i], np.nan)
        c = hysteresis(raw, 0.5, 0.5)
        out[:, i], filled, dropped = min_duration_filter(c, t, min_c, min_a)
        note = _merge_note(name, foot, filled=filled, dropped=dropped, c=min_c, a=min_a)
        if note:
            notes.append(note)
    return out, notes


def labels_from_switch(
    t: FloatArray, switch: FootSignal, params: GroundTruthParams | None = None
) -> ContactLabels:
    """Labels from contact switches (1 = closed), debounced by the minimum phase durations:
    short air gaps are filled and short contacts dropped, the first edge kept (no delay)."""
    p = params or GroundTruthParams()
    tt = np.asarray(t, dtype=np.float64)
    contact, merges = _debounced("switch", tt, switch, p)
    description = f"contact switches {switch.source} (debounce: {p.describe_durations(_dt(tt))})"
    if merges:
        description += "; " + "; ".join(merges)
    return ContactLabels(
        tuple(switch.feet), tt, contact, SOURCE_SWITCH, description,
        None if bool(switch.valid.all()) else switch.valid.copy(),
    )  # fmt: skip


def labels_from_hand(t: FloatArray, labels: FootSignal) -> ContactLabels:
    """Hand-made labels (1 = contact) as given; where a foot is unlabelled it is not scored."""
    tt = np.asarray(t, dtype=np.float64)
    contact = np.where(labels.valid, labels.values >= 0.5, False)
    return ContactLabels(
        tuple(labels.feet), tt, np.asarray(contact, dtype=np.bool_), SOURCE_LABELS,
        f"hand labels {labels.source} (used as given: no thresholds, no minimum durations)",
        None if bool(labels.valid.all()) else labels.valid.copy(),
    )  # fmt: skip


def labels_from_height(
    t: FloatArray,
    mocap: FootSignal,
    params: GroundTruthParams | None = None,
    scales: LabelScales | None = None,
) -> ContactLabels:
    """Labels from motion-capture foot heights: contact while the foot is within
    `height_on` foot radii of its stance level, air above `height_off` (hysteresis), minimum
    durations applied. The stance level is `ground_height`, else each foot's lower height
    level (`force_levels` on the negated height). Samples in mocap gaps are not scored."""
    p = params or GroundTruthParams()
    tt = np.asarray(t, dtype=np.float64)
    if scales is None:
        raise DataError("height labels need the robot's foot radius; pass LabelScales")
    r = scales.foot_radius
    if r <= 0.0:
        raise DataError(
            "height labels: the robot's foot radius is 0; set robot.foot_radius (m)"
        )
    z = np.where(mocap.valid, mocap.values[..., 2], np.nan)
    min_c, min_a = p.min_durations(_dt(tt))
    contact = np.zeros(z.shape, dtype=np.bool_)
    details: dict[str, dict[str, float | str]] = {}
    levels: dict[str, float] = {}
    for i, foot in enumerate(mocap.feet):
        if p.ground_height is not None:
            levels[foot] = p.ground_height
            continue
        # The stance level is the lowest tight cluster of heights: force_levels' "air".
        lv = force_levels(z[:, i], p.auto_separation, p.auto_min_fraction, at_bottom=False)
        if lv is not None:
            levels[foot] = lv.air
    fallback = min(levels.values()) if levels else None
    merges: list[str] = []
    per_foot: list[str] = []
    for i, foot in enumerate(mocap.feet):
        level = levels.get(foot)
        how = "given" if p.ground_height is not None else "its lower height level"
        if level is None:
            finite = z[:, i][np.isfinite(z[:, i])]
            level = fallback if fallback is not None else float(np.quantile(finite, 0.05))
            how = "the other feet's level" if fallback is not None else "its 5th percentile"
        h = z[:, i] - level
        raw = hysteresis(-h, -p.height_on * r, -p.height_off * r)
        contact[:, i], filled, dropped = min_duration_filter(raw, tt, min_c, min_a)
        note = _merge_note("height labels", foot, filled=filled, dropped=dropped, c=min_c, a=min_a)
        if note:
            merges.append(note)
        details[foot] = {"stance_height_m": level, "level": how}
        per_foot.append(f"{foot} stance at z = {level:.4g} m ({how})")
    description = (
        f"motion-capture foot height {mocap.source} (contact below {p.height_on:g}, air above "
        f"{p.height_off:g} x foot radius {r:g} m over the stance level; {'; '.join(per_foot)}; "
        f"{p.describe_durations(_dt(tt))})"
    )
    if merges:
        description += "; " + "; ".join(merges)
    valid = mocap.valid.copy()
    return ContactLabels(
        tuple(mocap.feet), tt, contact, SOURCE_HEIGHT, description,
        None if bool(valid.all()) else valid, details,
    )  # fmt: skip


def labels_from_truth(
    t: FloatArray,
    truth: ContactTruth | None,
    params: GroundTruthParams | None = None,
    truth_forces: FootForces | None = None,
) -> ContactLabels:
    """Labels from a simulator's exact contact flags (else its exact forces: contact while the
    normal force is positive), with the minimum phase durations applied.

    Rigid impacts bounce in simulation (contact 25 ms, air 2 ms, contact ...); filling short
    air gaps makes one stance per step. Pass `min_air_s=0, min_contact_s=0` for the raw flags.
    """
    p = params or GroundTruthParams()
    tt = np.asarray(t, dtype=np.float64)
    if truth is not None:
        c = np.asarray(truth.contact, dtype=np.bool_)
        feet = tuple(truth.feet)
        valid = truth.valid
        what = "simulator contact flags"
    elif truth_forces is not None:
        normal = truth_forces.force @ _unit(p.normal)
        c = np.asarray(np.nan_to_num(normal) > 0.0)
        feet = tuple(truth_forces.feet)
        valid = truth_forces.valid
        what = "simulator exact normal force > 0"
    else:
        raise DataError("labels_from_truth needs contact flags or exact forces")
    if c.ndim != 2 or c.shape[0] != tt.shape[0]:
        raise DataError(
            f"contact truth has shape {c.shape}, expected ({tt.shape[0]}, F) on the log's clock"
        )
    min_c, min_a = p.min_durations(_dt(tt))
    out = np.zeros(c.shape, dtype=np.bool_)
    merges: list[str] = []
    for i, foot in enumerate(feet):
        out[:, i], filled, dropped = min_duration_filter(c[:, i], tt, min_c, min_a)
        note = _merge_note("simulator", foot, filled=filled, dropped=dropped, c=min_c, a=min_a)
        if note:
            merges.append(note)
    description = f"{what} ({p.describe_durations(_dt(tt))})"
    if merges:
        description += "; " + "; ".join(merges)
    return ContactLabels(
        feet, tt, out, SOURCE_SIMULATOR, description,
        None if valid is None or bool(valid.all()) else valid.copy(),
    )  # fmt: skip


def _coverage_warnings(labels: ContactLabels) -> list[str]:
    """A foot whose valid labels hold no stance, or no air: its scores mean little."""
    out: list[str] = []
    for i, foot in enumerate(labels.feet):
        v = np.ones(labels.t.size, dtype=bool) if labels.valid is None else labels.valid[:, i]
        c = labels.contact[v, i]
        if c.size == 0:
            out.append(f"ground truth {labels.source}: {foot} has no labelled sample")
        elif not c.any():
            out.append(
                f"ground truth {labels.source}: {foot} has no stance in its labels (F1 and "
                f"recall mean nothing for it); check the labelling ({labels.description})"
            )
        elif c.all():
            out.append(
                f"ground truth {labels.source}: {foot} has no air phase in its labels "
                "(touch-down and take-off delays and failures cannot be scored); check the "
                "labelling"
            )
    return out


def ground_truth(
    recording: Recording,
    params: GroundTruthParams | None = None,
    scales: LabelScales | None = None,
) -> GroundTruth:
    """Every label set the recording supports; the default follows `params.source`.

    `scales` (the robot's weight per foot and foot radius) are needed by the height labels
    and by force thresholds that fall back to multiples of the weight per foot."""
    p = params or GroundTruthParams()
    t = recording.t
    labels: dict[str, ContactLabels] = {}
    if recording.foot_forces is not None:
        labels[SOURCE_FORCES] = labels_from_forces(t, recording.foot_forces, p, scales)
    if recording.switch is not None:
        labels[SOURCE_SWITCH] = labels_from_switch(t, recording.switch, p)
    if recording.mocap is not None:
        labels[SOURCE_HEIGHT] = labels_from_height(t, recording.mocap, p, scales)
    if recording.labels is not None:
        labels[SOURCE_LABELS] = labels_from_hand(t, recording.labels)
    if recording.truth is not None or recording.truth_forces is not None:
        labels[SOURCE_SIMULATOR] = labels_from_truth(
            t, recording.truth, p, recording.truth_forces
        )
    labels = {k: labels[k] for k in SOURCES if k in labels}
    if p.source == "auto":
        primary = next(iter(labels), None)
    elif p.source in labels:
        primary = p.source
    else:
        what = {
            SOURCE_FORCES: "foot forces (topics.foot_forces, force/<foot>/* columns)",
            SOURCE_SWITCH: "contact switches (topics.foot_contact, switch/<foot>/contact)",
            SOURCE_HEIGHT: "mocap foot positions (topics.mocap, mocap/<foot>/position/*)",
            SOURCE_LABELS: "hand labels (topics.contact_labels, label/<foot>/contact)",
            SOURCE_SIMULATOR: "simulator contact flags or exact forces",
        }[p.source]
        have = ", ".join(labels) or "none"
        raise DataError(
            f"{recording.path}: ground_truth.source is {p.source!r} but the log has no "
            f"{what}; sources it has: {have}; set ground_truth.source: auto"
        )
    notes: list[str] = []
    warnings: list[str] = []
    if primary is None:
        notes.append(
            "the log has no ground truth (no foot forces, switches, mocap feet, hand labels "
            "or simulator flags)"
        )
    elif len(labels) > 1:
        others = ", ".join(k for k in labels if k != primary)
        notes.append(f"default ground truth: {primary}; also evaluated against: {others}")
    for lab in labels.values():
        for foot in sorted(set(recording_feet(recording)) - set(lab.feet)):
            if lab.source == primary:
                notes.append(f"ground truth {lab.source}: none for {foot} (not scored)")
        warnings.extend(_coverage_warnings(lab))
    notes.extend(warnings)
    return GroundTruth(
        labels=labels, primary=primary, notes=tuple(notes), warnings=tuple(warnings)
    )


def recording_feet(recording: Recording) -> tuple[str, ...]:
    """Every foot named by any ground-truth signal of the recording."""
    feet: dict[str, None] = {}
    for src in (recording.foot_forces, recording.truth, recording.truth_forces):
        if src is not None:
            feet.update(dict.fromkeys(src.feet))
    for sig in (recording.switch, recording.mocap, recording.labels):
        if sig is not None:
            feet.update(dict.fromkeys(sig.feet))
    return tuple(feet)


def events(contact: BoolArray, t: FloatArray, feet: tuple[str, ...]) -> tuple[FootEvents, ...]:
    """Touch-down and take-off indices and times of each foot of a (T, F) contact array."""
    c = np.asarray(contact, dtype=np.bool_)
    if c.ndim != 2 or c.shape[1] != len(feet):
        raise DataError(f"contact has shape {c.shape}, expected (T, {len(feet)})")
    out: list[FootEvents] = []
    for i, foot in enumerate(feet):
        col = c[:, i]
        rise = (np.flatnonzero(col[1:] & ~col[:-1]) + 1).astype(np.int64)
        fall = (np.flatnonzero(~col[1:] & col[:-1]) + 1).astype(np.int64)
        out.append(
            FootEvents(
                foot=foot,
                touchdown_idx=rise,
                takeoff_idx=fall,
                touchdown_t=np.asarray(t[rise], dtype=np.float64),
                takeoff_t=np.asarray(t[fall], dtype=np.float64),
            )
        )
    return tuple(out)
