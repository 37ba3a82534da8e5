"""The .rrd writer, checked by reading the file back with Rerun's own reader."""

from __future__ import annotations

import logging
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import rerun as rr
from numpy.typing import NDArray
from rerun.chunk import RrdReader

import contactlog.report.rerun as rrd
from contactlog.errors import DataError, UsageError
from contactlog.estimators.result import ContactEstimate
from contactlog.groundtruth import ContactLabels, events
from contactlog.io.recording import FootForces
from contactlog.reconstruct.state import ReconstructionInfo, RobotState
from contactlog.report.rerun import (
    DISPLAY_HZ,
    SIGNALS_COMPONENT,
    TIMELINE,
    clock_ns,
    display_steps,
    event_path,
    foot_positions,
    joint_transform,
    probability_colors,
    signal_field,
    signal_selector,
    signals_path,
    time_column,
    write_rrd,
)
from contactlog.robot import RobotModel, RobotSpec, load_robot

FloatArray = NDArray[np.float64]

RATE = 400.0
STEPS = 400
INFO = ReconstructionInfo("test", "test", "measured", "none", 0.0, True)


# ------------------------------------------------------------------ fixtures


@dataclass(frozen=True)
class Case:
    """A robot state, two estimates, labels and forces with known values."""

    robot: RobotModel
    state: RobotState
    estimates: tuple[ContactEstimate, ...]
    labels: ContactLabels
    forces: FootForces


def _anymal_case(steps: int = STEPS, t0: float = 0.0) -> Case:
    robot = load_robot(RobotSpec(preset="anymal_b"))
    t = t0 + np.arange(steps) / RATE
    s = t - t0
    q = np.tile(robot.neutral(), (steps, 1))
    q[:, 0] = 0.1 * s
    q[:, 2] = 0.5 + 0.02 * np.sin(2 * np.pi * 0.5 * s)
    yaw = 0.3 * s
    q[:, 5] = np.sin(yaw / 2)
    q[:, 6] = np.cos(yaw / 2)
    for i, leg in enumerate(robot.legs):
        for j, name in enumerate(leg.joints):
            idx = robot.model.joints[robot.model.getJointId(name)].idx_q
            q[:, idx] = (0.1, 0.6, -1.0)[j] + 0.3 * np.sin(2 * np.pi * s + i + j)
    state = RobotState(
        t=t,
        q=q,
        v=np.zeros((steps, robot.nv)),
        a=np.zeros((steps, robot.nv)),
        tau=None,
        valid=np.ones(steps, dtype=np.bool_),
        info=INFO,
    )
    feet = robot.feet
    p = 0.5 + 0.5 * np.sin(2 * np.pi * 2.0 * s[:, None] + np.arange(len(feet))[None, :])
    prob = ContactEstimate(
        name="prob",
        feet=feet,
        t=t,
        probability=p,
        contact=p > 0.5,
        terms={"dynamics": p**2, "differential": 1.0 - p, "kinematics": np.sqrt(p)},
        transition_from_contact=0.1 * p,
        transition_from_air=0.2 * (1.0 - p),
        force=np.stack([10.0 * p, 20.0 * p, 300.0 * p], axis=-1),
    )
    gm = ContactEstimate(
        name="gm",
        feet=feet,
        t=t,
        probability=(p > 0.3).astype(np.float64),
        contact=p > 0.3,
        force=np.stack([p, -p, 250.0 * p], axis=-1),
    )
    labels = ContactLabels(feet=feet, t=t, contact=p > 0.6, source="forces")
    forces = FootForces(feet=feet, force=np.stack([5.0 * p, -5.0 * p, 280.0 * p], axis=-1))
    return Case(robot, state, (prob, gm), labels, forces)


@pytest.fixture(scope="module")
def case() -> Case:
    return _anymal_case()


@dataclass(frozen=True)
class Entity:
    """One entity's temporal rows, sorted by time, and its static components."""

    times: NDArray[np.int64]
    columns: Mapping[str, list[Any]]
    static: Mapping[str, list[Any]]

    @property
    def rows(self) -> int:
        return int(self.times.shape[0])

    def scalars(self) -> FloatArray:
        """(rows,) or (rows, k) scalar values."""
        values = np.array(self.columns["Scalars:scalars"], dtype=np.float64)
        return values[:, 0] if values.shape[1] == 1 else values

    def signal(self, foot: str, source: str, signal: str) -> NDArray[np.float32]:
        """(rows,) one series of the signals struct, as stored (float32)."""
        rows = self.columns[SIGNALS_COMPONENT]
        values = [row[0][signal_field(foot)][signal_field(source)][signal] for row in rows]
        return np.array([np.nan if v is None else v for v in values], dtype=np.float32)

    def fields(self) -> dict[str, dict[str, set[str]]]:
        """foot -> source -> signals of the signals struct."""
        row = self.columns[SIGNALS_COMPONENT][0][0]
        return {foot: {src: set(sig) for src, sig in by.items()} for foot, by in row.items()}


