"""Adapters: several feet on one topic, tf, Pose/TwistStamped, Unitree LowState (ROS 2 and 1)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from contactlog.errors import DataError
from contactlog.io import read_recording
from contactlog.io.adapters import UNITREE_JOINTS, adapter_for
from contactlog.testing import (
    Message,
    make_typestore,
    synthetic_config,
    synthetic_messages,
    synthetic_signals,
    write_log,
)

SIG = synthetic_signals(0.25, 400.0)


def _header(ts: Any, ns: int, frame: str) -> Any:
    T = ts.types
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
        frame_id=frame,
    )


def test_adapters_know_both_type_spellings() -> None:
    js = adapter_for("sensor_msgs/msg/JointState")
    assert js is not None and js is adapter_for("sensor_msgs/JointState")
    assert adapter_for("std_msgs/msg/String") is None


def test_several_feet_in_one_wrench_topic(tmp_path: Path) -> None:
    ts = make_typestore()
    msgs = list(synthetic_messages(SIG, ts, force_topics=False))
    T = ts.types
    for i, t in enumerate(SIG.t):
        ns = round(t * 1e9)
        for f, foot in enumerate(SIG.feet):
            force = SIG.force[i, f]
            msgs.append(
                Message(
                    "/feet",
                    "geometry_msgs/msg/WrenchStamped",
                    ns + 1,
                    T["geometry_msgs/msg/WrenchStamped"](
                        header=_header(ts, ns, foot.lower()),
                        wrench=T["geometry_msgs/msg/Wrench"](
                            force=T["geometry_msgs/msg/Vector3"](
                                x=force[0], y=force[1], z=force[2]
                            ),
                            torque=T["geometry_msgs/msg/Vector3"](x=0, y=0, z=0),
                        ),
                    ),
                )
            )
    msgs.sort(key=lambda m: m.log_ns)
    cfg = synthetic_config()
    cfg["topics"]["foot_forces"] = {foot: f"/feet#{foot.lower()}" for foot in SIG.feet}
    path = write_log(tmp_path / "w.mcap", "mcap", msgs, ts, config=cfg)
    rec = read_recording(path)
    assert rec.foot_forces is not None
    assert rec.foot_forces.feet == SIG.feet
    np.testing.assert_allclose(rec.foot_forces.force, SIG.force, atol=1e-12)
    cfg["topics"]["foot_forces"] = {"LF_FOOT": "/feet"}
    path = write_log(tmp_path / "w2.mcap", "mcap", msgs, ts, config=cfg)
    with pytest.raises(DataError, match=r"/feet#<frame_id>"):
        read_recording(path)


def _pose_twist_tf_messages(ts: Any) -> list[Message]:
    T = ts.types
    out = [m for m in synthetic_messages(SIG, ts) if m.topic != "/odom"]
    for i, t in enumerate(SIG.t):
        ns = round(t * 1e9)
        p, q = SIG.base_position[i], SIG.base_orientation[i]
        point = T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2])
        quat = T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])
        out.append(
            Message(
                "/pose",
                "geometry_msgs/msg/PoseStamped",
                ns + 2,
                T["geometry_msgs/msg/PoseStamped"](
                    header=_header(ts, ns, "odom"),
                    pose=T["geometry_msgs/msg/Pose"](position=point, orientation=quat),
                ),
            )
        )
        lin, ang = SIG.base_linear_velocity[i], SIG.base_angular_velocity[i]
        V = T["geometry_msgs/msg/Vector3"]
        out.append(
            Message(
                "/twist",
                "geometry_msgs/msg/TwistStamped",
                ns + 2,
                T["geometry_msgs/msg/TwistStamped"](
                    header=_header(ts, ns, "base"),
                    twist=T["geometry_msgs/msg/Twist"](
                        linear=V(x=lin[0], y=lin[1], z=lin[2]),
                        angular=V(x=ang[0], y=ang[1], z=ang[2]),
                    ),
                ),
            )
        )
        TS = T["geometry_msgs/msg/TransformStamped"]
        tf_items = [
            TS(
                header=_header(ts, ns, "map"),
                child_frame_id="odom",
                transform=T["geometry_msgs/msg/Transform"](
                    translation=V(x=0, y=0, z=0),
                    rotation=T["geometry_msgs/msg/Quaternion"](x=0, y=0, z=0, w=1),
                ),
            ),
            TS(
                header=_header(ts, ns, "odom"),
                child_frame_id="base",
                transform=T["geometry_msgs/msg/Transform"](
                    translation=V(x=p[0], y=p[1], z=p[2]), rotation=quat
                ),
            ),
        ]
        out.append(
            Message(
                "/tf",
                "tf2_msgs/msg/TFMessage",
                ns + 3,
                T["tf2_msgs/msg/TFMessage"](transforms=tf_items),
            )
        )
    out.sort(key=lambda m: m.log_ns)
    return out


@pytest.mark.parametrize("fmt", ["mcap", "ros2-db3"])
def test_pose_twist_and_tf(tmp_path: Path, fmt: str) -> None:
    ts = make_typestore()
    msgs = _pose_twist_tf_messages(ts)
    cfg = synthetic_config()
    cfg["topics"].update({"odometry": None, "pose": "/pose", "twist": "/twist"})
    rec = read_recording(write_log(tmp_path / f"p.{fmt}", fmt, msgs, ts, config=cfg))  # type: ignore[arg-type]
    assert rec.base is not None and rec.base.linear_velocity is not None
    np.testing.assert_allclose(rec.base.position, SIG.base_position, atol=1e-12)
    np.testing.assert_allclose(rec.base.linear_velocity, SIG.base_linear_velocity, atol=1e-12)
    cfg["topics"].update({"pose": None, "twist": None, "tf": "/tf"})
    rec = read_recording(write_log(tmp_path / f"t.{fmt}", fmt, msgs, ts, config=cfg))  # type: ignore[arg-type]
    assert rec.base is not None and rec.base.linear_velocity is None
    np.testing.assert_allclose(rec.base.orientation, SIG.base_orientation, atol=1e-12)
    assert "/tf" in rec.sources["base_pose"]
    cfg["topics"]["tf_child"] = "trunk"
    with pytest.raises(DataError, match=r"odom->base"):
        read_recording(write_log(tmp_path / f"u.{fmt}", fmt, msgs, ts, config=cfg))  # type: ignore[arg-type]


GO_MOTOR = (
    "uint8 mode\nfloat32 q\nfloat32 dq\nfloat32 ddq\nfloat32 tau_est\nfloat32 q_raw\n"
    "float32 dq_raw\nfloat32 ddq_raw\nint8 temperature\nuint32 lost\nuint32[2] reserve\n"
)
GO_IMU = (
    "float32[4] quaternion\nfloat32[3] gyroscope\nfloat32[3] accelerometer\n"
    "float32[3] rpy\nint8 temperature\n"
)
GO_BMS = (
    "uint8 version_high\nuint8 version_low\nuint8 status\nuint8 soc\nint32 current\n"
    "uint16 cycle\nint8[2] bq_ntc\nint8[2] mcu_ntc\nuint16[15] cell_vol\n"
)
GO_LOW = (
    "uint8[2] head\nuint8 level_flag\nuint8 frame_reserve\nuint32[2] sn\n"
    "uint32[2] version\nuint16 bandwidth\nIMUState imu_state\nMotorState[20] motor_state\n"
    "BmsState bms_state\nint16[4] foot_force\nint16[4] foot_force_est\nuint32 tick\n"
    "uint8[40] wireless_remote\nuint8 bit_flag\nfloat32 adc_reel\nint8 temperature_ntc1\n"
    "int8 temperature_ntc2\nfloat32 power_v\nfloat32 power_a\nuint16[4] fan_frequency\n"
    "uint32 reserve\nuint32 crc\n"
)
ROS1_MOTOR = (
    "uint8 mode\nfloat32 q\nfloat32 dq\nfloat32 ddq\nfloat32 tauEst\nfloat32 q_raw\n"
    "float32 dq_raw\nfloat32 ddq_raw\nint8 temperature\nuint32[2] reserve\n"
)
ROS1_LOW = (
    "uint8 levelFlag\nuint16 commVersion\nuint16 robotID\nuint32 SN\nuint8 bandWidth\n"
    "IMU imu\nMotorState[20] motorState\nint16[4] footForce\nint16[4] footForceEst\n"
    "uint32 tick\nuint8[40] wirelessRemote\nuint32 reserve\nuint32 crc\n"
)


def _unitree_messages(ros1: bool) -> tuple[Any, list[Message], np.ndarray, np.ndarray]:
    from rosbags.typesys import get_types_from_msg

    ts = make_typestore(ros1=ros1)
    pkg = "unitree_legged_msgs" if ros1 else "unitree_go"
    types: dict[str, Any] = {}
    if ros1:
        types.update(get_types_from_msg(ROS1_MOTOR, f"{pkg}/msg/MotorState"))
        types.update(get_types_from_msg(GO_IMU, f"{pkg}/msg/IMU"))
        types.update(get_types_from_msg(ROS1_LOW, f"{pkg}/msg/LowState"))
    else:
        types.update(get_types_from_msg(GO_MOTOR, f"{pkg}/msg/MotorState"))
        types.update(get_types_from_msg(GO_IMU, f"{pkg}/msg/IMUState"))
        types.update(get_types_from_msg(GO_BMS, f"{pkg}/msg/BmsState"))
        types.update(get_types_from_msg(GO_LOW, f"{pkg}/msg/LowState"))
    ts.register(types)
    T = ts.types
    n = 50
    q = (0.01 * np.arange(n)[:, None] + 0.1 * np.arange(12)).astype(np.float32)
    quat_wxyz = np.tile(np.array([np.cos(0.1), 0.0, 0.0, np.sin(0.1)], np.float32), (n, 1))
    msgs = []
    for i in range(n):
        vals = [
            dict(
                q=float(q[i, k]) if k < 12 else 0.0,
                dq=float(k),
                ddq=0.0,
                q_raw=0.0,
                dq_raw=0.0,
                ddq_raw=0.0,
                temperature=0,
                mode=0,
                reserve=np.zeros(2, np.uint32),
            )
            for k in range(20)
        ]
        f32 = np.float32
        if ros1:
            motors = [
                T[f"{pkg}/msg/MotorState"](tauEst=float(k) / 2, **v) for k, v in enumerate(vals)
            ]
            imu = T[f"{pkg}/msg/IMU"](
                quaternion=quat_wxyz[i],
                gyroscope=np.ones(3, f32),
                accelerometer=np.array([0, 0, 9.81], f32),
                rpy=np.zeros(3, f32),
                temperature=0,
            )
            msg = T[f"{pkg}/msg/LowState"](
                levelFlag=0,
                commVersion=0,
                robotID=0,
                SN=0,
                bandWidth=0,
                imu=imu,
                motorState=motors,
                footForce=np.array([10, 20, 30, 40], np.int16),
                footForceEst=np.zeros(4, np.int16),
                tick=i,
                wirelessRemote=np.zeros(40, np.uint8),
                reserve=0,
                crc=0,
            )
        else:
            motors = [
                T[f"{pkg}/msg/MotorState"](tau_est=float(k) / 2, lost=0, **v)
                for k, v in enumerate(vals)
            ]
            imu = T[f"{pkg}/msg/IMUState"](
                quaternion=quat_wxyz[i],
                gyroscope=np.ones(3, f32),
                accelerometer=np.array([0, 0, 9.81], f32),
                rpy=np.zeros(3, f32),
                temperature=0,
            )
            bms = T[f"{pkg}/msg/BmsState"](
                version_high=0,
                version_low=0,
                status=0,
                soc=0,
                current=0,
                cycle=0,
                bq_ntc=np.zeros(2, np.int8),
                mcu_ntc=np.zeros(2, np.int8),
                cell_vol=np.zeros(15, np.uint16),
            )
            msg = T[f"{pkg}/msg/LowState"](
                head=np.zeros(2, np.uint8),
                level_flag=0,
                frame_reserve=0,
                sn=np.zeros(2, np.uint32),
                version=np.zeros(2, np.uint32),
                bandwidth=0,
                imu_state=imu,
                motor_state=motors,
                bms_state=bms,
                foot_force=np.array([10, 20, 30, 40], np.int16),
                foot_force_est=np.zeros(4, np.int16),
                tick=i,
                wireless_remote=np.zeros(40, np.uint8),
                bit_flag=0,
                adc_reel=0.0,
                temperature_ntc1=0,
                temperature_ntc2=0,
                power_v=0.0,
                power_a=0.0,
                fan_frequency=np.zeros(4, np.uint16),
                reserve=0,
                crc=0,
            )
        msgs.append(Message("/lowstate", f"{pkg}/msg/LowState", 10**9 + i * 2_000_000, msg))
    return ts, msgs, q, quat_wxyz


@pytest.mark.parametrize(
    ("ros1", "fmt", "name"),
    [(False, "mcap", "go.mcap"), (False, "ros2-db3", "go_db"), (True, "ros1", "a1.bag")],
)
def test_unitree_lowstate(tmp_path: Path, ros1: bool, fmt: str, name: str) -> None:
    ts, msgs, q, quat_wxyz = _unitree_messages(ros1)
    cfg = {
        "robot": {"preset": "go1"},
        "topics": {"joint_states": None, "lowstate": "/lowstate"},
        "units": {"foot_force_scale": 0.5},
    }
    rec = read_recording(write_log(tmp_path / name, fmt, msgs, ts, config=cfg))  # type: ignore[arg-type]
    assert rec.joint_names == UNITREE_JOINTS
    np.testing.assert_allclose(rec.joint_position, q.astype(np.float64), atol=1e-7)
    assert rec.joint_torque is not None
    np.testing.assert_allclose(rec.joint_torque[0], np.arange(12) / 2)
    assert rec.imu is not None
    np.testing.assert_allclose(rec.imu.orientation[0], quat_wxyz[0, [1, 2, 3, 0]], atol=1e-7)
    assert rec.foot_forces is not None
    assert rec.foot_forces.feet == ("FR_foot", "FL_foot", "RR_foot", "RL_foot")
    np.testing.assert_allclose(rec.foot_forces.force[0, :, 2], [5, 10, 15, 20])
    np.testing.assert_allclose(rec.t, np.arange(50) * 0.002, atol=1e-9)
    assert any("no header" in w for w in rec.warnings)


def test_unitree_raw_ticks_with_per_foot_scale_and_bias(tmp_path: Path) -> None:
    """LowState foot_force as raw ticks: newton = scale x (raw - bias), per foot."""
    ts, msgs, _, _ = _unitree_messages(False)
    cfg = {
        "robot": {"preset": "go1"},
        "topics": {"joint_states": None, "lowstate": "/lowstate"},
        "units": {
            "foot_force_scale": {"FR_foot": 0.5, "FL_foot": 2.0},
            "foot_force_bias": {"FR_foot": 4.0, "RL_foot": 40.0},
        },
    }
    rec = read_recording(write_log(tmp_path / "ticks.mcap", "mcap", msgs, ts, config=cfg))
    assert rec.foot_forces is not None and rec.foot_forces.axes == ("z",) * 4
    # raw readings 10, 20, 30, 40 for FR, FL, RR, RL
    np.testing.assert_allclose(rec.foot_forces.force[0, :, 2], [3.0, 40.0, 30.0, 0.0])
    assert "scale and bias" in rec.sources["foot_forces"]
