"""Configuration: validation, unknown keys, overrides, embedded configs, the checked-in schema."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from contactlog.config import (
    Config,
    apply_overrides,
    check_schema_current,
    config_from_log,
    config_json_schema,
    config_to_yaml,
    load_config,
)
from contactlog.errors import ConfigError
from contactlog.testing import (
    make_typestore,
    synthetic_config,
    synthetic_messages,
    synthetic_signals,
    write_log,
)


def _write(tmp_path: Path, data: object, name: str = "c.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return path


def test_load_valid_config_and_relative_urdf(tmp_path: Path) -> None:
    cfg = load_config(
        _write(
            tmp_path,
            {
                "robot": {"urdf": "robots/leg.urdf", "feet": ["foot"], "base": "fixed"},
                "clock": "log",
                "topics": {"foot_forces": {"foot": "/ff"}},
                "estimators": {"prob": {"anything": 1}},
            },
        )
    )
    assert cfg.clock == "log"
    assert cfg.robot.urdf == tmp_path.resolve() / "robots/leg.urdf"
    assert cfg.topics.foot_forces == {"foot": "/ff"}
    assert cfg.estimators == {"prob": {"anything": 1}}
    spec = cfg.robot.spec()
    assert spec.feet == ("foot",) and spec.base == "fixed"


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        ({"robot": {"preset": "go1", "colour": "red"}}, "field robot.colour"),
        ({"clock": "wall"}, "field clock"),
        ({"units": {"joint_angles": "grad"}}, "field units.joint_angles"),
        ({"alignment": {"gap_factor": 0.5}}, "field alignment.gap_factor"),
        ({"topix": {}}, "field topix"),
        ({"reconstruction": {"orientation_filter_hz": 0}}, "orientation_filter_hz"),
        ({"reconstruction": {"twist_frame": "odom"}}, "twist_frame"),
        ({"csv": {"time_unit": "min"}}, "field csv.time_unit"),
        ({"units": {"foot_force_scale": {"LF_FOOT": "big"}}}, "foot_force_scale"),
        ({"topics": {"mocap": ["/mocap/LF"]}}, "field topics.mocap"),
        ({"robot": {"passive_joints": "rail"}}, "field robot.passive_joints"),
        ("robot: [unclosed", "not valid YAML"),
        ("- a\n- b\n", "must be a YAML mapping"),
    ],
)
def test_invalid_configs_are_one_line_errors(tmp_path: Path, data: object, needle: str) -> None:
    path = _write(tmp_path, data)
    with pytest.raises(ConfigError) as err:
        load_config(path)
    text = str(err.value)
    assert needle in text and str(path) in text and "\n" not in text


def test_missing_file() -> None:
    with pytest.raises(ConfigError, match="cannot read the configuration"):
        load_config("/nonexistent/contactlog.yaml")


def test_overrides() -> None:
    cfg = Config()
    out = apply_overrides(
        cfg,
        [
            "clock=log",
            "time.start=1.5",
            "robot.preset=go2",
            "estimators.prob.w_d=0.3",
            "topics.imu=null",
        ],
    )
    assert out.clock == "log" and out.time.start == 1.5 and out.robot.preset == "go2"
    assert out.estimators == {"prob": {"w_d": 0.3}} and out.topics.imu is None
    with pytest.raises(ConfigError, match=r"unknown key 'colour'; valid keys here: preset"):
        apply_overrides(cfg, ["robot.colour=red"])
    with pytest.raises(ConfigError, match=r"expected key\.path=value"):
        apply_overrides(cfg, ["clock"])
    with pytest.raises(ConfigError, match="field clock"):
        apply_overrides(cfg, ["clock=wall"])


def test_yaml_round_trip(tmp_path: Path) -> None:
    cfg = apply_overrides(Config(), ["robot.preset=anymal_c", "joints.a=b"])
    again = load_config(_write(tmp_path, config_to_yaml(cfg)))
    assert again == cfg


def test_config_embedded_in_mcap_and_sidecars(tmp_path: Path) -> None:
    sig = synthetic_signals(0.05)
    ts = make_typestore()
    cfg = synthetic_config(clock="log")
    mcap = write_log(tmp_path / "a.mcap", "mcap", synthetic_messages(sig, ts), ts, config=cfg)
    found = config_from_log(mcap)
    assert found is not None and found.clock == "log"
    bag = write_log(tmp_path / "b", "ros2-db3", synthetic_messages(sig, ts), ts, config=cfg)
    assert (bag / "contactlog.yaml").is_file()
    assert config_from_log(bag) == found
    ts1 = make_typestore(ros1=True)
    bag1 = write_log(tmp_path / "c.bag", "ros1", synthetic_messages(sig, ts1), ts1, config=cfg)
    assert (tmp_path / "c.contactlog.yaml").is_file()
    assert config_from_log(bag1) == found
    plain = write_log(tmp_path / "d.mcap", "mcap", synthetic_messages(sig, ts), ts)
    assert config_from_log(plain) is None


def test_schema_is_current_and_valid() -> None:
    import jsonschema

    schema = config_json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(json.loads(json.dumps(synthetic_config())), schema)
    hint = "run: python -c 'import contactlog.config as c; c.write_schema()'"
    assert check_schema_current(), hint
    assert not check_schema_current(Path("/nonexistent/schema.json"))
