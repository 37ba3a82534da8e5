"""Per-foot PNG figures like the paper's Figs. 5 and 7, at a cost that does not grow with the log.

Each foot's figure has two parts (matplotlib, Agg, no pyplot state):

- the *overview* of the whole log: the fused estimate with the truth shaded, the measurement
  models and the estimated force, each series drawn as a min/max envelope over the display
  columns (`envelope`), so a false contact one sample long is still drawn however long the
  log; failures are ticked along the top and the zoomed windows are marked and numbered;
- the *zoomed windows* (`zoom_windows`) in the paper's four panels (fused estimate,
  measurement models, T(F | N), T(N | F)): the largest touch-down and take-off delays, and
  windows that together hold every failure and missed contact, side by side.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.estimators.result import ContactEstimate
from contactlog.evaluate import Evaluation, FailureEvent, MatchedEvent, MissedPhase
from contactlog.groundtruth import ContactLabels, phases
from contactlog.report.atomic import atomic_path

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.text import Text
    from PIL.Image import Image as PILImage
    from PIL.ImageFont import FreeTypeFont

__all__ = [
    "OVERVIEW_COLUMNS",
    "ZOOM_SLOTS",
    "Envelope",
    "ZoomWindow",
    "envelope",
    "figure_name",
    "plot_foot",
    "write_figures",
    "zoom_windows",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

OVERVIEW_COLUMNS = 900
"""Display columns of the overview: about the axes' width in pixels at the default dpi."""
TERM_STYLE = {"dynamics": "tab:blue", "differential": "tab:orange", "kinematics": "tab:green"}
_ESTIMATE_COLORS = ("tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")
_TRUTH_GREY = "0.85"
_WINDOW_SHADE = "#fff2b3"

WindowKind = Literal["touchdown", "takeoff", "failures", "start"]


def figure_name(foot: str) -> str:
    """File name of a foot's figure: `contact_<foot>.png` with unsafe characters replaced."""
    return f"contact_{re.sub(r'[^A-Za-z0-9_.-]+', '_', foot)}.png"


# ---------------------------------------------------------------- decimation


@dataclass(frozen=True)
class Envelope:
    """A series decimated for display: per column, the range of the samples it holds."""

    t: FloatArray
    """(C,) time of each column (its first sample)."""
    lo: FloatArray
    """(C, ...) smallest value in the column (NaN only if all its samples are NaN)."""
    hi: FloatArray
    """(C, ...) largest value in the column."""
    first_is_high: BoolArray
    """(C, ...) whether the column's first sample is above its last: the order to draw
    the two extremes in, so that a step reads as a step."""
    decimated: bool
    """False when the series had few enough samples to be kept as they are (lo = hi)."""

    def line(self) -> tuple[FloatArray, FloatArray]:
        """(2C,) x and (2C, ...) y of the envelope drawn as one line: each column a vertical
        stroke from one extreme to the other (the samples themselves if not decimated)."""
        if not self.decimated:
            return self.t, self.lo
        x = np.repeat(self.t, 2)
        first = np.where(self.first_is_high, self.hi, self.lo)
        last = np.where(self.first_is_high, self.lo, self.hi)
        y = np.stack([first, last], axis=1).reshape((-1, *self.lo.shape[1:]))
        return x, y


def envelope(t: FloatArray, y: FloatArray, columns: int) -> Envelope:
    """Decimate `y` (N, ...) on `t` (N,) to at most `columns` columns of equal sample count.

    Every sample lands in exactly one column and each column keeps its minimum and maximum
    (NaN-aware), so no extreme is lost: a single-sample spike is its column's maximum. With
    N <= 2 * columns the samples themselves are returned (lo = hi = y).
    """
    values = np.asarray(y, dtype=np.float64)
    times = np.asarray(t, dtype=np.float64)
    n = times.shape[0]
    if values.shape[0] != n:
        raise DataError(f"series has {values.shape[0]} samples but its clock has {n}")
    if n <= 2 * columns:
        return Envelope(times, values, values, np.zeros(values.shape, dtype=np.bool_), False)
    starts = np.unique(np.linspace(0, n, columns + 1).astype(np.int64)[:-1])
    ends = np.append(starts[1:], n) - 1
    lo = np.fmin.reduceat(values, starts, axis=0)
    hi = np.fmax.reduceat(values, starts, axis=0)
    first_is_high = np.asarray(values[starts] > values[ends], dtype=np.bool_)
    return Envelope(times[starts], lo, hi, first_is_high, True)


# ---------------------------------------------------------------- zoomed windows