def read_rrd(path: Path) -> dict[str, Entity]:
    """Every entity of the recording, merged over chunks."""
    temporal: dict[str, list[dict[str, list[Any]]]] = {}
    static: dict[str, dict[str, list[Any]]] = {}
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch().to_pydict()
        if chunk.is_static:
            static.setdefault(chunk.entity_path, {}).update(batch)
        else:
            temporal.setdefault(chunk.entity_path, []).append(batch)
    out: dict[str, Entity] = {}
    for entity in set(temporal) | set(static):
        parts = temporal.get(entity, [])
        times = np.array([_ns(v) for part in parts for v in part[TIMELINE]], dtype=np.int64)
        order = np.argsort(times, kind="stable")
        keys = {k for part in parts for k in part if k not in (TIMELINE, "rerun.controls.RowId")}
        merged = {k: [v for part in parts for v in part[k]] for k in keys}
        out[entity] = Entity(
            times=times[order],
            columns={k: [vals[i] for i in order] for k, vals in merged.items()},
            static=static.get(entity, {}),
        )
    return out


def _ns(value: Any) -> int:
    if hasattr(value, "value"):  # pandas-free pyarrow scalars come back as timedelta/datetime
        return int(value.value)
    if hasattr(value, "total_seconds"):
        return round(value.total_seconds() * 1e9)
    if hasattr(value, "timestamp"):
        return round(value.timestamp() * 1e9)
    return int(value)


def _write(tmp_path: Path, case: Case, name: str = "out.rrd", **kwargs: Any) -> Path:
    path = tmp_path / name
    write_rrd(
        path,
        robot=case.robot,
        state=case.state,
        estimates=case.estimates,
        labels=case.labels,
        foot_forces=case.forces,
        **kwargs,
    )
    return path


@pytest.fixture(scope="module")
def written(case: Case, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Entity]:
    return read_rrd(_write(tmp_path_factory.mktemp("rrd"), case))


# ------------------------------------------------------------------ layout and counts


def _f32(values: Any) -> NDArray[np.float32]:
    return np.asarray(values, dtype=np.float32)


def test_per_foot_series_keep_every_sample_in_one_entity(
    case: Case, written: dict[str, Entity]
) -> None:
    signals = written[signals_path()]
    assert signals.rows == STEPS
    prob_fields = {
        "probability", "contact", "dynamics", "differential", "kinematics",
        "from_contact", "from_air", "force_x", "force_y", "force_z",
    }
    for foot in case.robot.feet:
        assert signals.fields()[foot] == {
            "prob": prob_fields,
            "gm": {"probability", "contact", "force_x", "force_y", "force_z"},  # no terms
            "truth": {"contact"},
            "measured": {"force_x", "force_y", "force_z"},
        }
    # nothing else is sent per sample: one row per step in all
    per_step = [name for name, e in written.items() if e.rows == STEPS]
    assert per_step == [signals_path()]


def test_the_3d_scene_is_decimated_to_the_display_rate(
    case: Case, written: dict[str, Entity]
) -> None:
    shown = display_steps(case.state.t, np.ones(STEPS, dtype=np.bool_))
    # 1 s at 400 Hz: every 8th step (50 slots of 20 ms), and the last step
    np.testing.assert_array_equal(shown, [*range(0, STEPS, round(RATE / DISPLAY_HZ)), STEPS - 1])
    expected = clock_ns(case.state.t[shown])
    joints = [f"/robot/joints/{name}" for name in case.robot.joint_names]
    trails = [f"/world/feet/{foot}" for foot in case.robot.feet]
    for entity in [*joints, "/robot/base_pose", *trails]:
        np.testing.assert_array_equal(written[entity].times, expected, err_msg=entity)
    assert np.diff(expected[:-1]).min() >= 1e9 / DISPLAY_HZ - 1


def test_display_steps_known_answer() -> None:
    t = np.arange(20) * 0.005  # 200 Hz: two steps per 10 ms slot
    ok = np.ones(20, dtype=np.bool_)
    np.testing.assert_array_equal(display_steps(t, ok, hz=100.0), [0, 2, 4, 6, 8, 10, 12, 14,
                                                                    16, 18, 19])
    ok[:3] = False  # the slots start at the first shown step
    assert display_steps(t, ok, hz=100.0)[:2].tolist() == [3, 5]
    assert display_steps(t, np.zeros(20, dtype=np.bool_)).size == 0


