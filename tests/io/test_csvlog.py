"""CSV tables as labs export them: time columns, mappings, partial columns, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from contactlog.config import CsvConfig, parse_config
from contactlog.errors import ConfigError, DataError
from contactlog.io import read_recording
from contactlog.io.csvlog import find_time_column
from contactlog.reconstruct import reconstruct
from contactlog.robot import RobotSpec, load_robot

N = 200
T = np.arange(N) / 400.0


def _table(path: Path, columns: dict[str, np.ndarray]) -> Path:
    names = list(columns)
    rows = np.column_stack([columns[n] for n in names])
    lines = [",".join(names)] + [
        ",".join("" if np.isnan(v) else repr(float(v)) for v in row) for row in rows
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


def _rail(**extra: np.ndarray) -> dict[str, np.ndarray]:
    h = 0.5 + 0.05 * np.sin(2 * np.pi * T)
    cols = {
        "time": T,
        "joint/rail/position": h,
        "joint/hip/position": 0.3 + 0.1 * np.sin(4 * np.pi * T),
        "joint/knee/position": -0.6 + 0.1 * np.cos(4 * np.pi * T),
        "joint/hip/velocity": 0.4 * np.pi * np.cos(4 * np.pi * T),
        "joint/knee/velocity": -0.4 * np.pi * np.sin(4 * np.pi * T),
        "joint/hip/effort": np.full(N, 1.5),
        "joint/knee/effort": np.full(N, -2.5),
    }
    cols.update(extra)
    return cols


RAIL = parse_config({"robot": {"preset": "rail_leg"}}, "test")
RAIL_ROBOT = load_robot(RobotSpec(preset="rail_leg"))


def test_passive_rail_without_velocity_or_torque_keeps_the_measured_joints(
    tmp_path: Path,
) -> None:
    """Item 1: a mapping without the rail's velocity and effort loses nothing else."""
    rec = read_recording(_table(tmp_path / "a.csv", _rail()), RAIL)
    assert rec.joint_velocity is not None and np.isfinite(rec.joint_velocity).all()
    assert rec.joint_torque is not None
    np.testing.assert_allclose(rec.joint_torque[:, 0], 1.5)
    st = reconstruct(rec, RAIL_ROBOT)
    assert st.tau is not None and st.info.joint_velocity == "measured"
    note = st.info.derived_note()
    assert note is not None and "rail velocity of rail: differentiated" in note
    from contactlog.estimators.registry import estimator_unavailable

    assert estimator_unavailable("gm", st) is None


def test_passive_joints_need_no_torque(tmp_path: Path) -> None:
    cols = _rail()
    del cols["joint/knee/effort"]
    path = _table(tmp_path / "p.csv", cols)
    assert reconstruct(read_recording(path, RAIL), RAIL_ROBOT).tau is None
    cfg = parse_config({"robot": {"preset": "rail_leg", "passive_joints": ["knee"]}}, "t")
    rec = read_recording(path, cfg)
    assert rec.joint_torque is not None
    np.testing.assert_allclose(rec.joint_torque[:, 1], 0.0)
    assert any("torque of knee: 0" in d for d in rec.derived)
    bad = parse_config({"robot": {"preset": "rail_leg", "passive_joints": ["ankle"]}}, "t")
    with pytest.raises(ConfigError, match="passive_joints names ankle"):
        read_recording(path, bad)


def test_one_column_feeds_several_canonical_names(tmp_path: Path) -> None:
    """Item 4: `truth/<foot>/contact` needs no normal force; one column, two names."""
    fz = np.where(np.sin(2 * np.pi * 2 * T) > 0, 60.0, 0.0)
    path = _table(tmp_path / "b.csv", _rail(Fz=fz, flag=(fz > 0).astype(float)))
    cfg = parse_config(
        {
            "robot": {"preset": "rail_leg"},
            "csv": {
                "columns": {
                    "force/foot/z": "Fz",
                    "truth/foot/normal_force": "Fz",
                    "truth/foot/contact": "flag",
                }
            },
        },
        "t",
    )
    rec = read_recording(path, cfg)
    assert rec.foot_forces is not None and rec.truth is not None
    np.testing.assert_allclose(rec.foot_forces.force[:, 0, 2], fz)
    np.testing.assert_allclose(rec.truth.normal_force[:, 0], fz)
    del cfg.csv.columns["truth/foot/normal_force"]
    rec = read_recording(path, cfg)
    assert rec.truth is not None and np.isnan(rec.truth.normal_force).all()
    np.testing.assert_array_equal(rec.truth.contact[:, 0], fz > 0)


