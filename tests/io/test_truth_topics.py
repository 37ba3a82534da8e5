"""Ground-truth topics as labs record them: switches, hand labels, mocap (PoseStamped,
TransformStamped, PointStamped, tf), exact forces, one-axis forces; tf chains composed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from contactlog.config import parse_config
from contactlog.errors import ConfigError, DataError
from contactlog.groundtruth import GroundTruthParams, LabelScales, ground_truth
from contactlog.io import read_recording
from contactlog.reconstruct.quat import quat_mul, rotate
from contactlog.testing import (
    Message,
    make_typestore,
    synthetic_config,
    synthetic_messages,
    synthetic_signals,
    write_log,
)

SIG = synthetic_signals(0.5, 400.0)
CONTACT = SIG.force[:, :, 2] > 0
LEGS = [f[:2] for f in SIG.feet]
RECEIVE_NS = 100_000  # the fixtures' log time = header stamp + 0.1 ms
STATIC_Q = np.array([0.0, 0.0, np.sin(0.25), np.cos(0.25)])


def _header(ts: Any, ns: int, frame: str = "world") -> Any:
    T = ts.types
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
        frame_id=frame,
    )


def _v3(ts: Any, x: np.ndarray) -> Any:
    return ts.types["geometry_msgs/msg/Vector3"](x=float(x[0]), y=float(x[1]), z=float(x[2]))


def _quat(ts: Any, q: np.ndarray) -> Any:
    return ts.types["geometry_msgs/msg/Quaternion"](
        x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])
    )


def _transform(
    ts: Any, ns: int, parent: str, child: str, *, p: np.ndarray, q: np.ndarray
) -> Any:
    T = ts.types
    return T["geometry_msgs/msg/TransformStamped"](
        header=_header(ts, ns, parent),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](translation=_v3(ts, p), rotation=_quat(ts, q)),
    )


def _foot_z(f: int) -> np.ndarray:
    return np.where(CONTACT[:, f], 0.02, 0.09)


def _messages(ts: Any) -> list[Message]:
    """The synthetic layout plus every ground-truth topic, for all four feet."""
    T = ts.types
    out = list(synthetic_messages(SIG, ts))
    ident = np.array([0.0, 0.0, 0.0, 1.0])
    for i, t in enumerate(SIG.t):
        ns = round(t * 1e9)
        log = ns + RECEIVE_NS
        for f, leg in enumerate(LEGS):
            flag = bool(CONTACT[i, f])
            out.append(Message(f"/foot_contact/{leg}", "std_msgs/msg/Bool", log,
                               T["std_msgs/msg/Bool"](data=flag)))
            out.append(Message(f"/labels/{leg}", "std_msgs/msg/UInt8", log,
                               T["std_msgs/msg/UInt8"](data=int(flag))))
            out.append(Message(f"/fz/{leg}", "std_msgs/msg/Float64", log,
                               T["std_msgs/msg/Float64"](data=float(SIG.force[i, f, 2]))))
            out.append(Message(
                f"/ground_truth/foot_force/{leg}", "geometry_msgs/msg/WrenchStamped", log,
                T["geometry_msgs/msg/WrenchStamped"](
                    header=_header(ts, ns),
                    wrench=T["geometry_msgs/msg/Wrench"](
                        force=_v3(ts, SIG.force[i, f]), torque=_v3(ts, np.zeros(3))
                    ),
                ),
            ))
        pos = np.array([0.3, 0.2, _foot_z(0)[i]])
        if not 80 <= i < 100:  # a mocap dropout of 50 ms
            out.append(Message("/mocap/LF", "geometry_msgs/msg/PoseStamped", log,
                               T["geometry_msgs/msg/PoseStamped"](
                                   header=_header(ts, ns),
                                   pose=T["geometry_msgs/msg/Pose"](
                                       position=T["geometry_msgs/msg/Point"](
                                           x=pos[0], y=pos[1], z=pos[2]),
                                       orientation=_quat(ts, ident)))))
        out.append(Message("/mocap/RF", "geometry_msgs/msg/TransformStamped", log,
                           _transform(ts, ns, "world", "rf_marker",
                                      p=np.array([0.3, -0.2, _foot_z(1)[i]]), q=ident)))
        out.append(Message("/mocap/LH", "geometry_msgs/msg/PointStamped", log,
                           T["geometry_msgs/msg/PointStamped"](
                               header=_header(ts, ns),
                               point=T["geometry_msgs/msg/Point"](x=-0.3, y=0.2,
                                                                  z=float(_foot_z(2)[i])))))
        # tf: world -> odom (static, on /tf_static), odom -> base_footprint (planar),
        # base_footprint -> base (height), and world -> rh_marker for the RH foot.
        p, q = SIG.base_position[i], SIG.base_orientation[i]
        out.append(Message("/tf", "tf2_msgs/msg/TFMessage", log, T["tf2_msgs/msg/TFMessage"](
            transforms=[
                _transform(ts, ns, "odom", "base_footprint", p=np.array([p[0], p[1], 0.0]), q=q),
                _transform(ts, ns, "base_footprint", "base", p=np.array([0.0, 0.0, p[2]]), q=ident),
                _transform(ts, ns, "world", "rh_marker",
                           p=np.array([-0.3, -0.2, _foot_z(3)[i]]), q=ident),
            ])))
        if i == 0:
            out.append(Message("/tf_static", "tf2_msgs/msg/TFMessage", log,
                               T["tf2_msgs/msg/TFMessage"](transforms=[
                                   _transform(ts, ns, "world", "odom",
                                              p=np.array([1.0, 2.0, 0.0]), q=STATIC_Q)
                               ])))
    out.sort(key=lambda m: m.log_ns)
    return out


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    ts = make_typestore()
    return write_log(tmp_path_factory.mktemp("gt") / "gt.mcap", "mcap", _messages(ts), ts)


def _config(units: dict[str, Any] | None = None, **topics: Any) -> Any:
    cfg = synthetic_config(units=units or {})
    cfg["topics"].update(topics)
    return parse_config(cfg, "test")


def test_switches_and_hand_labels_on_std_msgs_topics(bag: Path) -> None:
    cfg = _config(
        foot_forces={},
        foot_contact={f: f"/foot_contact/{f[:2]}" for f in SIG.feet},
        contact_labels={"LF_FOOT": "/labels/LF"},  # partial: one foot only
    )
    rec = read_recording(bag, cfg)
    assert rec.switch is not None and rec.labels is not None
    # Bool has no header: its receive time minus the joint states' receive delay is its stamp.
    np.testing.assert_array_equal(rec.switch.values > 0.5, CONTACT)
    assert any("median receive delay (0.1 ms)" in w for w in rec.warnings)
    assert rec.labels.feet == ("LF_FOOT",)
    gt = ground_truth(rec, GroundTruthParams(), LabelScales(80.0, 0.02))
    assert gt.primary == "switch" and set(gt.labels) == {"switch", "labels", "simulator"}
    assert "std_msgs/Bool" in gt.labels["switch"].description
    assert gt.labels["labels"].feet == ("LF_FOOT",)


def test_mocap_poses_transforms_points_and_tf_frames(bag: Path) -> None:
    cfg = _config(
        tf_static="/tf_static",
        tf_parent="world",
        mocap={
            "LF_FOOT": "/mocap/LF",
            "RF_FOOT": "/mocap/RF",
            "LH_FOOT": "/mocap/LH",
            "RH_FOOT": "/tf#rh_marker",
        },
    )
    rec = read_recording(bag, cfg)
    assert rec.mocap is not None and rec.mocap.feet == SIG.feet
    for f in range(4):
        ok = rec.mocap.valid[:, f]
        np.testing.assert_allclose(rec.mocap.values[ok, f, 2], _foot_z(f)[ok], atol=1e-9)
    assert not rec.mocap.valid[85:95, 0].any() and rec.mocap.valid[85:95, 1].all()
    assert rec.valid is not None and rec.valid.all()


def test_tf_chains_are_composed_with_static_transforms(bag: Path) -> None:
    cfg = _config(odometry=None, tf="/tf", tf_static="/tf_static", tf_parent="world",
                  tf_child="base")
    rec = read_recording(bag, cfg)
    assert rec.base is not None
    q_static = STATIC_Q
    want_p = np.array([1.0, 2.0, 0.0]) + rotate(q_static[None, :], SIG.base_position)
    np.testing.assert_allclose(rec.base.position, want_p, atol=1e-9)
    want_q = quat_mul(np.tile(q_static, (SIG.t.size, 1)), SIG.base_orientation)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", rec.base.orientation, want_q)), 1.0,
                               atol=1e-9)
    assert "world -> odom -> base_footprint -> base" in rec.sources["base_pose"]
    # Without /tf_static the tree has no world -> odom: the error lists what it has.
    with pytest.raises(DataError, match=r"no chain of transforms from world to base.*odom->"):
        read_recording(bag, _config(odometry=None, tf="/tf", tf_parent="world", tf_child="base"))


def test_one_axis_force_topics_and_exact_forces(bag: Path) -> None:
    cfg = _config(
        foot_forces={f: f"/fz/{f[:2]}" for f in SIG.feet},
        truth_forces={f: f"/ground_truth/foot_force/{f[:2]}" for f in SIG.feet},
        contact_truth=None,
    )
    rec = read_recording(bag, cfg)
    assert rec.foot_forces is not None and rec.foot_forces.axes == ("z",) * 4
    np.testing.assert_allclose(rec.foot_forces.force[..., 2], SIG.force[..., 2], atol=1e-9)
    assert rec.truth_forces is not None and rec.truth is None
    np.testing.assert_allclose(rec.truth_forces.force, SIG.force, atol=1e-9)
    gt = ground_truth(rec, GroundTruthParams(), LabelScales(80.0, 0.02))
    assert "exact normal force" in gt.labels["simulator"].description
    assert "one-axis normal reading" in gt.labels["forces"].description


def test_per_foot_force_scale_and_bias(bag: Path) -> None:
    cfg = _config(units={
        "foot_force_scale": {"LF_FOOT": 2.0, "RF_FOOT": 0.5},
        "foot_force_bias": {"LF_FOOT": 10.0},
    })
    rec = read_recording(bag, cfg)
    assert rec.foot_forces is not None
    np.testing.assert_allclose(rec.foot_forces.force[:, 0, 2], 2.0 * (SIG.force[:, 0, 2] - 10.0))
    np.testing.assert_allclose(rec.foot_forces.force[:, 1, 2], 0.5 * SIG.force[:, 1, 2])
    np.testing.assert_allclose(rec.foot_forces.force[:, 2], SIG.force[:, 2])
    bad = _config(units={"foot_force_scale": {"XX_FOOT": 2.0}})
    with pytest.raises(ConfigError, match="foot_force_scale names XX_FOOT"):
        read_recording(bag, bad)


def test_bad_ground_truth_topics(bag: Path) -> None:
    with pytest.raises(DataError, match=r"/mocap/XX \(topics.mocap.LF_FOOT\) is not in the log"):
        read_recording(bag, _config(mocap={"LF_FOOT": "/mocap/XX"}))
    with pytest.raises(DataError, match=r"std_msgs/msg/Bool, which cannot give position"):
        read_recording(bag, _config(mocap={"LF_FOOT": "/foot_contact/LF"}))
    with pytest.raises(DataError, match="cannot give scalar"):
        read_recording(bag, _config(foot_contact={"LF_FOOT": "/mocap/LF"}))
    with pytest.raises(ConfigError, match="name the frame"):
        read_recording(bag, _config(mocap={"RH_FOOT": "/tf"}))
    with pytest.raises(DataError, match="no chain of transforms from odom to nowhere"):
        read_recording(bag, _config(mocap={"RH_FOOT": "/tf#nowhere"}))