def test_time_is_the_log_clock(case: Case, written: dict[str, Entity]) -> None:
    expected = clock_ns(case.state.t)
    np.testing.assert_array_equal(expected[:3], [0, 2_500_000, 5_000_000])
    np.testing.assert_array_equal(written[signals_path()].times, expected)
    shown = display_steps(case.state.t, np.ones(STEPS, dtype=np.bool_))
    np.testing.assert_array_equal(written["/robot/base_pose"].times, expected[shown])


def test_series_values_match_the_estimates(case: Case, written: dict[str, Entity]) -> None:
    prob, gm = case.estimates
    signals = written[signals_path()]
    for i, foot in enumerate(case.robot.feet):
        got = signals.signal(foot, "prob", "probability")
        np.testing.assert_array_equal(got, _f32(prob.probability[:, i]))
        for term, arr in prob.terms.items():
            np.testing.assert_array_equal(signals.signal(foot, "prob", term), _f32(arr[:, i]))
        assert prob.transition_from_contact is not None
        assert prob.transition_from_air is not None
        np.testing.assert_array_equal(
            signals.signal(foot, "prob", "from_contact"), _f32(prob.transition_from_contact[:, i])
        )
        np.testing.assert_array_equal(
            signals.signal(foot, "prob", "from_air"), _f32(prob.transition_from_air[:, i])
        )
        assert prob.force is not None and gm.force is not None
        for j, axis in enumerate("xyz"):
            np.testing.assert_array_equal(
                signals.signal(foot, "prob", f"force_{axis}"), _f32(prob.force[:, i, j])
            )
            np.testing.assert_array_equal(
                signals.signal(foot, "gm", f"force_{axis}"), _f32(gm.force[:, i, j])
            )
            np.testing.assert_array_equal(
                signals.signal(foot, "measured", f"force_{axis}"), _f32(case.forces.force[:, i, j])
            )
        np.testing.assert_array_equal(signals.signal(foot, "gm", "contact"), _f32(gm.contact[:, i]))
        np.testing.assert_array_equal(
            signals.signal(foot, "truth", "contact"), _f32(case.labels.contact[:, i])
        )


def _blueprint_lines(path: Path) -> dict[str, dict[str, Any]]:
    """Selector -> the SeriesLines style and source of each visualizer in the blueprint."""
    reader = RrdReader(path)
    styles: dict[str, dict[str, Any]] = {}
    maps: dict[str, dict[str, Any]] = {}
    for chunk in reader.stream(store=reader.blueprints()[0]):
        if "/visualizers/" not in chunk.entity_path:
            continue
        row = {k: v[0] for k, v in chunk.to_record_batch().to_pydict().items()}
        key = chunk.entity_path
        if "VisualizerInstruction:component_map" in row:
            maps[key] = row["VisualizerInstruction:component_map"][0]
        if "SeriesLines:names" in row:
            styles[key] = row
    out: dict[str, dict[str, Any]] = {}
    for key, mapping in maps.items():
        assert mapping["source_component"] == SIGNALS_COMPONENT
        out.setdefault(mapping["selector"], {}).update(styles[key])
    return out


def test_the_blueprint_plots_every_series_with_its_legend_name(case: Case, tmp_path: Path) -> None:
    lines = _blueprint_lines(_write(tmp_path, case))
    signals = read_rrd(tmp_path / "out.rrd")[signals_path()]
    stored = {
        signal_selector(foot, source, signal)
        for foot, by in signals.fields().items()
        for source, names in by.items()
        for signal in names
    }
    assert set(lines) == stored  # each stored series is drawn, and only those
    names = {sel: style["SeriesLines:names"][0] for sel, style in lines.items()}
    assert names[signal_selector("RH_FOOT", "prob", "probability")] == "P(contact) prob"
    assert names[signal_selector("LF_FOOT", "measured", "force_z")] == "measured Fz"
    assert names[signal_selector("LF_FOOT", "truth", "contact")] == "truth (forces)"
    # the binary flag and the transitions start hidden (listed in the legend, one click away)
    visible = {
        signal: lines[signal_selector("RH_FOOT", "prob", signal)]["SeriesLines:visible_series"]
        for signal in ("probability", "contact", "from_air", "dynamics")
    }
    assert visible == {
        "probability": [True], "contact": [False], "from_air": [False], "dynamics": [True]
    }