@dataclass(frozen=True)
class ZoomWindow:
    """A stretch of the log shown at full resolution, and why it was chosen."""

    t0: float
    t1: float
    kind: WindowKind
    """Why it was chosen first (a merged window holds several reasons)."""
    reasons: tuple[str, ...]
    """Short phrases, e.g. "prob touch-down +37.0 ms", "gm 12 errors"."""
    marks: tuple[float, ...] = ()
    """Times of the events it was chosen for (the labelled event; failure starts)."""

    @property
    def title(self) -> str:
        """The reasons, one a line: the first two, then how many more."""
        shown = "\n".join(self.reasons[:2])
        more = len(self.reasons) - 2
        return f"{shown} (+{more})" if more > 0 else shown


def _primary(evaluations: Mapping[str, Sequence[Evaluation]]) -> list[Evaluation]:
    """Each estimator's evaluation against the default ground truth (the first one)."""
    return [evs[0] for evs in evaluations.values() if evs]


def _by_foot(
    evaluations: Mapping[str, Sequence[Evaluation]],
) -> dict[str, dict[str, tuple[Evaluation]]]:
    """Per foot, each estimator's default evaluation holding that foot's events only (one
    pass over events that can number tens of thousands, instead of one per foot)."""
    out: dict[str, dict[str, tuple[Evaluation]]] = {}
    for name, evs in evaluations.items():
        if not evs:
            continue
        e = evs[0]
        events: dict[str, list[MatchedEvent]] = {foot: [] for foot in e.feet}
        failures: dict[str, list[FailureEvent]] = {foot: [] for foot in e.feet}
        missed: dict[str, list[MissedPhase]] = {foot: [] for foot in e.feet}
        for ev in e.events:
            events.setdefault(ev.foot, []).append(ev)
        for f in e.failure_events:
            failures.setdefault(f.foot, []).append(f)
        for m in e.missed_phases:
            missed.setdefault(m.foot, []).append(m)
        for foot, foot_events in events.items():
            out.setdefault(foot, {})[name] = (dataclasses.replace(
                e, events=tuple(foot_events), failure_events=tuple(failures.get(foot, [])),
                missed_phases=tuple(missed.get(foot, [])),
            ),)
    return out


def zoom_windows(
    foot: str,
    evaluations: Mapping[str, Sequence[Evaluation]],
    *,
    slots: int = 4,
    margin_s: float = 0.25,
    max_window_s: float = 2.0,
    t_range: tuple[float, float] | None = None,
) -> list[ZoomWindow]:
    """At most `slots` windows of `foot` worth a close look, each at most `max_window_s`
    long, in time order.

    Candidates, in this order of priority: the matched touch-down and the take-off with the
    largest |delay| over all estimators (spanning the labelled and the estimated edge,
    `margin_s` either side); the errors of every estimator, failures (false contacts in
    labelled air phases) and missed stance phases, grouped in time order into runs that fit
    in a window and ranked by their false or missed contact time; then the next largest
    delays. A candidate that overlaps a chosen window joins it if the two fit in one window,
    and is dropped otherwise. When the errors fit in the slots left, every one of them is in
    a window. Only events inside `t_range` count.
    """
    lo, hi = t_range if t_range is not None else (-np.inf, np.inf)
    primary = _primary(evaluations)
    delays: dict[str, list[ZoomWindow]] = {}
    for kind, word in (("touchdown", "touch-down"), ("takeoff", "take-off")):
        matched = [
            (ev, e.estimator)
            for e in primary
            for ev in e.events
            if ev.foot == foot and ev.kind == kind and ev.delay_ms is not None
            and ev.estimate_t is not None and lo <= ev.label_t <= hi
        ]
        matched.sort(key=lambda item: -abs(item[0].delay_ms or 0.0))
        delays[kind] = []
        for ev, name in matched[:slots]:
            a, b = sorted((ev.label_t, ev.estimate_t or ev.label_t))
            delays[kind].append(ZoomWindow(
                a - margin_s, b + margin_s, kind,  # type: ignore[arg-type]
                (f"{name} {word} {ev.delay_ms or 0.0:+.1f} ms",), (ev.label_t,),
            ))
    span = max(max_window_s - 2.0 * margin_s, 0.0)
    runs: list[list[tuple[float, float, str]]] = []
    for err in _errors(foot, evaluations, lo, hi):
        if runs and err[0] + err[1] - runs[-1][0][0] <= span:
            runs[-1].append(err)
        else:
            runs.append([err])
    runs.sort(key=lambda run: -sum(d for _, d, _ in run))
    failures = []
    for run in runs[:slots]:
        counts: dict[str, int] = {}
        for _, _, name in run:
            counts[name] = counts.get(name, 0) + 1
        failures.append(ZoomWindow(
            run[0][0] - margin_s,
            min(max(t + d for t, d, _ in run), run[0][0] + span) + margin_s,
            "failures",
            tuple(f"{name} {n} {'error' if n == 1 else 'errors'}" for name, n in counts.items()),
            tuple(t for t, _, _ in run),
        ))
    td, to = delays["touchdown"], delays["takeoff"]
    queue = [*td[:1], *to[:1], *failures]
    for k in range(1, slots):
        queue += [*td[k : k + 1], *to[k : k + 1]]
    chosen: list[ZoomWindow] = []
    for window in queue:
        overlapping = [w for w in chosen if w.t0 <= window.t1 and window.t0 <= w.t1]
        if overlapping:
            merged = _merge([*overlapping, window])
            if len(merged) == 1 and merged[0].t1 - merged[0].t0 <= max_window_s:
                chosen = _merge([*(w for w in chosen if w not in overlapping), merged[0]])
        elif len(chosen) < slots:
            chosen = _merge([*chosen, window])
    return chosen


