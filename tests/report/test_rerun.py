"""The .rrd writer, checked by reading the file back with Rerun's own reader."""

from __future__ import annotations

import logging
import os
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
    TIMELINE,
    clock_ns,
    event_path,
    foot_positions,
    joint_transform,
    probability_colors,
    series_path,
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


def test_entity_paths_and_sample_counts(case: Case, written: dict[str, Entity]) -> None:
    for foot in case.robot.feet:
        full_rate = [
            series_path(foot, "prob", s)
            for s in (
                "probability",
                "contact",
                "terms/dynamics",
                "terms/differential",
                "terms/kinematics",
                "transition/from_contact",
                "transition/from_air",
                "force",
            )
        ] + [
            series_path(foot, "gm", "probability"),
            series_path(foot, "gm", "contact"),
            series_path(foot, "gm", "force"),
            series_path(foot, "truth", "contact"),
            series_path(foot, "measured", "force"),
            f"/world/feet/{foot}",
        ]
        for entity in full_rate:
            assert written[entity].rows == STEPS, entity
        # the GM estimate has no terms and no transitions
        assert series_path(foot, "gm", "terms/dynamics") not in written
    joints = [f"/robot/joints/{name}" for name in case.robot.joint_names]
    for entity in [*joints, "/robot/base_pose"]:
        assert written[entity].rows == STEPS, entity


def test_time_is_the_log_clock(case: Case, written: dict[str, Entity]) -> None:
    expected = clock_ns(case.state.t)
    np.testing.assert_array_equal(expected[:3], [0, 2_500_000, 5_000_000])
    np.testing.assert_array_equal(
        written[series_path("LF_FOOT", "prob", "probability")].times, expected
    )
    np.testing.assert_array_equal(written["/robot/base_pose"].times, expected)


def test_series_values_match_the_estimates(case: Case, written: dict[str, Entity]) -> None:
    prob, gm = case.estimates
    for i, foot in enumerate(case.robot.feet):
        got = written[series_path(foot, "prob", "probability")].scalars()
        np.testing.assert_array_equal(got, prob.probability[:, i])
        for term, arr in prob.terms.items():
            np.testing.assert_array_equal(
                written[series_path(foot, "prob", f"terms/{term}")].scalars(), arr[:, i]
            )
        assert prob.transition_from_contact is not None
        assert prob.transition_from_air is not None
        np.testing.assert_array_equal(
            written[series_path(foot, "prob", "transition/from_contact")].scalars(),
            prob.transition_from_contact[:, i],
        )
        np.testing.assert_array_equal(
            written[series_path(foot, "prob", "transition/from_air")].scalars(),
            prob.transition_from_air[:, i],
        )
        assert prob.force is not None and gm.force is not None
        np.testing.assert_array_equal(
            written[series_path(foot, "prob", "force")].scalars(), prob.force[:, i, :]
        )
        np.testing.assert_array_equal(
            written[series_path(foot, "gm", "force")].scalars(), gm.force[:, i, :]
        )
        np.testing.assert_array_equal(
            written[series_path(foot, "gm", "contact")].scalars(),
            gm.contact[:, i].astype(np.float64),
        )
        np.testing.assert_array_equal(
            written[series_path(foot, "truth", "contact")].scalars(),
            case.labels.contact[:, i].astype(np.float64),
        )
        np.testing.assert_array_equal(
            written[series_path(foot, "measured", "force")].scalars(), case.forces.force[:, i, :]
        )


def test_series_have_legend_names(written: dict[str, Entity]) -> None:
    style = written[series_path("LF_FOOT", "measured", "force")].static
    assert style["SeriesLines:names"] == [["measured Fx", "measured Fy", "measured Fz"]]
    assert written[series_path("RH_FOOT", "prob", "probability")].static["SeriesLines:names"] == [
        ["P(contact) prob"]
    ]
    # the binary flag and the transitions start hidden (listed in the legend, one click away)
    visible = {
        signal: written[series_path("RH_FOOT", "prob", signal)].static["SeriesLines:visible_series"]
        for signal in ("probability", "contact", "transition/from_air", "terms/dynamics")
    }
    assert visible == {
        "probability": [[True]],
        "contact": [[False]],
        "transition/from_air": [[False]],
        "terms/dynamics": [[True]],
    }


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
    static: dict[str, Any] = {}
    temporal: dict[str, Any] = {}
    for entity in written.values():
        for cols, target in ((entity.static, static), (entity.columns, temporal)):
            if "Transform3D:child_frame" not in cols:
                continue
            for i, child in enumerate(cols["Transform3D:child_frame"]):
                tr = cols.get("Transform3D:translation", [None] * (i + 1))[i] or [[0.0] * 3]
                qu = cols.get("Transform3D:quaternion", [None] * (i + 1))[i] or [[0, 0, 0, 1.0]]
                row = (cols["Transform3D:parent_frame"][i][0], tr[0], qu[0])
                if target is static:
                    static[child[0]] = row
                else:
                    temporal.setdefault(child[0], []).append(row)
    return static, temporal


