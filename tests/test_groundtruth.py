"""Ground-truth labels: hysteresis, minimum durations, bias removal, sources, events."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from contactlog.errors import ConfigError, DataError
from contactlog.groundtruth import (
    GroundTruthParams,
    LabelScales,
    enforce_min_durations,
    events,
    ground_truth,
    hysteresis,
    labels_from_forces,
    labels_from_hand,
    labels_from_height,
    labels_from_switch,
    labels_from_truth,
    phases,
)
from contactlog.io.recording import ContactTruth, FootForces, FootSignal, Recording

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


# --- ground truth from every source (issue 12 item 3, issue 13 item 6) ---------------------

SCALES = LabelScales(weight_per_foot=80.0, foot_radius=0.02)


def _gait(n: int = 2000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Stance 60 % of a 0.5 s stride at 1 kHz, with a smooth 10 ms load rise: (contact, load)."""
    t = _t(n)
    phase = (t % 0.5) / 0.5
    contact = phase < 0.6
    load = np.clip(np.minimum(phase, 0.6 - phase) / 0.01, 0.0, 1.0) * (phase < 0.6)
    return contact, load


def _feet_forces(loads: list[np.ndarray], gains: list[float], biases: list[float]) -> FootForces:
    rng = np.random.default_rng(0)
    n = loads[0].size
    f = np.zeros((n, len(loads), 3))
    for i, (load, gain, bias) in enumerate(zip(loads, gains, biases, strict=True)):
        f[:, i, 2] = gain * 150.0 * load + bias + rng.normal(scale=1.0, size=n)
    return FootForces(tuple(f"F{i}" for i in range(len(loads))), f)


def test_auto_thresholds_follow_each_foots_gain_and_bias() -> None:
    contact, load = _gait()
    forces = _feet_forces([load, load, load], gains=[1.0, 0.7, 1.3], biases=[0.0, 25.0, -40.0])
    got = labels_from_forces(_t(load.size), forces, GroundTruthParams(), SCALES)
    for i in range(3):
        np.testing.assert_array_equal(got.contact[:, i], got.contact[:, 0])
        assert "auto" in str(got.details[f"F{i}"]["thresholds"])
    # The labels match the true stance to within the load rise (10 ms).
    assert np.mean(got.contact[:, 0] != contact) < 0.02
    on = [float(got.details[f"F{i}"]["f_on"]) for i in range(3)]
    assert on[1] > on[0] > on[2]  # bias +25 N, none, -40 N: thresholds move with them
    assert "F1 on >" in got.description


def test_raw_ticks_label_like_newtons() -> None:
    _, load = _gait()
    newton = _feet_forces([load], [1.0], [0.0])
    ticks = FootForces(newton.feet, np.round(newton.force * 3.7 + 120.0))
    a = labels_from_forces(_t(load.size), newton, GroundTruthParams(), SCALES)
    b = labels_from_forces(_t(load.size), ticks, GroundTruthParams(), SCALES)
    assert np.mean(a.contact != b.contact) < 0.002


def test_a_foot_without_two_levels_falls_back_to_the_weight_per_foot() -> None:
    n = 1000
    flat = FootForces(("F0",), np.zeros((n, 1, 3)) + np.array([0.0, 0.0, 3.0]))
    got = labels_from_forces(_t(n), flat, GroundTruthParams(), SCALES)
    assert got.details["F0"]["f_on"] == pytest.approx(0.4 * 80.0)
    assert "weight per foot" in str(got.details["F0"]["thresholds"])
    scaled = labels_from_forces(_t(n), flat, GroundTruthParams(thresholds="scaled"), SCALES)
    assert scaled.details["F0"]["f_off"] == pytest.approx(0.25 * 80.0)
    with pytest.raises(DataError, match="f_on and f_off"):
        labels_from_forces(_t(n), flat, GroundTruthParams())


def test_the_1kg_leg_case_has_stance_with_auto_and_a_warning_with_newtons() -> None:
    _, load = _gait()
    light = FootForces(("foot",), np.zeros((load.size, 1, 3)))
    light.force[:, 0, 2] = 12.0 * load  # a 1 kg leg: stance peaks well below 30 N
    rec = Recording(Path("leg.csv"), _t(load.size), ("j",), np.zeros((load.size, 1)),
                    foot_forces=light)
    auto = ground_truth(rec, GroundTruthParams(), SCALES)
    assert auto.default is not None and auto.default.contact.any()
    assert not auto.warnings
    fixed = ground_truth(rec, GroundTruthParams(f_on=30, f_off=20), SCALES)
    assert fixed.warnings and "foot has no stance" in fixed.warnings[0]
    assert fixed.warnings[0] in fixed.notes