def _merge(windows: list[ZoomWindow]) -> list[ZoomWindow]:
    """Windows in time order, overlapping ones joined (titles and marks kept)."""
    out: list[ZoomWindow] = []
    for w in sorted(windows, key=lambda w: w.t0):
        if out and w.t0 <= out[-1].t1:
            prev = out[-1]
            reasons = prev.reasons + tuple(r for r in w.reasons if r not in prev.reasons)
            out[-1] = ZoomWindow(
                prev.t0, max(prev.t1, w.t1), prev.kind, reasons, prev.marks + w.marks
            )
        else:
            out.append(w)
    return out


# ---------------------------------------------------------------- what a foot's figure shows


@dataclass(frozen=True)
class _Style:
    """How one line is drawn, and its legend entry."""

    label: str
    color: str
    width: float


@dataclass(frozen=True)
class _Series:
    """One line of a panel: its samples and style."""

    t: FloatArray
    y: FloatArray
    style: _Style


_YLABEL = {
    "fused": "fused estimate",
    "terms": "measurement\nmodels",
    "from_contact": "T(F | N)",
    "from_air": "T(N | F)",
    "force": "estimated\nforce z [N]",
}
_OVERVIEW = ("fused", "terms", "force")
_ZOOM = ("fused", "terms", "from_contact", "from_air")
_HEIGHT = {"fused": 1.4, "terms": 1.0, "from_contact": 0.75, "from_air": 0.75, "force": 1.0}
ZOOM_SLOTS = 4
"""Zoomed windows per figure, side by side."""
_TITLE_SIZE = "medium"
_TITLE_PAD_PT = 12.0
_LABEL_SIZE = "x-small"
_CAPTION_Y = 1.04
"""Height of a window's caption, in the top zoom panel's axes units."""
_NOTE_XY = (1.01, 0.0)
"""Where the note on the errors goes, in the bottom zoom panel's axes units."""
_SLOT_GAP = 0.06
"""Gap between two zoomed windows, in window widths."""


def _estimate_color(index: int) -> str:
    return _ESTIMATE_COLORS[index % len(_ESTIMATE_COLORS)]


def _panels(foot: str, ests: Sequence[ContactEstimate]) -> dict[str, list[_Series]]:
    """The series of each panel for `foot`, in the paper's order."""
    out: dict[str, list[_Series]] = {p: [] for p in _YLABEL}
    with_terms = [e for e in ests if e.terms]
    for k, e in enumerate(ests):
        i = e.feet.index(foot)
        t = np.asarray(e.t, dtype=np.float64)
        color = _estimate_color(k)
        width = 1.2 if k == 0 else 0.9
        out["fused"].append(
            _Series(t, e.probability[:, i], _Style(f"{e.name} P(contact)", color, width))
        )
        prefix = f"{e.name} " if len(with_terms) > 1 else ""
        for name, arr in e.terms.items():
            style = _Style(f"{prefix}{name}", TERM_STYLE.get(name, "0.5"), 0.9)
            out["terms"].append(_Series(t, np.asarray(arr)[:, i], style))
        for panel, trans, what in (
            ("from_contact", e.transition_from_contact, "T(air | contact)"),
            ("from_air", e.transition_from_air, "T(contact | air)"),
        ):
            if trans is not None:
                style = _Style(f"{e.name} {what}", color, 0.9)
                out[panel].append(_Series(t, trans[:, i], style))
        if e.force is not None:
            out["force"].append(
                _Series(t, e.force[:, i, 2], _Style(f"{e.name} force z", color, 0.9))
            )
    return out