def _check_feet_match_pinocchio(
    robot: RobotModel, state: RobotState, written: Mapping[str, Entity], steps: list[int]
) -> None:
    static, temporal = _transforms(written)
    data = robot.model.createData()
    for k in steps:
        pin.forwardKinematics(robot.model, data, state.q[k])
        for leg in robot.legs:
            expected = pin.updateFramePlacement(robot.model, data, leg.frame_id).translation
            got = _pose(leg.foot, k, static, temporal).translation
            np.testing.assert_allclose(got, expected, atol=2e-6)  # float32 transforms


def test_recorded_transforms_put_the_feet_where_pinocchio_does(
    case: Case, written: dict[str, Entity]
) -> None:
    _check_feet_match_pinocchio(case.robot, case.state, written, [0, 137, STEPS - 1])


def test_foot_trails_are_forward_kinematics_coloured_by_probability(
    case: Case, written: dict[str, Entity]
) -> None:
    pos = foot_positions(case.robot, case.state.q)
    prob = case.estimates[0]
    for i, foot in enumerate(case.robot.feet):
        trail = written[f"/world/feet/{foot}"]
        got = np.array([row[0] for row in trail.columns["Points3D:positions"]])
        np.testing.assert_allclose(got, pos[:, i], atol=1e-6)
        colors = np.array([row[0] for row in trail.columns["Points3D:colors"]], dtype=np.uint32)
        rgb = probability_colors(prob.probability[:, i]).astype(np.uint32)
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
    assert summary.robot_3d
    assert written["/robot/joints/rail"].rows == steps
    assert written["/robot/base_pose"].rows == 0  # static identity: world is the URDF root
    _check_feet_match_pinocchio(robot, state, written, [0, 25, steps - 1])
    trail = written["/world/feet/foot"].columns["Points3D:positions"]
    np.testing.assert_allclose(
        np.array([row[0] for row in trail]), foot_positions(robot, q)[:, 0], atol=1e-6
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
    assert written["/robot/base_pose"].rows == STEPS - 10
    assert written["/world/feet/LF_FOOT"].rows == STEPS - 10
    assert written[series_path("LF_FOOT", "prob", "probability")].rows == STEPS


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
    got = written[series_path("LF_FOOT", "prob", "probability")].times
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

    monkeypatch.setattr(rrd, "_write_forces", boom)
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
    np.testing.assert_allclose(got, given[:, 3], atol=1e-6)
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
    got = read_rrd(path)[series_path("RF_FOOT", "truth", "contact")].scalars()
    assert np.isnan(got[50:60]).all()
    np.testing.assert_array_equal(got[:50], case.labels.contact[:50, 1].astype(np.float64))
    assert np.isfinite(read_rrd(path)[series_path("LF_FOOT", "truth", "contact")].scalars()).all()


def test_a_contact_frame_that_is_not_a_link_falls_back_to_pinocchio(tmp_path: Path) -> None:
    robot = load_robot(RobotSpec(preset="anymal_b", feet=("LF_KFE", "RH_FOOT")))
    base = _anymal_case(steps=40)
    state = base.state
    path = tmp_path / "joint_frame.rrd"
    write_rrd(path, robot=robot, state=state)
    written = read_rrd(path)
    expected = foot_positions(robot, state.q)
    for i, foot in enumerate(robot.feet):
        rows = written[f"/world/feet/{foot}"].columns["Points3D:positions"]
        np.testing.assert_allclose(np.array([r[0] for r in rows]), expected[:, i], atol=1e-6)
    # the knee joint frame is not the shank link's foot: the two trails differ
    assert np.abs(expected[:, 0] - foot_positions(base.robot, state.q)[:, 0]).max() > 0.1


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
    rows = written["/world/feet/LF_FOOT"].columns["Points3D:positions"]
    np.testing.assert_allclose(
        np.array([r[0] for r in rows]), foot_positions(case.robot, case.state.q)[:, 0], atol=1e-6
    )
    assert written[series_path("LF_FOOT", "prob", "probability")].rows == STEPS