def test_one_axis_force_sensor(tmp_path: Path) -> None:
    """Item 5: `force/<foot>/z` alone is a one-axis (normal) sensor."""
    fz = np.where(np.sin(2 * np.pi * 2 * T) > 0, 60.0, 0.0)
    rec = read_recording(_table(tmp_path / "c.csv", _rail(**{"force/foot/z": fz})), RAIL)
    assert rec.foot_forces is not None and rec.foot_forces.axes == ("z",)
    np.testing.assert_allclose(rec.foot_forces.force[:, 0], np.column_stack([0 * fz, 0 * fz, fz]))
    assert any("one-axis sensor" in d for d in rec.derived)


@pytest.mark.parametrize(
    ("name", "scale", "unit"),
    [
        ("t", 1.0, "s"),
        ("timestamp", 1.0, "s"),
        ("stamp_ms", 1e3, "ms"),
        ("Time (us)", 1e6, "us"),
        ("%time", 1e9, "ns"),
        ("field.header.stamp", 1e9, "ns"),
        ("t_ms", 1e3, "ms"),
    ],
)
def test_time_columns_of_other_names_and_units(
    tmp_path: Path, name: str, scale: float, unit: str
) -> None:
    """Item 7: time columns named and scaled otherwise are found."""
    cols = _rail()
    t = cols.pop("time")
    stamp = t * scale + (1.7e9 * scale if unit == "ns" else 0.0)
    cols = {name: np.round(stamp) if unit in ("us", "ns") else stamp, **cols}
    path = _table(tmp_path / "d.csv", cols)
    found = find_time_column(list(cols), CsvConfig(), {name: cols[name]})
    assert found is not None and (found.column, found.unit) == (name, unit)
    rec = read_recording(path, RAIL)
    np.testing.assert_allclose(rec.t, T, atol=1e-6)


def test_unit_from_the_median_step() -> None:
    steps = {"s": 0.0025, "ms": 2.5, "us": 2500.0, "ns": 2.5e6}
    for unit, step in steps.items():
        values = {"clock": np.arange(10) * step}
        found = find_time_column(["clock", "x"], CsvConfig(columns={"time": "clock"}), values)
        assert found is not None and found.unit == unit, (unit, found)


def test_nan_errors_name_the_column_and_the_time(tmp_path: Path) -> None:
    """Item 3: the error names the column (the file's and the canonical) and the time."""
    cols = _rail()
    vel = cols["joint/hip/velocity"].copy()
    vel[50:120] = np.nan
    cols["hip_rate"] = vel
    del cols["joint/hip/velocity"]
    path = _table(tmp_path / "e.csv", cols)
    cfg = parse_config(
        {"robot": {"preset": "rail_leg"}, "csv": {"columns": {"joint/hip/velocity": "hip_rate"}}},
        "t",
    )
    with pytest.raises(DataError) as err:
        read_recording(path, cfg)
    msg = str(err.value)
    assert "column hip_rate (joint/hip/velocity)" in msg
    assert "from t = 0.125 s to 0.297 s" in msg and "\n" not in msg


