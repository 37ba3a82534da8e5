"""Per-foot figures: the panels, the min/max envelope, the zoomed windows, the PNG files."""

from __future__ import annotations

import errno
import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from contactlog.errors import DataError
from contactlog.estimators.result import ContactEstimate
from contactlog.evaluate import evaluate_all
from contactlog.groundtruth import ContactLabels, GroundTruth
from contactlog.report.plots import (
    OVERVIEW_COLUMNS,
    ZOOM_SLOTS,
    envelope,
    figure_name,
    plot_foot,
    write_figures,
    zoom_windows,
)

OVERVIEW = ["fused estimate", "measurement\nmodels", "estimated\nforce z [N]"]
ZOOM = ["fused estimate", "measurement\nmodels", "T(F | N)", "T(N | F)"]


def test_panels_like_the_papers_figures(case: Any) -> None:
    fig = plot_foot("LF_FOOT", case.estimates, case.truth.default, evaluations=case.evaluations)
    assert [ax.get_ylabel() for ax in fig.axes] == OVERVIEW + ZOOM
    legend = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert {"dynamics", "differential", "kinematics"} <= set(legend)
    assert "ground truth contact" in legend
    fused = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert {"prob P(contact)", "gm P(contact)", "gm failures"} <= set(fused)
    assert fig.axes[0].get_title(loc="left") == "LF_FOOT (truth: forces)"


def test_deterministic_estimate_gets_only_its_panels(case: Any) -> None:
    fig = plot_foot("RH_FOOT", case.estimates[1:], None)
    assert [ax.get_ylabel() for ax in fig.axes] == [OVERVIEW[0], OVERVIEW[2], ZOOM[0]]


