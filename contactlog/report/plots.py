"""Per-foot PNG figures like the paper's Figs. 5 and 7 (matplotlib, Agg, no pyplot state)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.estimators.result import ContactEstimate
from contactlog.groundtruth import ContactLabels
from contactlog.report.atomic import atomic_path

__all__ = ["figure_name", "plot_foot", "write_figures"]

TERM_STYLE = {"dynamics": "tab:blue", "differential": "tab:orange", "kinematics": "tab:green"}


def figure_name(foot: str) -> str:
    """File name of a foot's figure: `contact_<foot>.png` with unsafe characters replaced."""
    return f"contact_{re.sub(r'[^A-Za-z0-9_.-]+', '_', foot)}.png"


def _shade(ax: Axes, t: NDArray[np.float64], truth: NDArray[np.bool_] | None) -> None:
    if truth is None or not truth.any():
        return
    ax.fill_between(
        t,
        0.0,
        1.0,
        where=truth,
        step="post",
        color="0.85",
        linewidth=0,
        transform=ax.get_xaxis_transform(),
        label="ground truth contact",
    )


_TRANSITIONS = {
    "from_contact": ("transition_from_contact", "T(air | contact)", "T(F | N)"),
    "from_air": ("transition_from_air", "T(contact | air)", "T(N | F)"),
}
"""Transition panels: ContactEstimate field, legend suffix, axis label."""


def plot_foot(
    foot: str,
    estimates: Sequence[ContactEstimate],
    labels: ContactLabels | None = None,
    t_range: tuple[float, float] | None = None,
) -> Figure:
    """Fused estimate (truth shaded), measurement-model probabilities, transitions, force."""
    ests = [e for e in estimates if foot in e.feet]
    if not ests:
        raise DataError(f"no estimate has foot {foot!r}; feet are {[e.feet for e in estimates]}")
    t = np.asarray(ests[0].t, dtype=np.float64)
    sel = np.ones(t.size, dtype=np.bool_)
    if t_range is not None:
        sel = (t >= t_range[0]) & (t <= t_range[1])
        if not sel.any():
            raise DataError(
                f"time range {t_range} holds no samples (log {t[0]:.3f}..{t[-1]:.3f} s)"
            )
    ts = t[sel]
    truth = None
    if labels is not None and foot in labels.feet:
        truth = np.asarray(labels.contact[:, labels.feet.index(foot)], dtype=np.bool_)[sel]
    with_terms = [e for e in ests if e.terms]
    with_from_c = [e for e in ests if e.transition_from_contact is not None]
    with_from_a = [e for e in ests if e.transition_from_air is not None]
    with_force = [e for e in ests if e.force is not None]
    panels = ["fused"]
    panels += ["terms"] if with_terms else []
    panels += ["from_contact"] if with_from_c else []
    panels += ["from_air"] if with_from_a else []
    panels += ["force"] if with_force else []
    height = 1.9 * len(panels) + 0.8
    fig = Figure(figsize=(12.0, height))
    axes = np.atleast_1d(fig.subplots(len(panels), 1, sharex=True))
    # fixed margins (inches) instead of a layout engine, which would draw the figure twice
    fig.subplots_adjust(
        left=0.08, right=0.8, top=1.0 - 0.35 / height, bottom=0.5 / height, hspace=0.12
    )
    for ax, panel in zip(axes, panels, strict=True):
        if panel != "force":
            _shade(ax, ts, truth)
            ax.set_ylim(-0.05, 1.05)
        if panel == "fused":
            for e in ests:
                i = e.feet.index(foot)
                ax.plot(
                    ts,
                    e.probability[sel, i],
                    label=f"{e.name} P(contact)",
                    linewidth=1.2,
                    drawstyle="steps-post",
                )
            ax.set_ylabel("fused estimate")
            src = "" if labels is None else f" (truth: {labels.source})"
            ax.set_title(f"{foot}{src}")
        elif panel == "terms":
            for e in with_terms:
                i = e.feet.index(foot)
                prefix = f"{e.name} " if len(with_terms) > 1 else ""
                for name, arr in e.terms.items():
                    ax.plot(
                        ts,
                        np.asarray(arr)[sel, i],
                        linewidth=1.0,
                        color=TERM_STYLE.get(name),
                        label=f"{prefix}{name}",
                    )
            ax.set_ylabel("measurement\nmodels")
        elif panel in _TRANSITIONS:
            field, legend, ylabel = _TRANSITIONS[panel]
            for e in ests:
                series = getattr(e, field)
                if series is not None:
                    ax.plot(
                        ts, series[sel, e.feet.index(foot)], linewidth=1.0,
                        label=f"{e.name} {legend}",
                    )
            ax.set_ylabel(ylabel)
        else:
            for e in with_force:
                f = e.force
                if f is not None:
                    ax.plot(
                        ts, f[sel, e.feet.index(foot), 2], linewidth=1.0, label=f"{e.name} force z"
                    )
            ax.set_ylabel("estimated\nforce z [N]")
            ax.axhline(0.0, color="0.5", linewidth=0.5)
        ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize="small", frameon=False)
        ax.grid(True, linewidth=0.3)
    axes[-1].set_xlabel("time [s]")
    return fig


def write_figures(
    out_dir: str | Path,
    estimates: Sequence[ContactEstimate],
    labels: ContactLabels | None = None,
    t_range: tuple[float, float] | None = None,
    dpi: int = 100,
) -> list[Path]:
    """One PNG per foot (every foot of any estimate) into `out_dir`; returns the paths."""
    out = Path(out_dir)
    feet: list[str] = []
    for e in estimates:
        feet.extend(f for f in e.feet if f not in feet)
    paths = []
    for foot in feet:
        fig = plot_foot(foot, estimates, labels, t_range)
        target = out / figure_name(foot)
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format="png", dpi=dpi, metadata={"Software": None})
        paths.append(target)
    return paths