def test_a_nan_warning_is_logged_once(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    """Item 9: the NaN warning printed twice."""
    from contactlog.pipeline import prepare_log

    cols = _rail()
    cols["joint/hip/velocity"][40] = np.nan
    path = _table(tmp_path / "w.csv", cols)
    with caplog.at_level("WARNING", logger="contactlog"):
        prepare_log(path, RAIL)
    hits = [r for r in caplog.records if "NaN/inf samples" in r.getMessage()]
    assert len(hits) == 1, [r.getMessage() for r in caplog.records]


def test_bad_csv_input(tmp_path: Path) -> None:
    cols = _rail()
    cols["clock"] = cols.pop("time")
    path = _table(tmp_path / "f.csv", cols)
    with pytest.raises(DataError, match="no time column"):
        read_recording(path, RAIL)
    text = _table(tmp_path / "g.csv", _rail()).read_text().replace("-2.5\n", "abc\n", 1)
    (tmp_path / "g.csv").write_text(text)
    msg = r"column joint/knee/effort, row 1 \(line 2\): 'abc' is not"
    with pytest.raises(DataError, match=msg):
        read_recording(tmp_path / "g.csv", RAIL)
    cols = _rail()
    cols["time"] = cols["time"].copy()
    cols["time"][3] = np.nan
    with pytest.raises(DataError, match=r"column time \(time\) has NaN or inf values .*row 5"):
        read_recording(_table(tmp_path / "h.csv", cols), RAIL)
    with pytest.raises(ConfigError, match="time_unit"):
        parse_config({"csv": {"time_unit": "minutes"}}, "t")


def test_twist_frame_option(tmp_path: Path) -> None:
    """Item 9: the frame of the odom twist columns is an option (base by default)."""
    yaw = 0.5 * T
    v_world = np.column_stack([np.cos(yaw), np.sin(yaw), 0 * T])  # 1 m/s forward in the base
    cols = {"time": T}
    for j, name in enumerate(load_robot(RobotSpec(preset="anymal_b")).joint_names):
        cols[f"joint/{name}/position"] = np.full(N, 0.1 * j)
    for k, a in enumerate("xyz"):
        cols[f"odom/position/{a}"] = np.zeros(N)
        cols[f"odom/linear_velocity/{a}"] = v_world[:, k]
    quat = np.column_stack([0 * T, 0 * T, np.sin(yaw / 2), np.cos(yaw / 2)])
    for k, a in enumerate("xyzw"):
        cols[f"odom/orientation/{a}"] = quat[:, k]
    path = _table(tmp_path / "tw.csv", cols)
    world = parse_config(
        {"robot": {"preset": "anymal_b"}, "reconstruction": {"twist_frame": "world"}}, "t"
    )
    rec = read_recording(path, world)
    assert rec.base is not None and rec.base.linear_velocity is not None
    np.testing.assert_allclose(rec.base.linear_velocity, np.tile([1.0, 0, 0], (N, 1)), atol=1e-9)
    assert "world frame" in rec.sources["base_twist"]
    base = read_recording(path, parse_config({"robot": {"preset": "anymal_b"}}, "t"))
    assert base.base is not None and base.base.linear_velocity is not None
    np.testing.assert_allclose(base.base.linear_velocity, v_world, atol=1e-9)
    with pytest.raises(ConfigError, match="twist_frame"):
        parse_config({"reconstruction": {"twist_frame": "odom"}}, "t")


def test_ground_truth_columns_switch_labels_mocap(tmp_path: Path) -> None:
    c = (np.sin(2 * np.pi * 2 * T) > 0).astype(float)
    labels = c.copy()
    labels[100:150] = np.nan  # not labelled there
    z = np.where(c > 0, 0.02, 0.08)
    z[30:40] = np.nan
    cols = _rail(**{
        "switch/foot/contact": c,
        "label/foot/contact": labels,
        "mocap/foot/position/z": z,
    })
    rec = read_recording(_table(tmp_path / "gt.csv", cols), RAIL)
    assert rec.switch is not None and rec.labels is not None and rec.mocap is not None
    np.testing.assert_array_equal(rec.switch.values[:, 0], c)
    assert not rec.labels.valid[100:150, 0].any() and rec.labels.valid[:100, 0].all()
    assert not rec.mocap.valid[30:40, 0].any()
    assert rec.valid is not None and rec.valid.all()  # truth gaps do not invalidate estimates
    assert np.isnan(rec.mocap.values[:, 0, 0]).all()  # x, y not in the table


@pytest.mark.parametrize(
    ("tail", "rows"),
    [
        ("0.2,-", 2),  # a number cut short: the write stopped mid-line
        ("0.2", 2),  # fields missing
        ("0.2,-0.3", 3),  # complete, only the final newline is missing: kept
        ("0.2,-0.3\n", 3),
    ],
)
def test_a_cut_last_line_is_dropped(tmp_path: Path, tail: str, rows: int) -> None:
    from contactlog.io.csvlog import read_table

    path = tmp_path / "cut.csv"
    path.write_text("time,joint/a/position\n0.0,1.5\n0.1,-0.25\n" + tail)
    df = read_table(path, CsvConfig())
    assert len(df) == rows
    assert pd.to_numeric(df["joint/a/position"]).notna().all()