def _errors(
    foot: str, evaluations: Mapping[str, Sequence[Evaluation]], lo: float, hi: float
) -> list[tuple[float, float, str]]:
    """(start, duration s, estimator) of every failure and missed phase of `foot`, sorted."""
    primary = _primary(evaluations)
    found = [
        (f.t, f.duration_ms / 1e3, e.estimator)
        for e in primary
        for f in e.failure_events
        if f.foot == foot and lo <= f.t <= hi
    ]
    found += [
        (m.start_t, m.duration_ms / 1e3, e.estimator)
        for e in primary
        for m in e.missed_phases
        if m.foot == foot and lo <= m.start_t <= hi
    ]
    return sorted(found)


def _truth_spans(
    labels: ContactLabels | None, foot: str, lo: float, hi: float
) -> list[tuple[float, float]]:
    """(start, width) of each labelled stance phase overlapping [lo, hi], clipped to it."""
    if labels is None or foot not in labels.feet:
        return []
    t = np.asarray(labels.t, dtype=np.float64)
    a, b = np.searchsorted(t, [lo, hi], side="left")
    a, b = max(int(a) - 1, 0), min(int(b) + 1, t.size)
    if b <= a:
        return []
    seg = t[a:b]
    starts, ends = phases(labels.contact[a:b, labels.feet.index(foot)])
    t_start = np.clip(seg[starts], lo, hi)
    t_end = np.clip(np.append(seg, seg[-1])[ends], lo, hi)  # a phase ends at its first air sample
    keep = t_end > t_start
    return list(zip(t_start[keep].tolist(), (t_end - t_start)[keep].tolist(), strict=True))


@dataclass(frozen=True)
class _Layout:
    """Everything of a figure that is the same for several feet: drawn once, then reused."""

    overview: tuple[str, ...]
    zoom: tuple[str, ...]
    legends: tuple[tuple[_Style, ...], ...]
    """Per overview panel, its lines' legend entries."""
    failures: tuple[_Style, ...]
    """Legend entries of the failure ticks, one per evaluated estimator."""
    truth: bool
    t_lim: tuple[float, float]
    force_lim: tuple[float, float]
    dpi: int


@dataclass(frozen=True)
class _Foot:
    """What differs between the feet of one layout."""

    title: str
    series: Mapping[str, list[_Series]]
    truth_columns: FloatArray | None
    """Per overview column, the fraction of its samples labelled in contact."""
    labels: ContactLabels | None
    foot: str
    windows: list[ZoomWindow]
    failures: list[tuple[_Style, FloatArray]]
    note: str
    """Under the zoomed windows: how many of the errors they hold."""


def _prepare(
    foot: str,
    estimates: Sequence[ContactEstimate],
    labels: ContactLabels | None,
    t_range: tuple[float, float] | None,
    evaluations: Mapping[str, Sequence[Evaluation]],
) -> tuple[_Foot, tuple[float, float]]:
    """A foot's data and its time limits."""
    ests = [e for e in estimates if foot in e.feet]
    if not ests:
        raise DataError(f"no estimate has foot {foot!r}; feet are {[e.feet for e in estimates]}")
    t = np.asarray(ests[0].t, dtype=np.float64)
    if t.size == 0:
        raise DataError(f"the estimates of foot {foot!r} are empty; nothing to plot")
    t_lim = (float(t[0]), float(t[-1]))
    if t_range is not None:
        if not ((t >= t_range[0]) & (t <= t_range[1])).any():
            raise DataError(
                f"time range {t_range} holds no samples (log {t[0]:.3f}..{t[-1]:.3f} s)"
            )
        t_lim = (max(t_lim[0], t_range[0]), min(t_lim[1], t_range[1]))
    if t_lim[1] <= t_lim[0]:
        t_lim = (t_lim[0], t_lim[0] + 1.0 / 400.0)
    windows = [
        ZoomWindow(max(w.t0, t_lim[0]), min(w.t1, t_lim[1]), w.kind, w.reasons, w.marks)
        for w in zoom_windows(foot, evaluations, slots=ZOOM_SLOTS, t_range=t_lim)
    ]
    if not windows:
        windows = [
            ZoomWindow(t_lim[0], min(t_lim[0] + 2.0, t_lim[1]), "start", ("the first 2 s",))
        ]
    errors = _errors(foot, evaluations, *t_lim)
    held = sum(any(w.t0 <= e[0] <= w.t1 for w in windows) for e in errors)
    note = ""
    if errors:  # failures and missed contacts
        note = (f"all {len(errors)} errors\nare in the windows" if held == len(errors) else
                f"{held} of {len(errors)} errors\nin the windows\n(all in events.csv)")
    failures = []
    for k, e in enumerate(_primary(evaluations)):
        times = np.array([f.t for f in e.failure_events if f.foot == foot], dtype=np.float64)
        failures.append((_Style(f"{e.estimator} failures", _estimate_color(k), 0.0), times))
    src = "" if labels is None else f" (truth: {labels.source})"
    data = _Foot(
        title=f"{foot}{src}",
        series=_panels(foot, ests),
        truth_columns=_truth_columns(labels, foot, t_lim),
        labels=labels,
        foot=foot,
        windows=windows,
        failures=failures,
        note=note,
    )
    return data, t_lim