def test_write_figures_one_png_per_foot(case: Any, tmp_path: Path) -> None:
    paths = write_figures(
        tmp_path, case.estimates, case.truth.default, t_range=(0.2, 1.0), dpi=40,
        evaluations=case.evaluations,
    )
    assert [p.name for p in paths] == ["contact_LF_FOOT.png", "contact_RH_FOOT.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths)
    # the second foot reuses the first one's axes, drawn once: both images are complete
    sizes = [len(p.read_bytes()) for p in paths]
    assert min(sizes) > 0.5 * max(sizes)


def test_a_png_that_cannot_be_saved_fails_the_call_and_leaves_no_partial_file(
    case: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from PIL import Image

    saves = []

    def fail_second(self: Any, fp: Any, *args: Any, **kwargs: Any) -> None:
        saves.append(fp)
        if len(saves) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        original(self, fp, *args, **kwargs)

    original = Image.Image.save
    monkeypatch.setattr(Image.Image, "save", fail_second)
    # raised in the saving thread, reported here as the one-line error of atomic_path
    with pytest.raises(DataError, match=r"contact_RH_FOOT\.png: cannot write it \(No space left"):
        write_figures(tmp_path, case.estimates, case.truth.default, dpi=40,
                      evaluations=case.evaluations)
    assert [p.name for p in tmp_path.iterdir()] == ["contact_LF_FOOT.png"]


def test_bad_foot_or_range(case: Any) -> None:
    with pytest.raises(DataError, match="no estimate has foot"):
        plot_foot("XX", case.estimates)
    with pytest.raises(DataError, match="no samples"):
        plot_foot("LF_FOOT", case.estimates, t_range=(50.0, 60.0))
    assert figure_name("leg/1 foot") == "contact_leg_1_foot.png"


# ------------------------------------------------------------------ the min/max envelope


def test_envelope_keeps_a_single_sample_spike_and_every_extreme() -> None:
    rng = np.random.default_rng(3)
    n = 100_003  # not a multiple of the columns
    t = np.arange(n) / 400.0
    y = rng.normal(0.2, 0.01, n)
    y[71_234] = 5.0  # one sample, far above the rest
    y[12] = -3.0
    env = envelope(t, y, 500)
    assert env.decimated and env.t.size == 500
    assert env.hi.max() == 5.0 and env.lo.min() == -3.0
    # every sample is inside its column's range, and each column's range is attained
    starts = np.searchsorted(t, env.t)
    for k, (a, b) in enumerate(zip(starts, np.append(starts[1:], n), strict=True)):
        assert env.lo[k] == y[a:b].min() and env.hi[k] == y[a:b].max()
    x, line = env.line()
    assert x.size == 1000 and 5.0 in line and -3.0 in line


def test_envelope_draws_steps_in_order_and_keeps_short_series() -> None:
    t = np.arange(8.0)
    down = np.array([1, 1, 1, 0, 0, 0, 0, 0], dtype=np.float64)
    _, y = envelope(t, down, 4).line()  # 8 samples, 4 columns: kept as they are
    np.testing.assert_array_equal(y, down)
    t = np.arange(4000.0)
    step = (t < 1001).astype(np.float64)  # 1 then 0: the column holding the edge goes 1 -> 0
    env = envelope(t, step, 10)
    k = int(np.flatnonzero(env.lo != env.hi)[0])
    _, line = env.line()
    assert line[2 * k] == 1.0 and line[2 * k + 1] == 0.0


def test_envelope_ignores_nan_unless_a_column_is_all_nan() -> None:
    t = np.arange(1000.0)
    y = np.zeros(1000)
    y[::2] = np.nan
    y[500:600] = np.nan
    env = envelope(t, y, 100)
    assert np.isnan(env.lo[50]) and np.isnan(env.hi[50])  # samples 500..509: all NaN
    assert np.isfinite(env.lo[:50]).all() and (env.lo[:50] == 0.0).all()


def test_overview_lines_do_not_grow_with_the_log() -> None:
    """Cost the same for any log length: no overview series has more than 2 points per
    display column, however many samples it has; a one-sample false contact is still drawn."""
    n = 200_000
    t = np.arange(n) / 400.0
    air = np.zeros((n, 1), dtype=np.bool_)
    blip = air.copy()
    blip[150_001, 0] = True  # one sample of false contact in 500 s of air
    est = ContactEstimate(
        name="gm", feet=("LF_FOOT",), t=t, probability=blip.astype(np.float64), contact=blip
    )
    fig = plot_foot("LF_FOOT", [est], ContactLabels(("LF_FOOT",), t, air, "forces"))
    overview = fig.axes[0]
    drawn = [p.vertices for c in overview.collections for p in c.get_paths()]
    assert drawn and max(v.shape[0] for v in drawn) <= 2 * OVERVIEW_COLUMNS + 8
    (band,) = [v for v in drawn if v.shape[0] > 100]  # the estimate's envelope
    column = (t[-1] - t[0]) / OVERVIEW_COLUMNS
    near = np.abs(band[:, 0] - t[150_001]) <= column
    assert band[near, 1].max() == 1.0  # the blip's column reaches 1 ...
    assert band[~near, 1].max() == 0.0  # ... and nothing else does


# ------------------------------------------------------------------ zoomed windows


def _inside(t: float, windows: list[Any]) -> bool:
    return any(w.t0 <= t <= w.t1 for w in windows)


def test_zoom_windows_hold_each_failure_and_the_largest_delays(case: Any) -> None:
    windows = zoom_windows("LF_FOOT", case.evaluations)
    assert len(windows) <= ZOOM_SLOTS
    failures = [f for e in case.evaluations["gm"][:1] for f in e.failure_events]
    assert failures and all(f.foot == "LF_FOOT" for f in failures)
    for f in failures:
        assert _inside(f.t, windows)
    # gm is 15 ms late against prob's 7.5: its touch-down and take-off are the largest delays
    worst = max(
        (ev for e in (case.evaluations["prob"][0], case.evaluations["gm"][0]) for ev in e.events
         if ev.foot == "LF_FOOT" and ev.delay_ms is not None),
        key=lambda ev: abs(ev.delay_ms),
    )
    assert _inside(worst.label_t, windows) and _inside(worst.estimate_t, windows)
    assert any("gm" in r and "ms" in r for w in windows for r in w.reasons)
    times = [w.t0 for w in windows]
    assert times == sorted(times)
    assert all(a.t1 < b.t0 for a, b in itertools.pairwise(windows))  # merged


def test_zoom_windows_hold_every_failure_when_they_fit(case: Any) -> None:
    """Three separate runs of false contacts on one foot, one estimator: all in windows."""
    t = case.t
    truth = case.truth.labels["forces"]
    c = truth.contact.copy()
    blips = [20, 270, 540]  # air phases of LF (its stance is 100-250, 350-500, 600-750)
    for k in blips:
        c[k : k + 3, 0] = True
    est = ContactEstimate(name="x", feet=truth.feet, t=t, probability=c * 1.0, contact=c)
    evaluations = evaluate_all([est], GroundTruth({"forces": truth}, "forces", ()))
    failures = evaluations["x"][0].failure_events
    assert sorted(round(f.t * 400) for f in failures if f.foot == "LF_FOOT") == blips
    windows = zoom_windows("LF_FOOT", evaluations)
    for f in failures:
        if f.foot == "LF_FOOT":
            assert _inside(f.t, windows)
    fig = plot_foot("LF_FOOT", [est], truth, evaluations=evaluations)
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert any("all 3 errors" in s for s in texts)


def test_zoom_windows_say_how_many_failures_they_hold_when_there_are_too_many(
    case: Any,
) -> None:
    t = case.t
    truth = case.truth.labels["forces"]
    c = truth.contact.copy()
    for k in range(0, 800, 16):  # false contacts all through the air phases of 2 s of log
        if not truth.contact[k : k + 2, 0].any():
            c[k : k + 2, 0] = True
    est = ContactEstimate(name="x", feet=truth.feet, t=t, probability=c * 1.0, contact=c)
    evaluations = evaluate_all([est], GroundTruth({"forces": truth}, "forces", ()))
    failures = [f for f in evaluations["x"][0].failure_events if f.foot == "LF_FOOT"]
    windows = zoom_windows("LF_FOOT", evaluations)
    assert len(windows) <= ZOOM_SLOTS
    assert all(w.t1 - w.t0 <= 2.0 for w in windows)  # zoomed: no window spans the whole log
    held = sum(_inside(f.t, windows) for f in failures)
    assert 0 < held < len(failures)
    fig = plot_foot("LF_FOOT", [est], truth, evaluations=evaluations)
    texts = " ".join(t.get_text() for ax in fig.axes for t in ax.texts)
    assert f"{held} of {len(failures)} errors" in texts


def test_without_evaluations_the_zoom_shows_the_start(case: Any) -> None:
    fig = plot_foot("LF_FOOT", case.estimates, None)
    titles = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert any("the first 2 s" in s for s in titles)