def test_an_estimate_on_its_own_clock_gets_its_own_entity(case: Case, tmp_path: Path) -> None:
    prob, gm = case.estimates
    half = ContactEstimate(
        name="gm-half", feet=gm.feet, t=gm.t[::2], probability=gm.probability[::2],
        contact=gm.contact[::2],
    )
    path = tmp_path / "clocks.rrd"
    write_rrd(path, robot=case.robot, state=case.state, estimates=[prob, half])
    written = read_rrd(path)
    own = written[signals_path("gm-half")]
    assert own.rows == STEPS // 2
    np.testing.assert_array_equal(own.times, clock_ns(gm.t[::2]))
    assert signals_path("gm-half") == "/feet/signals/gm_half"
    np.testing.assert_array_equal(
        own.signal("LF_FOOT", "gm-half", "contact"), _f32(gm.contact[::2, 0])
    )
    assert set(written[signals_path()].fields()["LF_FOOT"]) == {"prob"}
    assert signal_selector("LF_FOOT", "gm-half", "contact") in _blueprint_lines(path)


def test_two_sources_with_the_same_field_are_refused(case: Case, tmp_path: Path) -> None:
    gm = case.estimates[1]
    clash = ContactEstimate(
        name="truth", feet=gm.feet, t=gm.t, probability=gm.probability, contact=gm.contact
    )
    with pytest.raises(DataError, match="both called 'truth'"):
        write_rrd(tmp_path / "x.rrd", robot=case.robot, state=case.state, estimates=[clash],
                  labels=case.labels)
    assert list(tmp_path.iterdir()) == []


def test_events_are_the_edges_of_truth_and_estimates(
    case: Case, written: dict[str, Entity]
) -> None:
    sources = [("truth", case.labels.contact), *((e.name, e.contact) for e in case.estimates)]
    n_events = 0
    for source, contact in sources:
        for ev in events(contact, case.state.t, case.robot.feet):
            for kind, times, value in (
                ("touch_down", ev.touchdown_t, 1.0),
                ("take_off", ev.takeoff_t, 0.0),
            ):
                entity = written[event_path(ev.foot, source, kind)]
                np.testing.assert_array_equal(entity.times, clock_ns(times))
                np.testing.assert_array_equal(entity.scalars(), np.full(times.size, value))
                n_events += times.size
            text = written[f"/events/{source}/{ev.foot}"]
            assert text.rows == ev.touchdown_t.size + ev.takeoff_t.size
            first = [s for s in text.columns["TextLog:text"][:1]]
            assert first and first[0][0].startswith(ev.foot)
    assert n_events > 40  # 2 Hz for 1 s on 4 feet, 3 sources: the test has events to check


def test_recording_has_a_default_blueprint(case: Case, tmp_path: Path) -> None:
    path = _write(tmp_path, case)
    reader = RrdReader(path)
    assert len(reader.recordings()) == 1
    assert len(reader.blueprints()) == 1
    # the footer is written: the lazy store (which needs the manifest) opens
    assert reader.store() is not None


# ------------------------------------------------------------------ the robot in 3D


def _pose(frame: str, k: int, tf: dict[str, Any], joints: dict[str, Any]) -> pin.SE3:
    """World-from-`frame` by composing the recorded transforms at step k."""
    if frame == "tf#/":
        return pin.SE3.Identity()
    parent, tr, qu = joints[frame][k] if frame in joints else tf[frame]
    rot = pin.Quaternion(qu[3], qu[0], qu[1], qu[2]).toRotationMatrix()
    return _pose(parent, k, tf, joints) * pin.SE3(rot, np.asarray(tr, dtype=np.float64))