def test_a_foot_always_on_the_ground_is_a_warning() -> None:
    n = 500
    truth = ContactTruth(("LF",), np.ones((n, 1), dtype=bool), np.full((n, 1), 50.0))
    rec = Recording(Path("log.mcap"), _t(n), ("j",), np.zeros((n, 1)), truth=truth)
    gt = ground_truth(rec)
    assert any("LF has no air phase" in w for w in gt.warnings)


def _signal(values: np.ndarray, valid: np.ndarray | None = None) -> FootSignal:
    v = values.reshape(values.shape[0], -1) if values.ndim == 1 else values
    ok = np.ones(v.shape[:2], dtype=bool) if valid is None else valid.reshape(v.shape[0], -1)
    return FootSignal(("LF",), v, ok, "test")


def test_switch_debounce_fills_chatter_keeps_a_36ms_bounce_and_counts_merges() -> None:
    c = np.zeros(1000)
    c[100:400] = 1.0
    c[103:105] = 0.0  # 2 ms of chatter: filled (min air: 4 samples = 4 ms at 1 kHz)
    c[600:900] = 1.0
    c[610:646] = 0.0  # a real 36 ms bounce: kept
    got = labels_from_switch(_t(1000), _signal(c))
    starts, _ = phases(got.contact[:, 0])
    assert starts.tolist() == [100, 600, 646]
    assert "1 air gaps shorter than 4 ms filled" in got.description
    assert got.source == "switch" and "contact switches" in got.description
    long = labels_from_switch(_t(1000), _signal(c), GroundTruthParams(min_air_s=0.05))
    assert phases(long.contact[:, 0])[0].tolist() == [100, 600]
    assert "2 air gaps shorter than 50 ms filled" in long.description


def test_height_labels_from_a_hopping_foot_with_a_mocap_gap() -> None:
    n = 2000
    contact, _ = _gait(n)
    t = _t(n)
    z = np.where(contact, 0.02, 0.02 + 0.05 * np.sin(np.pi * ((t % 0.5) / 0.5 - 0.6) / 0.4))
    z = z + 0.3  # markers 30 cm above the floor: the stance level is found, not assumed
    pos = np.zeros((n, 1, 3))
    pos[:, 0, 2] = z + np.random.default_rng(0).normal(scale=2e-4, size=n)
    valid = np.ones((n, 1), dtype=bool)
    valid[1200:1300] = False
    pos[1200:1300] = np.nan
    got = labels_from_height(t, FootSignal(("LF",), pos, valid, "mocap"), GroundTruthParams(),
                             SCALES)
    # Known answer: the foot descends at 0.05 pi / 0.2 = 0.79 m/s, so it is within
    # height_on = 0.2 r = 4 mm of the ground 5 ms before touch-down, and above
    # height_off = 8 mm 10 ms after take-off.
    true_td, true_to = phases(contact)
    got_td, got_to = phases(got.contact[:, 0])
    for a in true_td[1:]:
        if not 1150 < a < 1350:
            assert np.min(np.abs(got_td - (a - 5))) <= 1.5, (a, got_td)
    for b in true_to:
        if not 1150 < b < 1350:
            assert np.min(np.abs(got_to - (b + 10))) <= 1.5, (b, got_to)
    assert got.valid is not None and not got.valid[1250, 0]
    assert got.details["LF"]["stance_height_m"] == pytest.approx(0.32, abs=2e-3)
    assert got.source == "height" and "motion-capture foot height" in got.description
    with pytest.raises(DataError, match="foot radius"):
        labels_from_height(t, FootSignal(("LF",), pos, valid, "m"), None, LabelScales(80.0, 0.0))


def test_hand_labels_are_used_as_given_and_partial() -> None:
    c = np.zeros(300)
    c[50:150] = 1.0
    c[200:220] = np.nan
    valid = np.isfinite(c)
    got = labels_from_hand(_t(300), _signal(np.nan_to_num(c), valid))
    assert got.contact[:, 0].sum() == 100
    assert got.valid is not None and not got.valid[210, 0]
    assert got.source == "labels" and "hand labels" in got.description


def test_simulator_labels_from_exact_forces_when_no_flags() -> None:
    n = 300
    f = np.zeros((n, 1, 3))
    f[100:200, 0, 2] = 5.0
    got = labels_from_truth(_t(n), None, None, FootForces(("LF",), f))
    assert phases(got.contact[:, 0])[0].tolist() == [100]
    assert "exact normal force" in got.description


