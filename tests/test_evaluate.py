"""Evaluation against cases with known answers: shifted estimates, blips, missed stances."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contactlog.errors import ConfigError, DataError
from contactlog.estimators.result import ContactEstimate
from contactlog.evaluate import (
    EvaluationParams,
    delay_stats,
    evaluate,
    sample_scores,
)
from contactlog.groundtruth import ContactLabels, GroundTruthParams

RATE = 400.0
DT_MS = 1e3 / RATE  # 2.5 ms


def _gait(n: int = 800, stances: tuple[tuple[int, int], ...] = ()) -> np.ndarray:
    c = np.zeros(n, dtype=bool)
    for a, b in stances or ((100, 250), (350, 500), (600, 750)):
        c[a:b] = True
    return c


def _labels(c: np.ndarray, feet: tuple[str, ...] = ("LF",)) -> ContactLabels:
    contact = np.repeat(c[:, None], len(feet), axis=1)
    t = np.arange(c.size) / RATE
    return ContactLabels(feet=feet, t=t, contact=contact, source="forces")


def _estimate(c: np.ndarray, p: np.ndarray | None = None, name: str = "x") -> ContactEstimate:
    prob = c.astype(np.float64) if p is None else p
    return ContactEstimate(
        name=name,
        feet=("LF",),
        t=np.arange(c.size) / RATE,
        probability=prob[:, None],
        contact=c[:, None].copy(),
    )


def _shift(c: np.ndarray, k: int) -> np.ndarray:
    out = np.zeros_like(c)
    if k >= 0:
        out[k:] = c[: c.size - k]
    else:
        out[:k] = c[-k:]
    return out


@pytest.mark.parametrize("shift", [0, 3, 7, -2])
def test_shifted_estimate_gives_that_delay_exactly(shift: int) -> None:
    truth = _gait()
    ev = evaluate(_estimate(_shift(truth, shift)), _labels(truth))
    for scores in (ev.touchdown, ev.takeoff):
        assert scores.labelled == 3
        assert scores.count == 3
        assert scores.unmatched == 0
        assert scores.delay_ms.mean == pytest.approx(shift * DT_MS)
        assert scores.delay_ms.max == pytest.approx(shift * DT_MS)
        assert scores.delay_ms.std == pytest.approx(0.0, abs=1e-9)
    assert ev.failures == 0
    assert ev.missed == 0
    assert ev.stance_phases == 3
    assert ev.samples.fp + ev.samples.fn == 2 * 3 * abs(shift)


def test_per_foot_delays_differ_and_pool_overall() -> None:
    truth = _gait()
    n = truth.size
    est = np.stack([_shift(truth, 2), _shift(truth, 6)], axis=1)
    estimate = ContactEstimate(
        name="x",
        feet=("LF", "RF"),
        t=np.arange(n) / RATE,
        probability=est.astype(float),
        contact=est,
    )
    ev = evaluate(estimate, _labels(truth, ("LF", "RF")))
    lf, rf = ev.per_foot
    assert lf.touchdown.delay_ms.mean == pytest.approx(5.0)
    assert rf.touchdown.delay_ms.mean == pytest.approx(15.0)
    assert ev.touchdown.count == 6
    assert ev.touchdown.delay_ms.mean == pytest.approx(10.0)
    assert ev.touchdown.delay_ms.median == pytest.approx(10.0)
    assert ev.touchdown.delay_ms.std == pytest.approx(math.sqrt(6 * 25.0 / 5))


def test_a_blip_in_the_air_is_one_failure() -> None:
    truth = _gait()
    est = _shift(truth, 3)
    est[300:305] = True  # in the air phase 250..350, far from the next touch-down
    ev = evaluate(_estimate(est), _labels(truth))
    assert ev.failures == 1
    (fail,) = ev.failure_events
    assert fail.index == 300
    assert fail.duration_ms == pytest.approx(5 * DT_MS)
    assert ev.touchdown.count == 3
    assert ev.touchdown.delay_ms.mean == pytest.approx(3 * DT_MS)
    assert ev.missed == 0


def test_a_missing_stance_is_one_missed_contact() -> None:
    truth = _gait()
    est = _shift(truth, 2)
    est[350:520] = False
    ev = evaluate(_estimate(est), _labels(truth))
    assert ev.missed == 1
    assert ev.missed_phases[0].start_index == 350
    assert ev.touchdown.labelled == 3
    assert ev.touchdown.count == 2
    assert ev.touchdown.unmatched == 1
    assert ev.takeoff.unmatched == 1
    assert ev.failures == 0


def test_early_detection_inside_the_window_matches_outside_fails() -> None:
    truth = _gait()
    inside = truth.copy()
    inside[100 - 10 : 100] = True  # 25 ms early, window 50 ms
    ev = evaluate(_estimate(inside), _labels(truth))
    assert ev.failures == 0
    assert ev.touchdown.delay_ms.min == pytest.approx(-25.0)
    outside = truth.copy()
    outside[100 - 30 : 100] = True  # 75 ms early: a false contact in the air
    ev = evaluate(_estimate(outside), _labels(truth))
    assert ev.failures == 1
    assert ev.touchdown.unmatched == 1
    wide = EvaluationParams(window_before_s=0.1)
    ev = evaluate(_estimate(outside), _labels(truth), params=wide)
    assert ev.failures == 0
    assert ev.touchdown.delay_ms.min == pytest.approx(-75.0)


def test_an_early_blip_that_ends_in_the_air_is_a_failure_not_the_touch_down() -> None:
    truth = _gait()
    est = _shift(truth, 4)  # 10 ms late
    est[100 - 12 : 100 - 8] = True  # a 10 ms blip 30 ms before touch-down, inside the window
    ev = evaluate(_estimate(est), _labels(truth))
    assert ev.failures == 1
    assert ev.failure_events[0].index == 88
    assert ev.touchdown.count == 3
    assert ev.touchdown.delay_ms.min == pytest.approx(10.0)


def test_a_dropout_just_before_take_off_is_not_the_take_off() -> None:
    truth = _gait()
    est = _shift(truth, 2)  # 5 ms late
    est[250 - 10 : 250 - 6] = False  # recovers before the labelled take-off
    ev = evaluate(_estimate(est), _labels(truth))
    assert ev.takeoff.count == 3
    assert ev.takeoff.delay_ms.min == pytest.approx(5.0)
    assert ev.failures == 0


def test_window_after_caps_late_matches() -> None:
    truth = _gait()
    est = _shift(truth, 20)  # 50 ms late
    late = EvaluationParams(window_after_s=0.04)
    ev = evaluate(_estimate(est), _labels(truth), params=late)
    assert ev.touchdown.count == 0
    assert ev.touchdown.unmatched == 3
    assert ev.missed == 0


def test_estimate_stuck_in_contact_misses_take_offs_without_failures() -> None:
    truth = _gait()
    est = np.zeros_like(truth)
    est[100:] = True
    ev = evaluate(_estimate(est), _labels(truth))
    assert ev.touchdown.count == 1
    assert ev.takeoff.count == 0
    assert ev.takeoff.unmatched == 3
    assert ev.failures == 0
    assert ev.missed == 0


def test_invalid_samples_are_excluded() -> None:
    truth = _gait()
    est = _shift(truth, 3)
    est[300:305] = True
    valid = np.ones(truth.size, dtype=bool)
    valid[295:305] = False  # 25 ms: a glitch, shorter than gap_margin_s, not a gap
    ev = evaluate(_estimate(est), _labels(truth), valid=valid)
    assert ev.failures == 0 and ev.gaps == 0
    assert ev.samples.count == truth.size - 10


def test_sample_scores_known_confusion() -> None:
    y = np.array([1, 1, 1, 0, 0, 0, 0, 1], dtype=bool)
    c = np.array([1, 1, 0, 0, 0, 1, 0, 1], dtype=bool)
    p = np.array([0.9, 0.8, 0.4, 0.1, 0.2, 0.6, 0.0, 1.0])
    s = sample_scores(y, c, p)
    assert (s.tp, s.fp, s.tn, s.fn) == (3, 1, 3, 1)
    assert s.accuracy == pytest.approx(0.75)
    assert s.precision == pytest.approx(0.75)
    assert s.recall == pytest.approx(0.75)
    assert s.f1 == pytest.approx(0.75)
    want_brier = np.mean((p - y) ** 2)
    assert s.brier == pytest.approx(want_brier)
    pc = np.clip(p, 1e-9, 1 - 1e-9)
    want_ll = -np.mean(y * np.log(pc) + (~y) * np.log(1 - pc))
    assert s.log_loss == pytest.approx(want_ll)


def test_deterministic_estimate_has_brier_but_no_log_loss() -> None:
    y = np.array([1, 0, 1, 0], dtype=bool)
    c = np.array([1, 1, 1, 0], dtype=bool)
    s = sample_scores(y, c, c.astype(float))
    assert s.brier == pytest.approx(0.25)
    assert s.log_loss is None
    none = sample_scores(np.zeros(3, bool), np.zeros(3, bool), None)
    assert none.precision is None
    assert none.recall is None
    assert none.accuracy == 1.0


def test_delay_stats_known_values() -> None:
    s = delay_stats([1.0, 2.0, 3.0, 4.0])
    assert (s.count, s.mean, s.median, s.max, s.min) == (4, 2.5, 2.5, 4.0, 1.0)
    assert s.std == pytest.approx(math.sqrt(5.0 / 3.0))
    assert s.p95 == pytest.approx(3.85)
    assert delay_stats([]).mean is None
    assert delay_stats([7.0]).std == 0.0


def test_overall_brier_pools_feet() -> None:
    truth = _gait(stances=((10, 20),), n=40)
    p = np.where(truth, 0.75, 0.25)
    ev = evaluate(_estimate(truth, p), _labels(truth))
    assert ev.samples.brier == pytest.approx(0.0625)
    assert ev.samples.log_loss == pytest.approx(-math.log(0.75))


def test_mismatched_inputs_raise_data_errors() -> None:
    truth = _gait()
    with pytest.raises(DataError, match="samples"):
        evaluate(_estimate(truth[:-1]), _labels(truth))
    shifted = _labels(truth)
    shifted = ContactLabels(shifted.feet, shifted.t + 0.01, shifted.contact, "forces")
    with pytest.raises(DataError, match="different time stamps"):
        evaluate(_estimate(truth), shifted)
    with pytest.raises(DataError, match="share none"):
        evaluate(_estimate(truth), _labels(truth, ("RH",)))


def test_feet_without_labels_are_noted() -> None:
    truth = _gait()
    both = np.stack([truth, truth], axis=1)
    estimate = ContactEstimate(
        "x", ("LF", "RF"), np.arange(truth.size) / RATE, both.astype(float), both
    )
    ev = evaluate(estimate, _labels(truth, ("LF",)))
    assert ev.feet == ("LF",)
    assert "RF" in ev.notes[0]


def test_evaluation_params_from_config() -> None:
    gt = GroundTruthParams.from_config({"evaluation": {"window_before_s": 0.02}})
    assert EvaluationParams.from_ground_truth(gt).window_before_s == 0.02
    assert EvaluationParams.from_config({}) == EvaluationParams()
    with pytest.raises(ConfigError, match=r"evaluation\.window"):
        EvaluationParams.from_config({"evaluation": {"window": 1}})


def _runs(draw_lengths: list[int], start: bool) -> np.ndarray:
    out, state = [], start
    for n in draw_lengths:
        out.extend([state] * n)
        state = not state
    return np.array(out, dtype=bool)


@settings(max_examples=60, deadline=None)
@given(
    label_runs=st.lists(st.integers(1, 40), min_size=1, max_size=12),
    est_runs=st.lists(st.integers(1, 40), min_size=1, max_size=12),
    label_start=st.booleans(),
    est_start=st.booleans(),
)
def test_invariants_on_random_sequences(
    label_runs: list[int], est_runs: list[int], label_start: bool, est_start: bool
) -> None:
    y = _runs(label_runs, label_start)
    c = _runs(est_runs, est_start)
    n = min(y.size, c.size)
    y, c = y[:n], c[:n]
    ev = evaluate(_estimate(c), _labels(y))
    for scores in (ev.touchdown, ev.takeoff):
        assert scores.count + scores.unmatched == scores.labelled
        if scores.count:
            assert scores.delay_ms.min is not None
            assert scores.delay_ms.min >= -50.0 - 1e-9
    before = np.concatenate(([False], c[:-1]))  # contact at sample 0 is a rise at 0
    rises_in_air = int(np.count_nonzero(c & ~before & ~y))
    assert ev.failures <= rises_in_air
    assert ev.missed <= ev.stance_phases
    assert ev.samples.count == n
    same = evaluate(_estimate(y), _labels(y))
    assert (same.failures, same.missed, same.touchdown.unmatched, same.takeoff.unmatched) == (
        0,
        0,
        0,
        0,
    )
    assert same.samples.accuracy == 1.0
    assert same.touchdown.delay_ms.max in (None, 0.0)


def test_contact_at_the_first_sample_in_an_air_phase_is_a_failure() -> None:
    truth = np.zeros(100, dtype=bool)
    truth[20:30] = True
    est = np.zeros(100, dtype=bool)
    est[:5] = True  # in contact from sample 0, while the label says air
    est[20:30] = True
    ev = evaluate(_estimate(est), _labels(truth))
    assert ev.failures == 1
    assert ev.failure_events[0].index == 0
    assert ev.touchdown.count == 1 and ev.touchdown.delay_ms.mean == 0.0


def test_a_rise_on_the_take_off_sample_can_match_the_next_touch_down() -> None:
    truth = _gait(stances=((100, 250), (300, 450)))
    est = truth.copy()
    est[245:250] = False  # the estimate lifts off 5 samples early ...
    est[250:300] = True  # ... and is back in contact from the labelled take-off sample
    ev = evaluate(_estimate(est), _labels(truth), params=EvaluationParams(window_before_s=0.2))
    assert ev.failures == 0
    assert ev.touchdown.count == 2
    assert ev.touchdown.delay_ms.min == pytest.approx(-50 * DT_MS)


def _gapped(n_before: int, gap_s: float, n_after: int) -> np.ndarray:
    """A 400 Hz clock with one gap of `gap_s` seconds after `n_before` samples."""
    t = np.arange(n_before + n_after) / RATE
    t[n_before:] += gap_s
    return t


def _on_clock(t: np.ndarray, truth: np.ndarray, est: np.ndarray) -> tuple[Any, Any]:
    labels = ContactLabels(feet=("LF",), t=t, contact=truth[:, None], source="forces")
    estimate = ContactEstimate(
        name="x", feet=("LF",), t=t, probability=est[:, None].astype(float), contact=est[:, None]
    )
    return estimate, labels


def test_no_event_is_matched_across_a_gap() -> None:
    # Issue 14: a take-off just before a 2 s gap matched the first sample after it (2007 ms).
    t = _gapped(1600, 2.0, 800)  # gap after t = 3.9975 s
    truth = np.zeros(t.size, dtype=bool)
    truth[1000:1540] = True  # take-off at 3.85 s, 147.5 ms before the gap
    truth[1700:1900] = True  # a normal stance after the gap
    est = truth.copy()
    est[1540:1600] = True  # the estimate holds contact until the gap ...
    est[1600:1620] = True  # ... and after it (the filter restarts in contact)
    est[1705:1895] = True
    est[1700:1705] = False
    est[1895:1900] = True
    ev = evaluate(*_on_clock(t, truth, est))
    delays = [e.delay_ms for e in ev.events if e.delay_ms is not None]
    assert max(abs(d) for d in delays) < 50.0  # never ~2000 ms
    takeoff_at_gap = [e for e in ev.events if e.kind == "takeoff" and e.label_index == 1540]
    assert takeoff_at_gap and takeoff_at_gap[0].estimate_index is None  # unmatched, not 2 s late
    assert ev.failures == 0  # the restart in contact after the gap is no false contact
    td = [e for e in ev.events if e.kind == "touchdown" and e.label_index == 1700]
    assert td[0].delay_ms == pytest.approx(5 * DT_MS)


def test_samples_around_a_gap_are_excluded_and_reported() -> None:
    t = _gapped(800, 2.0, 800)
    truth = np.zeros(t.size, dtype=bool)
    truth[200:400] = True
    truth[1100:1300] = True
    est = truth.copy()
    est[805:830] = True  # restart after the gap: a blip in a labelled air phase
    prm = EvaluationParams(gap_margin_s=0.1)
    ev = evaluate(*_on_clock(t, truth, est), params=prm)
    assert ev.gaps == 1
    near = (t >= t[799] - 0.1) & (t <= t[800] + 0.1)
    assert ev.gap_excluded_samples == int(near.sum()) == 82
    assert ev.samples.count == t.size - 82
    assert ev.failures == 0
    assert any("1 gap in the data (2.000 s" in n and "82 samples" in n for n in ev.notes)
    # Without the margin the restart blip is scored as a failure: the exclusion is what saves it.
    bare = evaluate(*_on_clock(t, truth, est), params=EvaluationParams(gap_margin_s=0.0))
    assert bare.failures == 1 and bare.gap_excluded_samples == 2


def test_a_long_invalid_stretch_is_a_gap() -> None:
    # Another signal missing for 1 s (valid False) splits the windows like a time gap.
    truth = _gait(1600, ((100, 700), (900, 1400)))
    est = _shift(truth, 4)
    est[700:1000] = True  # the estimate stays in contact through the invalid stretch
    valid = np.ones(truth.size, dtype=bool)
    valid[690:1000] = False
    ev = evaluate(_estimate(est), _labels(truth), valid=valid)
    assert ev.gaps == 1
    assert all(e.delay_ms is None or abs(e.delay_ms) < 20 for e in ev.events)
    assert ev.failures == 0