def _truth_columns(
    labels: ContactLabels | None, foot: str, t_lim: tuple[float, float]
) -> FloatArray | None:
    """The fraction of labelled-contact samples in each of `OVERVIEW_COLUMNS` equal spans of
    `t_lim` (NaN where a column holds no sample): the overview's shading, one image."""
    if labels is None or foot not in labels.feet:
        return None
    t = np.asarray(labels.t, dtype=np.float64)
    c = np.asarray(labels.contact[:, labels.feet.index(foot)], dtype=np.float64)
    col = np.floor((t - t_lim[0]) / (t_lim[1] - t_lim[0]) * OVERVIEW_COLUMNS).astype(np.int64)
    keep = (col >= 0) & (col <= OVERVIEW_COLUMNS)
    col = np.minimum(col[keep], OVERVIEW_COLUMNS - 1)
    counts = np.bincount(col, minlength=OVERVIEW_COLUMNS).astype(np.float64)
    total = np.bincount(col, weights=c[keep], minlength=OVERVIEW_COLUMNS)
    with np.errstate(invalid="ignore", divide="ignore"):
        frac: FloatArray = np.where(counts > 0, total / counts, np.nan)
    return frac


def _force_lim(feet: Sequence[_Foot]) -> tuple[float, float]:
    """One force axis for all feet (a common scale, and a background drawn once)."""
    lo, hi = np.inf, -np.inf
    for data in feet:
        for s in data.series["force"]:
            finite = s.y[np.isfinite(s.y)]
            if finite.size:
                lo, hi = min(lo, float(finite.min())), max(hi, float(finite.max()))
    if not np.isfinite(lo):
        return (-1.0, 1.0)
    pad = 0.05 * max(hi - lo, 1.0)
    return (lo - pad, hi + pad)


def _layout(data: _Foot, t_lim: tuple[float, float], force_lim: tuple[float, float],
            dpi: int) -> _Layout:
    overview = tuple(p for p in _OVERVIEW if data.series[p])
    return _Layout(
        overview=overview,
        zoom=tuple(p for p in _ZOOM if data.series[p]),
        legends=tuple(tuple(s.style for s in data.series[p]) for p in overview),
        failures=tuple(style for style, _ in data.failures),
        truth=data.labels is not None and data.foot in data.labels.feet,
        t_lim=t_lim,
        force_lim=force_lim,
        dpi=dpi,
    )


# ---------------------------------------------------------------- drawing


def _bands(
    ax: Axes, parts: Sequence[tuple[FloatArray, FloatArray, FloatArray]], style: _Style
) -> Artist:
    """A series drawn as the band between its lower and upper envelope, outlined in its
    colour: a line where lo = hi, a band where a display column holds a range. One polygon
    per stretch of finite samples of each (x, lo, hi) part, all in one collection. (Filling
    is some 30 times cheaper for Agg than stroking the zig-zag of the same extremes, and a
    bare PolyCollection some 10 times cheaper to make than `fill_between`.)"""
    from matplotlib.collections import PolyCollection

    polygons: list[FloatArray] = []
    for x, lo, hi in parts:
        ok = np.isfinite(x) & np.isfinite(lo) & np.isfinite(hi)
        edges = np.flatnonzero(np.diff(np.concatenate(([False], ok, [False])).astype(np.int8)))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            upper = np.column_stack([x[a:b], hi[a:b]])
            lower = np.column_stack([x[a:b], lo[a:b]])[::-1]
            polygons.append(np.concatenate([upper, lower]))
    bands = PolyCollection(
        polygons, closed=True, facecolors=[style.color], edgecolors=[style.color],
        linewidths=[0.75 * style.width], alpha=0.9, zorder=2.0,
    )
    ax.add_collection(bands, autolim=False)
    return bands


def _truth_image(columns: FloatArray | None) -> NDArray[np.float64] | None:
    """(1, C, 4) RGBA: white where no sample is in contact, `_TRUTH_GREY` where all are."""
    if columns is None:
        return None
    grey = float(_TRUTH_GREY)
    level = 1.0 - np.nan_to_num(columns, nan=0.0) * (1.0 - grey)
    rgba = np.ones((1, columns.size, 4))
    rgba[0, :, :3] = level[:, None]
    return rgba