def test_ground_truth_names_every_source_and_errors_name_the_missing_one() -> None:
    n = 400
    c = np.zeros(n)
    c[100:300] = 1.0
    rec = Recording(Path("log.csv"), _t(n), ("j",), np.zeros((n, 1)),
                    switch=_signal(c), labels=_signal(c))
    gt = ground_truth(rec, GroundTruthParams(), SCALES)
    assert gt.primary == "switch" and set(gt.labels) == {"switch", "labels"}
    assert ground_truth(rec, GroundTruthParams(source="labels"), SCALES).primary == "labels"
    with pytest.raises(DataError, match=r"no mocap foot positions .*sources it has: switch"):
        ground_truth(rec, GroundTruthParams(source="height"), SCALES)


def test_force_levels_with_a_short_air_phase_and_two_load_levels() -> None:
    """A walk: 12 % air, stance loads of 80 and 150 N, loading ramps between."""
    from contactlog.groundtruth import force_levels

    rng = np.random.default_rng(2)
    air = 5.0 + rng.normal(scale=3.0, size=1200)
    ramps = rng.uniform(0.0, 80.0, size=300)
    two_feet = 80.0 + rng.normal(scale=10.0, size=5700)
    three_feet = 150.0 + rng.normal(scale=10.0, size=2800)
    lv = force_levels(np.concatenate([air, ramps, two_feet, three_feet]))
    assert lv is not None
    assert lv.air == pytest.approx(5.0, abs=0.5) and lv.noise == pytest.approx(3.0, rel=0.2)
    assert lv.stance_fraction == pytest.approx(0.88, abs=0.02)
    # The same readings without the air phase: the 80 N level is not air (readings below it).
    assert force_levels(np.concatenate([ramps, two_feet, three_feet])) is None
    assert force_levels(air) is None  # one level: never in stance


def test_height_stance_level_survives_a_foot_pressing_into_soft_ground() -> None:
    n = 2000
    contact, _ = _gait(n)
    t = _t(n)
    z = np.where(contact, 0.02, 0.07)
    rises = np.flatnonzero(np.diff(contact.astype(int)) > 0) + 1
    for r in rises:
        z[r : r + 15] -= 0.003  # 3 mm of penetration for 15 ms after each touch-down
    pos = np.zeros((n, 1, 3))
    pos[:, 0, 2] = z + np.random.default_rng(3).normal(scale=1e-4, size=n)
    sig = FootSignal(("LF",), pos, np.ones((n, 1), dtype=bool), "mocap")
    got = labels_from_height(t, sig, GroundTruthParams(), SCALES)
    assert got.details["LF"]["level"] == "its lower height level"
    assert got.details["LF"]["stance_height_m"] == pytest.approx(0.02, abs=1e-3)
    assert np.mean(got.contact[:, 0] != contact) < 0.01


@pytest.mark.parametrize(
    ("mapping", "needle"),
    [
        ({"thresholds": "fixed"}, r"ground_truth\.thresholds"),
        ({"f_on": 30}, "give both f_on and f_off"),
        ({"auto_on": 0.1, "auto_off": 0.2}, "auto_off"),
        ({"f_on_weight": 0.1, "f_off_weight": 0.2}, "f_off_weight"),
        ({"height_on": 0.5, "height_off": 0.4}, "height_on"),
        ({"min_air_s": -0.01}, "min_air_s must be >= 0 s or auto"),
        ({"min_contact_s": "soon"}, r"ground_truth\.min_contact_s"),
        ({"source": "mocap"}, r"ground_truth\.source"),
        ({"auto_min_fraction": 0.6}, r"ground_truth\.auto_min_fraction"),
    ],
)
def test_bad_ground_truth_keys_are_one_line_config_errors(
    mapping: dict[str, object], needle: str
) -> None:
    with pytest.raises(ConfigError, match=needle) as err:
        GroundTruthParams.from_config(mapping)
    assert "\n" not in str(err.value)


def test_min_durations_auto_are_four_sample_periods() -> None:
    p = GroundTruthParams()
    assert p.min_durations(0.0025) == pytest.approx((0.01, 0.01))
    assert p.min_durations(0.001) == pytest.approx((0.004, 0.004))
    given = GroundTruthParams(min_contact_s=0.02, min_air_s=0.0)
    assert given.min_durations(0.0025) == (0.02, 0.0)
    assert given.describe_durations(0.0025) == "min contact 20 ms, min air 0 ms"
