"""Bad input to a batch: one clear error line, a non-zero exit, nothing written."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from typer.testing import CliRunner

from contactlog.cli import app

runner = CliRunner()
SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "trot_anymal_b.mcap"


def _run(*args: str) -> tuple[int, str]:
    result = runner.invoke(app, ["analyze", *args])
    return result.exit_code, result.output


def _one_error_line(output: str) -> str:
    errors = [ln for ln in output.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1, output
    return errors[0]


def test_a_folder_with_no_logs(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "notes.txt").write_text("hi")
    code, output = _run(str(tmp_path / "empty"), "--out", str(tmp_path / "o"))
    assert code == 2
    assert "no logs found in this folder" in _one_error_line(output)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--jobs", "0"], "--jobs 0: give at least 1"),
        (["--jobs", "-2"], "--jobs -2: give at least 1"),
        (["--engine", "dask"], "--engine 'dask': choose local or ray"),
        (["--ray-address", "127.0.0.1:1"], "add --engine ray"),
        (["--jobs", "1", "--rerun", "x.rrd"], "give them one log"),
        (["--jobs", "1", "--write-mcap", "x.mcap"], "give them one log"),
        (["--jobs", "1", "-e", "magic"], "valid names: prob, gm"),
    ],
)
def test_bad_batch_options(tmp_path: Path, args: list[str], message: str) -> None:
    code, output = _run(str(SAMPLE), str(SAMPLE), "--out", str(tmp_path / "o"), *args)
    assert code == 2
    assert message in _one_error_line(output)
    assert not (tmp_path / "o").exists()


def test_an_out_that_is_a_file_or_holds_a_foreign_fleet_json(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    code, output = _run(str(SAMPLE), "--jobs", "1", "--out", str(tmp_path / "file"))
    assert code == 2 and "is not a directory" in _one_error_line(output)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "fleet.json").write_text('{"my": "data"}')
    code, output = _run(str(SAMPLE), "--jobs", "1", "--out", str(tmp_path / "mine"))
    assert code == 2 and "not a contactlog fleet summary" in _one_error_line(output)
    assert (tmp_path / "mine" / "fleet.json").read_text() == '{"my": "data"}'


def test_the_ray_engine_without_ray_says_how_to_install_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "ray" else real(name, *a)
    )
    code, output = _run(str(SAMPLE), "--engine", "ray", "--out", str(tmp_path / "o"))
    assert code == 2
    assert "pip install 'contactlog[ray]'" in _one_error_line(output)


def test_an_unreachable_ray_address(tmp_path: Path) -> None:
    pytest.importorskip("ray", reason="ray is not installed (pip install 'contactlog[ray]')")
    code, output = _run(
        str(SAMPLE), "--engine", "ray", "--ray-address", "127.0.0.1:9", "--out", str(tmp_path / "o")
    )
    assert code == 2
    line = _one_error_line(output)
    assert "--ray-address 127.0.0.1:9: cannot connect" in line and "ray start --head" in line
    code, output = _run(
        str(SAMPLE), "--engine", "ray", "--ray-address", "nonsense", "--out", str(tmp_path / "o")
    )
    assert code == 2 and "expected HOST:PORT" in _one_error_line(output)


@pytest.mark.parametrize("target", ["dir", "missing/x.mcap", "x.txt", "log"])
def test_bad_write_mcap_targets(tmp_path: Path, target: str) -> None:
    log = tmp_path / "trot.mcap"
    log.write_bytes(SAMPLE.read_bytes())
    (tmp_path / "dir.mcap").mkdir()
    path = {"dir": tmp_path / "dir.mcap", "log": log}.get(target, tmp_path / target)
    code, output = _run(str(log), "--out", str(tmp_path / "o"), "--write-mcap", str(path))
    assert code == 2
    line = _one_error_line(output)
    expected = {
        "dir": "is a directory",
        "missing/x.mcap": "does not exist; create it first",
        "x.txt": "must end in .mcap",
        "log": "would overwrite or change the log",
    }
    assert expected[target] in line
    assert not (tmp_path / "o").exists()
    assert log.read_bytes() == SAMPLE.read_bytes()