def _transforms(written: Mapping[str, Entity]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Static frames (child -> parent, translation, quaternion) and, per temporal frame, its
    rows: the moving part per row, the fixed part from the entity's static components."""
    static: dict[str, Any] = {}
    temporal: dict[str, Any] = {}
    for entity in written.values():
        fixed = entity.static
        if "Transform3D:child_frame" in fixed:
            for i, child in enumerate(fixed["Transform3D:child_frame"]):
                tr = fixed.get("Transform3D:translation", [None] * (i + 1))[i] or [[0.0] * 3]
                qu = fixed.get("Transform3D:quaternion", [None] * (i + 1))[i] or [[0, 0, 0, 1.0]]
                static[child[0]] = (fixed["Transform3D:parent_frame"][i][0], tr[0], qu[0])
        cols = entity.columns
        if "Transform3D:child_frame" not in cols:
            continue
        for i, child in enumerate(cols["Transform3D:child_frame"]):
            tr = cols.get("Transform3D:translation", [None] * (i + 1))[i] or fixed.get(
                "Transform3D:translation", [[[0.0] * 3]]
            )[0]
            qu = cols.get("Transform3D:quaternion", [None] * (i + 1))[i] or fixed.get(
                "Transform3D:quaternion", [[[0, 0, 0, 1.0]]]
            )[0]
            row = (cols["Transform3D:parent_frame"][i][0], tr[0], qu[0])
            temporal.setdefault(child[0], []).append(row)
    return static, temporal


def _check_feet_match_pinocchio(
    robot: RobotModel, state: RobotState, written: Mapping[str, Entity], rows: list[int]
) -> None:
    """The feet composed from the recorded transforms at display rows `rows` are pinocchio's
    forward kinematics at those rows' steps."""
    static, temporal = _transforms(written)
    shown = display_steps(state.t, np.isfinite(state.q).all(axis=1))
    data = robot.model.createData()
    for r in rows:
        pin.forwardKinematics(robot.model, data, state.q[shown[r]])
        for leg in robot.legs:
            expected = pin.updateFramePlacement(robot.model, data, leg.frame_id).translation
            got = _pose(leg.foot, r, static, temporal).translation
            np.testing.assert_allclose(got, expected, atol=2e-6)  # float32 transforms


def test_recorded_transforms_put_the_feet_where_pinocchio_does(
    case: Case, written: dict[str, Entity]
) -> None:
    _check_feet_match_pinocchio(case.robot, case.state, written, [0, 17, 49])


def test_moving_joints_send_only_their_motion_per_step(written: dict[str, Entity]) -> None:
    knee = written["/robot/joints/LF_KFE"]  # revolute: the translation is static
    assert "Transform3D:quaternion" in knee.columns
    assert "Transform3D:translation" not in knee.columns
    assert "Transform3D:translation" in knee.static


def test_foot_trails_are_forward_kinematics_coloured_by_probability(
    case: Case, written: dict[str, Entity]
) -> None:
    shown = display_steps(case.state.t, np.ones(STEPS, dtype=np.bool_))
    pos = foot_positions(case.robot, case.state.q)[shown]
    prob = case.estimates[0]
    for i, foot in enumerate(case.robot.feet):
        trail = written[f"/world/feet/{foot}"]
        got = np.array([row[0] for row in trail.columns["Points3D:positions"]])
        np.testing.assert_allclose(got, pos[:, i], atol=1e-6)
        colors = np.array([row[0] for row in trail.columns["Points3D:colors"]], dtype=np.uint32)
        rgb = probability_colors(prob.probability[shown, i]).astype(np.uint32)
        packed = (rgb[:, 0] << 24) | (rgb[:, 1] << 16) | (rgb[:, 2] << 8) | 0xFF
        np.testing.assert_array_equal(colors, packed)


def test_rail_leg_rail_joint_is_animated_and_base_is_static(tmp_path: Path) -> None:
    robot = load_robot(RobotSpec(preset="rail_leg"))
    steps = 50
    t = np.arange(steps) / RATE
    q = np.zeros((steps, robot.nq))
    names = list(robot.model.names)
    for name, value in (
        ("rail", 0.4 + 0.05 * np.sin(20 * t)),
        ("hip", 0.5 * np.sin(10 * t)),
        ("knee", -1.0 + 0.2 * t),
    ):
        q[:, robot.model.joints[names.index(name)].idx_q] = value
    state = RobotState(
        t=t,
        q=q,
        v=np.zeros((steps, robot.nv)),
        a=np.zeros((steps, robot.nv)),
        tau=None,
        valid=np.ones(steps, dtype=np.bool_),
        info=INFO,
    )
    path = tmp_path / "rail.rrd"
    summary = write_rrd(path, robot=robot, state=state)
    written = read_rrd(path)
    shown = display_steps(t, np.ones(steps, dtype=np.bool_))
    assert summary.robot_3d
    assert written["/robot/joints/rail"].rows == shown.size
    assert "Transform3D:translation" in written["/robot/joints/rail"].columns  # prismatic
    assert written["/robot/base_pose"].rows == 0  # static identity: world is the URDF root
    _check_feet_match_pinocchio(robot, state, written, [0, 3, shown.size - 1])
    trail = written["/world/feet/foot"].columns["Points3D:positions"]
    np.testing.assert_allclose(
        np.array([row[0] for row in trail]), foot_positions(robot, q)[shown, 0], atol=1e-6
    )
    # no estimate and no labels: the trail is grey
    colors = written["/world/feet/foot"].columns["Points3D:colors"]
    assert {row[0] for row in colors} == {(128 << 24) | (128 << 16) | (128 << 8) | 0xFF}


def test_joint_transform_matches_rerun_urdf_joint_model() -> None:
    tree = rr.urdf.UrdfTree.from_file_path(load_robot(RobotSpec(preset="rail_leg")).urdf_path)
    values = np.array([-0.7, 0.0, 0.3, 1.2])
    checked = 0
    for joint in tree.joints():
        if joint.joint_type not in ("revolute", "prismatic", "continuous"):
            continue
        tr, qu = joint_transform(
            joint.origin_xyz, joint.origin_rpy, joint.axis, joint.joint_type, values
        )
        for k, value in enumerate(values):
            ref = joint.compute_transform(float(value), clamp=False)
            ref_tr = np.array(ref.translation.as_arrow_array().to_pylist()[0])
            ref_q = np.array(ref.quaternion.as_arrow_array().to_pylist()[0])
            np.testing.assert_allclose(tr[k], ref_tr, atol=1e-6)
            # q and -q are the same rotation
            assert min(np.abs(qu[k] - ref_q).max(), np.abs(qu[k] + ref_q).max()) < 1e-6
            checked += 1
    assert checked == 3 * values.size  # rail, hip, knee


def test_nan_rows_of_q_are_left_out_of_the_3d_scene(case: Case, tmp_path: Path) -> None:
    q = case.state.q.copy()
    q[10:20, 7] = np.nan
    state = RobotState(
        t=case.state.t,
        q=q,
        v=case.state.v,
        a=case.state.a,
        tau=None,
        valid=case.state.valid,
        info=INFO,
    )
    path = tmp_path / "nan.rrd"
    write_rrd(path, robot=case.robot, state=state, estimates=case.estimates[:1])
    written = read_rrd(path)
    ok = np.ones(STEPS, dtype=np.bool_)
    ok[10:20] = False
    shown = display_steps(state.t, ok)
    assert not np.isin(shown, np.arange(10, 20)).any()
    np.testing.assert_array_equal(written["/robot/base_pose"].times, clock_ns(state.t[shown]))
    assert written["/world/feet/LF_FOOT"].rows == shown.size
    assert written[signals_path()].rows == STEPS


# ------------------------------------------------------------------ helpers with known answers


def test_probability_colors_known_values() -> None:
    rgb = probability_colors(np.array([0.0, 1.0, np.nan, 0.5, 2.0]))
    np.testing.assert_array_equal(rgb[0], [70, 130, 255])
    np.testing.assert_array_equal(rgb[1], [255, 80, 20])
    np.testing.assert_array_equal(rgb[2], [128, 128, 128])
    np.testing.assert_array_equal(rgb[3], [162, 105, 138])  # halfway, rounded
    np.testing.assert_array_equal(rgb[4], rgb[1])  # clipped


def test_time_column_duration_or_timestamp() -> None:
    sim = time_column(np.array([0.0, 0.0025, 1.5]))
    assert str(sim.as_arrow_array().type) == "duration[ns]"
    assert sim.as_arrow_array().to_numpy().astype(np.int64).tolist() == [
        0,
        2_500_000,
        1_500_000_000,
    ]
    wall = time_column(np.array([1.7e9, 1.7e9 + 0.0025]))
    assert str(wall.as_arrow_array().type) == "timestamp[ns]"
    ns = wall.as_arrow_array().to_numpy().astype(np.int64)
    assert ns[0] == 1_700_000_000_000_000_000
    # near 1.7e9 float64 steps are 2**-22 s: 1.7e9 + 0.0025 is stored as 1.7e9 + 10486 * 2**-22
    assert ns[1] == 1_700_000_000_000_000_000 + round(10486 * 2**-22 * 1e9)
    assert ns[1] == 1_700_000_000_002_500_057


def test_unix_clock_gives_a_timestamp_timeline(tmp_path: Path) -> None:
    case = _anymal_case(steps=20, t0=1.7e9)
    written = read_rrd(_write(tmp_path, case))
    got = written[signals_path()].times
    np.testing.assert_array_equal(got, clock_ns(case.state.t))
    steps = np.diff(got)
    assert steps.min() >= 2_500_000 - 240 and steps.max() <= 2_500_000 + 240


# ------------------------------------------------------------------ errors, atomic output


def test_rejects_a_path_that_is_not_rrd(case: Case, tmp_path: Path) -> None:
    with pytest.raises(UsageError, match=r"\.rrd"):
        _write(tmp_path, case, name="out.txt")


def test_rejects_a_missing_folder(case: Case, tmp_path: Path) -> None:
    with pytest.raises(UsageError, match="does not exist"):
        _write(tmp_path, case, name="missing/out.rrd")


def test_rejects_estimates_of_the_wrong_length(case: Case, tmp_path: Path) -> None:
    prob = case.estimates[0]
    bad = ContactEstimate(
        name="prob",
        feet=prob.feet,
        t=prob.t,
        probability=prob.probability,
        contact=prob.contact[:-1],
    )
    with pytest.raises(DataError, match="'prob' contact has 399 samples"):
        write_rrd(tmp_path / "bad.rrd", robot=case.robot, state=case.state, estimates=[bad])
    assert list(tmp_path.iterdir()) == []


def test_rejects_forces_off_the_state_clock(case: Case, tmp_path: Path) -> None:
    forces = FootForces(feet=case.forces.feet, force=case.forces.force[:-2])
    with pytest.raises(DataError, match="measured foot forces"):
        write_rrd(tmp_path / "bad.rrd", robot=case.robot, state=case.state, foot_forces=forces)


def test_failure_midway_leaves_no_file(
    case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    old = _write(tmp_path, case, name="keep.rrd")
    before = old.read_bytes()

    def boom(*_: object, **__: object) -> None:
        raise DataError("boom")

    monkeypatch.setattr(rrd, "_write_signals", boom)
    with pytest.raises(DataError, match="boom"):
        _write(tmp_path, case, name="keep.rrd")
    assert old.read_bytes() == before  # the previous recording is untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.rrd"]


def test_given_foot_positions_are_used_instead_of_kinematics(case: Case, tmp_path: Path) -> None:
    given = foot_positions(case.robot, case.state.q) + np.array([0.0, 0.0, 1.0])
    path = tmp_path / "given.rrd"
    write_rrd(path, robot=case.robot, state=case.state, foot_world=given)
    trail = read_rrd(path)["/world/feet/RH_FOOT"]
    got = np.array([row[0] for row in trail.columns["Points3D:positions"]])
    shown = display_steps(case.state.t, np.ones(STEPS, dtype=np.bool_))
    np.testing.assert_allclose(got, given[shown, 3], atol=1e-6)
    with pytest.raises(DataError, match=r"foot_world has shape \(400, 3, 3\)"):
        write_rrd(tmp_path / "bad.rrd", robot=case.robot, state=case.state, foot_world=given[:, :3])


def test_unknown_labels_are_gaps_in_the_truth_series(case: Case, tmp_path: Path) -> None:
    valid = np.ones_like(case.labels.contact)
    valid[50:60, 1] = False
    labels = ContactLabels(
        feet=case.labels.feet,
        t=case.labels.t,
        contact=case.labels.contact,
        source="forces",
        valid=valid,
    )
    path = tmp_path / "gaps.rrd"
    write_rrd(path, robot=case.robot, state=case.state, labels=labels)
    signals = read_rrd(path)[signals_path()]
    got = signals.signal("RF_FOOT", "truth", "contact")
    assert np.isnan(got[50:60]).all()
    np.testing.assert_array_equal(got[:50], _f32(case.labels.contact[:50, 1]))
    assert np.isfinite(signals.signal("LF_FOOT", "truth", "contact")).all()


def test_a_contact_frame_that_is_not_a_link_falls_back_to_pinocchio(tmp_path: Path) -> None:
    robot = load_robot(RobotSpec(preset="anymal_b", feet=("LF_KFE", "RH_FOOT")))
    base = _anymal_case(steps=40)
    state = base.state
    path = tmp_path / "joint_frame.rrd"
    write_rrd(path, robot=robot, state=state)
    written = read_rrd(path)
    shown = display_steps(state.t, np.ones(state.steps, dtype=np.bool_))
    expected = foot_positions(robot, state.q)[shown]
    for i, foot in enumerate(robot.feet):
        rows = written[f"/world/feet/{foot}"].columns["Points3D:positions"]
        np.testing.assert_allclose(np.array([r[0] for r in rows]), expected[:, i], atol=1e-6)
    # the knee joint frame is not the shank link's foot: the two trails differ
    assert np.abs(expected[:, 0] - foot_positions(base.robot, state.q)[shown, 0]).max() > 0.1


def test_package_meshes_are_resolved(written: dict[str, Entity]) -> None:
    # anymal_b's meshes are package://example-robot-data/... paths
    base = written["/robot/anymal/visual_geometries/base/visual_0"].static
    assert base["Asset3D:media_type"] == [["model/vnd.collada+xml"]]
    assert len(base["Asset3D:blob"][0][0]) > 1_000_000
    assert "/robot/anymal/collision_geometries/sphere/LF_FOOT/collision_0" in written


def test_package_paths_are_set_only_during_the_import(
    case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("ROS_PACKAGE_PATH", "/somewhere")
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    path = tmp_path / "env.rrd"
    write_rrd(path, robot=case.robot, state=case.state)
    assert os.environ["ROS_PACKAGE_PATH"] == "/somewhere"
    assert "AMENT_PREFIX_PATH" not in os.environ
    base = read_rrd(path)["/robot/anymal/visual_geometries/base/visual_0"].static
    assert "Asset3D:blob" in base  # resolved although the user's path has no such package


def test_a_clock_crossing_the_unix_threshold_keeps_one_timeline_type(tmp_path: Path) -> None:
    case = _anymal_case(steps=STEPS, t0=1e8 - 0.5)  # events after 1e8 s, the state before
    path = _write(tmp_path, case)
    for chunk in RrdReader(path).stream():
        if not chunk.is_static and TIMELINE in chunk.timeline_names:
            kind = str(chunk.to_record_batch().schema.field(TIMELINE).type)
            assert kind == "duration[ns]", chunk.entity_path
    assert str(time_column(np.array([2e8]), unix=False).as_arrow_array().type) == "duration[ns]"


def test_a_urdf_rerun_cannot_read_still_gives_the_series(
    case: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    def unreadable(*_: object, **__: object) -> None:
        raise ValueError("Failed to parse URDF: boom\nmore lines")

    monkeypatch.setattr(rr.urdf.UrdfTree, "from_file_path", staticmethod(unreadable))
    # the CLI's logging set-up (run by other tests) stops propagation to caplog's root handler
    monkeypatch.setattr(logging.getLogger("contactlog"), "propagate", True)
    path = tmp_path / "no3d.rrd"
    with caplog.at_level("WARNING", logger="contactlog"):
        summary = write_rrd(path, robot=case.robot, state=case.state, estimates=case.estimates)
    assert not summary.robot_3d
    assert "Rerun cannot read this URDF (Failed to parse URDF: boom)" in caplog.text
    written = read_rrd(path)
    assert not any(entity.startswith("/robot/") for entity in written)
    # the trails fall back to pinocchio's forward kinematics
    shown = display_steps(case.state.t, np.ones(STEPS, dtype=np.bool_))
    rows = written["/world/feet/LF_FOOT"].columns["Points3D:positions"]
    np.testing.assert_allclose(
        np.array([r[0] for r in rows]), foot_positions(case.robot, case.state.q)[shown, 0],
        atol=1e-6,
    )
    assert written[signals_path()].rows == STEPS


# ------------------------------------------------------------------ docs/rerun.md stays true

DOCS = Path(__file__).resolve().parents[2] / "docs" / "rerun.md"


def _doc_rows(prefix: str) -> list[tuple[str, str, str]]:
    """(first, second, last) cells of the docs' table rows whose first cell starts `prefix`."""
    text = DOCS.read_text(encoding="utf-8")
    section = text[text.index("## What the recording holds") : text.index("### The robot in 3D")]
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells and cells[0].startswith(f"`{prefix}"):
            rows.append((cells[0].strip("`"), cells[1], cells[-1]))
    return rows


def _pattern(documented: str) -> re.Pattern[str]:
    """A documented path with <placeholders> (and a trailing /...) as a regular expression."""
    parts = re.split(r"(<[^>]+>|/\.\.\.)", documented)
    regex = "".join(
        "[^/.]+" if p.startswith("<") else "(/.*)?" if p == "/..." else re.escape(p)
        for p in parts
    )
    return re.compile(f"^{regex}$")


def test_every_documented_entity_and_field_is_in_the_recording(
    case: Case, written: dict[str, Entity]
) -> None:
    entities = _doc_rows("/")
    fields = _doc_rows(".")
    assert len(entities) >= 8 and len(fields) >= 8  # the tables were found
    shown = display_steps(case.state.t, np.ones(STEPS, dtype=np.bool_)).size
    for documented, _, rows in entities:
        matches = [e for e in written if _pattern(documented).match(e)]
        assert matches, f"docs/rerun.md promises {documented}, the recording has none"
        for entity in matches:
            if rows.startswith("T"):
                assert written[entity].rows == STEPS, entity
            elif rows.startswith("50 Hz") and written[entity].rows:
                assert written[entity].rows == shown, entity
    stored = [
        f".{foot}.{source}.{signal}"
        for foot, by in written[signals_path()].fields().items()
        for source, names in by.items()
        for signal in names
    ]
    for documented, what, _ in fields:
        # "(and `force_y`, `force_z`)": the siblings the row names too
        siblings = re.findall(r"`(\w+)`", what.split("(and")[-1]) if "(and" in what else []
        for name in [documented, *(documented.rsplit(".", 1)[0] + f".{s}" for s in siblings)]:
            assert any(_pattern(name).match(f) for f in stored), f"no field {name}"


def test_the_recording_holds_nothing_the_docs_do_not_describe(written: dict[str, Entity]) -> None:
    entities = [_pattern(d) for d, _, _ in _doc_rows("/")]
    rerun_own = {"/", "/__properties", "/tf_static"}
    for entity in set(written) - rerun_own:
        assert any(p.match(entity) for p in entities), f"{entity} is not in docs/rerun.md"
    fields = [d for d, what, _ in _doc_rows(".")]
    fields += [
        d.rsplit(".", 1)[0] + f".{s}"
        for d, what, _ in _doc_rows(".")
        if "(and" in what
        for s in re.findall(r"`(\w+)`", what.split("(and")[-1])
    ]
    for foot, by in written[signals_path()].fields().items():
        for source, names in by.items():
            for signal in names:
                field = f".{foot}.{source}.{signal}"
                assert any(_pattern(d).match(field) for d in fields), f"{field} undocumented"