class _Canvas:
    """One figure with the static parts of a layout (axes, ticks, labels, legends); each
    foot's data is drawn over it and removed again."""

    def __init__(self, layout: _Layout) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        self.layout = layout
        gap_in, top_in, bottom_in = 0.8, 0.45, 0.55
        heights = [_HEIGHT[p] for p in layout.overview] + [gap_in]
        heights += [_HEIGHT[p] for p in layout.zoom]
        height = sum(heights) + top_in + bottom_in
        self.fig = Figure(figsize=(12.0, height), dpi=layout.dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        # fixed margins (inches) instead of a layout engine, which would draw the figure twice
        grid = self.fig.add_gridspec(
            len(heights), 1, height_ratios=heights, left=0.085, right=0.82,
            top=1.0 - top_in / height, bottom=bottom_in / height, hspace=0.14,
        )
        n_over = len(layout.overview)
        self.overview: list[Axes] = []
        for i, panel in enumerate(layout.overview):
            ax = self.fig.add_subplot(grid[i, 0], sharex=self.overview[0] if i else None)
            self._style(ax, panel, layout)
            ax.set_xlim(*layout.t_lim)
            handles: list[Line2D | Patch] = []
            if panel != "force" and layout.truth:
                handles.append(Patch(color=_TRUTH_GREY, label="ground truth contact"))
            handles += [Line2D([], [], color=s.color, linewidth=s.width, label=s.label)
                        for s in layout.legends[i]]
            if panel == "fused":
                handles += [Line2D([], [], color=s.color, linestyle="none", marker="v",
                                   markersize=3.5, label=s.label) for s in layout.failures]
            ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.005, 1.0),
                      fontsize="x-small", frameon=False, handlelength=1.5)
            if i < n_over - 1:
                ax.tick_params(labelbottom=False)
            self.overview.append(ax)
        self.overview[-1].set_xlabel(
            "time [s]: the whole log, each series as its min/max envelope; the zoomed windows "
            "below are shaded", fontsize="small"
        )
        if "force" in layout.overview:
            self.overview[layout.overview.index("force")].axhline(0.0, color="0.5", linewidth=0.5)
        self.zoom: list[Axes] = []
        right = ZOOM_SLOTS * (1.0 + _SLOT_GAP) - _SLOT_GAP
        for i, panel in enumerate(layout.zoom):
            ax = self.fig.add_subplot(grid[n_over + 1 + i, 0])
            self._style(ax, panel, layout)
            ax.set_xlim(-_SLOT_GAP / 2, right + _SLOT_GAP / 2)
            ax.set_xticks([])
            for k in range(1, ZOOM_SLOTS):  # the gaps between windows
                ax.axvspan(k * (1.0 + _SLOT_GAP) - _SLOT_GAP, k * (1.0 + _SLOT_GAP),
                           color="0.97", zorder=0.1, linewidth=0)
            self.zoom.append(ax)
        self.zoom[-1].set_xlabel(
            "zoomed windows, in time order: every sample (min/max per pixel column)",
            fontsize="small", labelpad=4,
        )
        for ax in (*self.overview, *self.zoom):
            ax.set_autoscale_on(False)
        self._background: object | None = None
        self._title: Text | None = None
        self._fonts: dict[str, FreeTypeFont] = {}

    @staticmethod
    def _style(ax: Axes, panel: str, layout: _Layout) -> None:
        if panel == "force":
            ax.set_ylim(*layout.force_lim)
        else:
            ax.set_ylim(-0.05, 1.05)
            ax.set_yticks([0.0, 0.5, 1.0])
        ax.set_ylabel(_YLABEL[panel], fontsize="small")
        ax.tick_params(labelsize="small", length=2.5)
        ax.grid(True, axis="y", linewidth=0.3)

    def draw_foot(self, data: _Foot, *, texts: bool = True) -> list[Artist]:
        """Add `data`'s artists (spans, lines, marks and, if `texts`, its texts) to the axes;
        returns them."""
        artists: list[Artist] = []
        artists += self._draw_overview(data)
        artists += self._draw_zoom(data)
        if texts:
            self._title = self.overview[0].set_title(
                data.title, loc="left", fontsize=_TITLE_SIZE, pad=_TITLE_PAD_PT
            )
            artists.append(self._title)
            top, bottom = self.zoom[0], self.zoom[-1]
            for x, text in self._captions(data):
                artists.append(top.text(
                    x, _CAPTION_Y, text, ha="center", va="bottom", fontsize=_LABEL_SIZE,
                    transform=top.get_xaxis_transform(), zorder=3.0,
                ))
            if data.note:
                artists.append(bottom.text(
                    _NOTE_XY[0], _NOTE_XY[1], data.note, ha="left", va="bottom",
                    fontsize=_LABEL_SIZE, transform=bottom.transAxes,
                ))
        return artists

    @staticmethod
    def _captions(data: _Foot) -> list[tuple[float, str]]:
        """(x in zoom data coordinates, text) above each zoomed window."""
        return [
            (k * (1.0 + _SLOT_GAP) + 0.5, f"{w.title}\n{w.t0:.2f} - {w.t1:.2f} s")
            for k, w in enumerate(data.windows[:ZOOM_SLOTS])
        ]

    def _stamp(self, image: PILImage, data: _Foot) -> None:
        """Write the foot's texts (title, window captions, note) onto the rendered image
        with Pillow, where `draw_foot(texts=True)` would have had matplotlib draw them (the
        same font; Pillow draws a string in about 2 ms, matplotlib 3.11 in 10-20)."""
        from PIL import ImageDraw

        draw = ImageDraw.Draw(image)
        height = image.height
        px = self.layout.dpi / 72.0
        box = self.overview[0].get_window_extent()
        labels = [(box.x0, box.y1 + _TITLE_PAD_PT * px, "ld", data.title, _TITLE_SIZE)]
        top, bottom = self.zoom[0], self.zoom[-1]
        for x, text in self._captions(data):
            xd, yd = top.get_xaxis_transform().transform((x, _CAPTION_Y))
            labels.append((xd, yd, "md", text, _LABEL_SIZE))
        if data.note:
            xd, yd = bottom.transAxes.transform(_NOTE_XY)
            labels.append((xd, yd, "ld", data.note, _LABEL_SIZE))
        for x, y, anchor, text, size in labels:
            draw.multiline_text(
                (float(x), height - float(y)), text, fill=(0, 0, 0), font=self._font(size),
                anchor=anchor, align="center" if anchor[0] == "m" else "left", spacing=2,
            )

    def _font(self, size: str) -> FreeTypeFont:
        """matplotlib's default font at the matplotlib size name `size`, for Pillow."""
        if size not in self._fonts:
            from matplotlib.font_manager import FontProperties, findfont
            from PIL import ImageFont

            prop = FontProperties(size=size)
            pixels = prop.get_size_in_points() * self.layout.dpi / 72.0
            self._fonts[size] = ImageFont.truetype(findfont(prop), round(pixels))
        return self._fonts[size]

    def _draw_overview(self, data: _Foot) -> list[Artist]:
        lay = self.layout
        out: list[Artist] = []
        columns_dt = (lay.t_lim[1] - lay.t_lim[0]) / OVERVIEW_COLUMNS
        shades = [(w.t0, w.t1 - w.t0) for w in data.windows]
        shade = _truth_image(data.truth_columns)
        for ax, panel in zip(self.overview, lay.overview, strict=True):
            if panel != "force" and shade is not None:
                y0, y1 = ax.get_ylim()
                out.append(ax.imshow(
                    shade, aspect="auto", interpolation="nearest", zorder=0.3,
                    extent=(lay.t_lim[0], lay.t_lim[1], y0, y1),
                ))
            out.append(ax.broken_barh(shades, (0.0, 1.0), transform=ax.get_xaxis_transform(),
                                      color=_WINDOW_SHADE, alpha=0.55, linewidth=0, zorder=0.4))
            for s in data.series[panel]:
                env = envelope(s.t, s.y, OVERVIEW_COLUMNS)
                out.append(_bands(ax, [(env.t, env.lo, env.hi)], s.style))
        ax = self.overview[0]
        for style, times in data.failures:
            if times.size:  # one tick per display column that holds a failure
                cols = np.unique(np.floor((times - lay.t_lim[0]) / columns_dt))
                out += ax.plot(
                    lay.t_lim[0] + (cols + 0.5) * columns_dt, np.full(cols.size, 1.0),
                    linestyle="none", marker="v", markersize=3.5, color=style.color,
                    transform=ax.get_xaxis_transform(), clip_on=False, zorder=2.5,
                )
        return out

    def _draw_zoom(self, data: _Foot) -> list[Artist]:
        lay = self.layout
        windows = data.windows[:ZOOM_SLOTS]
        offsets = [k * (1.0 + _SLOT_GAP) for k in range(len(windows))]
        per_window = OVERVIEW_COLUMNS // ZOOM_SLOTS

        def to_u(t: FloatArray, k: int) -> FloatArray:
            w = windows[k]
            return offsets[k] + (np.asarray(t, dtype=np.float64) - w.t0) / (w.t1 - w.t0)

        out: list[Artist] = []
        for ax, panel in zip(self.zoom, lay.zoom, strict=True):
            spans = [
                (float(to_u(np.array([a]), k)[0]), b / (w.t1 - w.t0))
                for k, w in enumerate(windows)
                for a, b in _truth_spans(data.labels, data.foot, w.t0, w.t1)
            ]
            if spans:
                out.append(ax.broken_barh(
                    spans, (0.0, 1.0), transform=ax.get_xaxis_transform(),
                    color=_TRUTH_GREY, alpha=0.8, linewidth=0, zorder=0.6,
                ))
            for s in data.series[panel]:
                parts = []
                for k, w in enumerate(windows):
                    a, b = np.searchsorted(s.t, [w.t0, w.t1], side="left")
                    b = min(int(b) + 1, s.t.size)
                    if b - a < 1:
                        continue
                    env = envelope(s.t[a:b], s.y[a:b], per_window)
                    u = np.clip(to_u(env.t, k), offsets[k], offsets[k] + 1.0)
                    parts.append((u, env.lo, env.hi))
                out.append(_bands(ax, parts, s.style))
        top = self.zoom[0]
        for k, w in enumerate(windows):
            if w.marks:
                out.append(top.vlines(
                    to_u(np.asarray(w.marks), k), 0.0, 1.0, colors="0.25", linewidth=0.7,
                    linestyles="dotted", transform=top.get_xaxis_transform(), zorder=2.2,
                ))
        return out

    def write_png(self, data: _Foot, path: Path) -> None:
        """Draw `data` over the layout's background and save the PNG."""
        from PIL import Image

        canvas: Any = self.canvas  # matplotlib's Agg canvas is untyped
        if self._background is None:
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.fig.bbox)
        else:
            canvas.restore_region(self._background)
        artists = self.draw_foot(data, texts=False)
        for artist in sorted(artists, key=lambda a: a.get_zorder()):
            self.fig.draw_artist(artist)
        # RGB (the figure is opaque): a quarter less to encode than matplotlib's RGBA
        image = Image.fromarray(np.ascontiguousarray(np.asarray(canvas.buffer_rgba())[:, :, :3]))
        self._stamp(image, data)
        # zlib level 1: half the encoding time of the default 6, files 10 % larger
        image.save(path, format="png", compress_level=1, dpi=(self.layout.dpi, self.layout.dpi))
        for artist in artists:
            artist.remove()


