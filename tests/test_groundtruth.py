"""Ground-truth labels: hysteresis, minimum durations, bias removal, sources, events."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from contactlog.errors import ConfigError, DataError
from contactlog.groundtruth import (
    GroundTruthParams,
    enforce_min_durations,
    events,
    ground_truth,
    hysteresis,
    labels_from_forces,
    labels_from_truth,
    phases,
)
from contactlog.io.recording import ContactTruth, FootForces, Recording

RATE = 1000.0


def _t(n: int) -> np.ndarray:
    return np.arange(n, dtype=np.float64) / RATE


def _forces(fz: np.ndarray, extra: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> FootForces:
    f = np.zeros((fz.size, 1, 3))
    f[:, 0, 2] = fz
    f[:, 0, :] += np.asarray(extra)
    return FootForces(feet=("LF_FOOT",), force=f)


def test_hysteresis_switches_on_above_f_on_and_off_below_f_off() -> None:
    s = np.array([0.0, 25, 35, 25, 15, 25, 35, 30, 20])
    got = hysteresis(s, f_on=30.0, f_off=20.0)
    assert got.tolist() == [False, False, True, True, False, False, True, True, True]


def test_hysteresis_initial_state_is_the_first_decisive_sample() -> None:
    assert hysteresis(np.array([25.0, 25, 35]), 30.0, 20.0).tolist() == [True] * 3
    assert hysteresis(np.array([25.0, 25, 10]), 30.0, 20.0).tolist() == [False] * 3
    assert hysteresis(np.array([25.0, 25]), 30.0, 20.0).tolist() == [False] * 2


def test_hysteresis_holds_state_through_nan() -> None:
    s = np.array([40.0, np.nan, np.nan, 10.0, np.nan])
    assert hysteresis(s, 30.0, 20.0).tolist() == [True, True, True, False, False]


def test_phases_gives_runs_with_exclusive_ends() -> None:
    starts, ends = phases(np.array([True, True, False, True, False, False, True]))
    assert starts.tolist() == [0, 3, 6]
    assert ends.tolist() == [2, 4, 7]


def test_min_air_fills_a_bounce_and_min_contact_drops_a_spike() -> None:
    c = np.zeros(100, dtype=bool)
    c[20:50] = True
    c[52:80] = True  # a 2 ms bounce at 50..52
    c[90:93] = True  # a 3 ms spike
    got = enforce_min_durations(c, _t(100), min_contact_s=0.005, min_air_s=0.005)
    want = np.zeros(100, dtype=bool)
    want[20:80] = True
    assert np.array_equal(got, want)


def test_min_durations_keep_phases_at_the_record_ends() -> None:
    c = np.zeros(50, dtype=bool)
    c[:2] = True
    c[48:] = True
    got = enforce_min_durations(c, _t(50), min_contact_s=0.01, min_air_s=0.0)
    assert np.array_equal(got, c)


def test_labels_from_forces_with_known_stance() -> None:
    fz = np.zeros(200)
    fz[50:120] = 100.0
    labels = labels_from_forces(_t(200), _forces(fz), GroundTruthParams(f_on=30, f_off=20))
    assert labels.source == "forces"
    assert labels.feet == ("LF_FOOT",)
    assert labels.valid is None
    assert np.flatnonzero(labels.contact[:, 0]).tolist() == list(range(50, 120))


def test_bias_removal_initial_window() -> None:
    fz = np.full(300, 50.0)  # 50 N offset: always "on" without bias removal
    fz[100:200] += 100.0
    raw = labels_from_forces(_t(300), _forces(fz), GroundTruthParams(f_on=30, f_off=20))
    assert raw.contact.all()
    p = GroundTruthParams(bias="initial", bias_window_s=0.05, f_on=30, f_off=20)
    fixed = labels_from_forces(_t(300), _forces(fz), p)
    assert np.flatnonzero(fixed.contact[:, 0]).tolist() == list(range(100, 200))
    assert "largest removed bias 50 N" in fixed.description


def test_bias_removal_from_the_lowest_readings() -> None:
    fz = np.full(400, -40.0)  # a negative offset hides the first 40 N of every stance
    fz[100:300] += 60.0  # stance reads +20 N raw, 60 N corrected
    fixed = GroundTruthParams(f_on=30, f_off=20)
    assert not labels_from_forces(_t(400), _forces(fz), fixed).contact.any()
    p = GroundTruthParams(bias="air", bias_quantile=0.2, f_on=30, f_off=20)
    got = labels_from_forces(_t(400), _forces(fz), p)
    assert np.flatnonzero(got.contact[:, 0]).tolist() == list(range(100, 300))


def test_norm_counts_tangential_force_but_normal_component_does_not() -> None:
    fz = np.zeros(100)
    forces = _forces(fz, extra=(40.0, 0.0, 0.0))
    fixed = GroundTruthParams(f_on=30, f_off=20)
    assert not labels_from_forces(_t(100), forces, fixed).contact.any()
    norm = GroundTruthParams(component="norm", f_on=30, f_off=20)
    assert labels_from_forces(_t(100), forces, norm).contact.all()


def test_tilted_normal_is_normalized() -> None:
    fz = np.zeros(100)
    forces = _forces(fz, extra=(50.0, 0.0, 50.0))  # along (1, 0, 1)
    p = GroundTruthParams(normal=(2.0, 0.0, 2.0), f_on=70.0, f_off=60.0)
    assert labels_from_forces(_t(100), forces, p).contact.all()  # |f| = 70.7 N


def test_nan_forces_mark_labels_invalid() -> None:
    fz = np.zeros(50)
    fz[10:20] = np.nan
    labels = labels_from_forces(_t(50), _forces(fz), GroundTruthParams(f_on=30, f_off=20))
    assert labels.valid is not None
    assert np.flatnonzero(~labels.valid[:, 0]).tolist() == list(range(10, 20))


def test_params_from_config_validates_keys_and_thresholds() -> None:
    p = GroundTruthParams.from_config(
        {"f_on": 50, "f_off": 10, "evaluation": {"window_before_s": 0.1}}
    )
    assert (p.f_on, p.f_off) == (50.0, 10.0)
    assert GroundTruthParams.from_config(None) == GroundTruthParams()
    with pytest.raises(ConfigError, match=r"ground_truth\.f_onn"):
        GroundTruthParams.from_config({"f_onn": 5})
    with pytest.raises(ConfigError, match="f_off"):
        GroundTruthParams.from_config({"f_on": 10, "f_off": 20})
    with pytest.raises(ConfigError, match=r"ground_truth\.evaluation\.window_befor_s"):
        GroundTruthParams.from_config({"evaluation": {"window_befor_s": 0.1}})
    with pytest.raises(ConfigError, match=r"ground_truth\.component"):
        GroundTruthParams.from_config({"component": "z"})


def test_events_give_rising_and_falling_edges() -> None:
    c = np.array([[True, False], [False, False], [True, True], [True, False]])
    t = np.array([0.0, 0.1, 0.2, 0.3])
    lf, rf = events(c, t, ("LF", "RF"))
    assert lf.touchdown_idx.tolist() == [2]
    assert lf.takeoff_idx.tolist() == [1]
    assert rf.touchdown_t.tolist() == [0.2]
    assert rf.takeoff_t.tolist() == [0.3]
    with pytest.raises(DataError):
        events(c, t, ("LF",))


def _recording(forces: bool, truth: bool) -> Recording:
    n = 100
    fz = np.zeros(n)
    fz[30:60] = 80.0
    flags = np.zeros((n, 1), dtype=bool)
    flags[28:60, 0] = True
    return Recording(
        path=Path("log.mcap"),
        t=_t(n),
        joint_names=("j",),
        joint_position=np.zeros((n, 1)),
        foot_forces=_forces(fz) if forces else None,
        truth=ContactTruth(("LF_FOOT",), flags, fz[:, None]) if truth else None,
    )


def test_ground_truth_prefers_forces_and_keeps_the_simulator_flags() -> None:
    gt = ground_truth(_recording(True, True))
    assert gt.primary == "forces"
    assert set(gt.labels) == {"forces", "simulator"}
    assert gt.default is not None
    assert np.flatnonzero(gt.default.contact[:, 0])[0] == 30
    assert np.flatnonzero(gt.labels["simulator"].contact[:, 0])[0] == 28
    sim = ground_truth(_recording(True, True), GroundTruthParams(source="simulator"))
    assert sim.primary == "simulator"


def test_ground_truth_without_any_source() -> None:
    gt = ground_truth(_recording(False, False))
    assert gt.primary is None
    assert gt.default is None
    assert "no ground truth" in gt.notes[0]
    with pytest.raises(DataError, match="foot forces"):
        ground_truth(_recording(False, True), GroundTruthParams(source="forces"))


def test_labels_from_truth_checks_the_shape() -> None:
    truth = ContactTruth(("LF",), np.zeros((5, 1), dtype=bool), np.zeros((5, 1)))
    assert labels_from_truth(_t(5), truth).source == "simulator"
    with pytest.raises(DataError, match="shape"):
        labels_from_truth(_t(6), truth)


def test_simulator_bounces_merge_into_one_stance_by_default() -> None:
    flags = np.zeros((300, 1), dtype=bool)
    flags[100:125, 0] = True  # impact: 25 ms contact, 2 ms air, then the stance
    flags[127:280, 0] = True
    flags[200:202, 0] = True
    flags[40:42, 0] = True  # a 2 ms scuff in the swing
    truth = ContactTruth(("LF",), flags, np.zeros((300, 1)))
    merged = labels_from_truth(_t(300), truth)
    want = np.zeros(300, dtype=bool)
    want[100:280] = True
    assert np.array_equal(merged.contact[:, 0], want)
    assert "min air 4 ms (4 samples)" in merged.description
    assert "1 air gaps shorter than 4 ms filled" in merged.description
    raw = labels_from_truth(_t(300), truth, GroundTruthParams(min_contact_s=0, min_air_s=0))
    assert np.array_equal(raw.contact, flags)