def plot_foot(
    foot: str,
    estimates: Sequence[ContactEstimate],
    labels: ContactLabels | None = None,
    *,
    t_range: tuple[float, float] | None = None,
    evaluations: Mapping[str, Sequence[Evaluation]] | None = None,
    dpi: int = 100,
) -> Figure:
    """A foot's figure: the overview of the whole log (or `t_range`) above its zoomed windows.

    The windows are `zoom_windows(foot, evaluations)`; without evaluations, or when nothing
    stands out, the first two seconds are shown instead.
    """
    data, t_lim = _prepare(foot, estimates, labels, t_range, _by_foot(evaluations or {}).get(
        foot, {}))
    canvas = _Canvas(_layout(data, t_lim, _force_lim([data]), dpi))
    canvas.draw_foot(data)
    return canvas.fig


def write_figures(
    out_dir: str | Path,
    estimates: Sequence[ContactEstimate],
    labels: ContactLabels | None = None,
    *,
    t_range: tuple[float, float] | None = None,
    evaluations: Mapping[str, Sequence[Evaluation]] | None = None,
    dpi: int = 100,
) -> list[Path]:
    """One PNG per foot (every foot of any estimate) into `out_dir`; returns the paths.

    The feet share one force scale; feet with the same panels and legends share one figure,
    whose axes, ticks and legends are drawn once (the cost is then mostly each foot's lines
    and the PNG encoding, and does not grow with the log's length).
    """
    out = Path(out_dir)
    feet: list[str] = []
    for e in estimates:
        feet.extend(f for f in e.feet if f not in feet)
    split = _by_foot(evaluations or {})
    prepared = [_prepare(foot, estimates, labels, t_range, split.get(foot, {})) for foot in feet]
    force_lim = _force_lim([data for data, _ in prepared])
    canvases: dict[_Layout, _Canvas] = {}
    paths = []
    for foot, (data, t_lim) in zip(feet, prepared, strict=True):
        layout = _layout(data, t_lim, force_lim, dpi)
        if layout not in canvases:
            canvases[layout] = _Canvas(layout)
        target = out / figure_name(foot)
        with atomic_path(target) as tmp:
            canvases[layout].write_png(data, tmp)
        paths.append(target)
    return paths
