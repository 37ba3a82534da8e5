"""A small fleet shared by the batch tests: the four sample logs (four formats, two robots)
and a broken log sorted between them, analysed once by the local engine."""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest
from typer.testing import CliRunner

from contactlog.cli import app
from contactlog.fleet.task import LogTask

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
END_S = "2.5"
"""Each log is analysed up to this time: the batch mechanics, not the scores, are tested."""
BATCH_ARGS = ("--end", END_S, "--no-figures", "--jobs", "2")


def make_task(name: str) -> LogTask:
    """A task for log `name` that never reaches a file (for engine and progress tests)."""
    return LogTask(
        log=Path(name),
        name=name,
        out_dir=Path(name),
        display_path=name,
        config=None,
        overrides=(),
        estimators=("gm",),
    )


def copy_samples(folder: Path) -> Path:
    """The sample logs copied into `folder/logs` (a bag folder and CSV in a subfolder)."""
    logs = folder / "logs"
    (logs / "sub").mkdir(parents=True)
    shutil.copy(SAMPLES / "trot_anymal_b.mcap", logs)
    for name in ("walk_anymal_b.bag", "walk_anymal_b.contactlog.yaml"):
        shutil.copy(SAMPLES / name, logs)
    for name in ("rail_leg_hop.csv", "rail_leg_hop.contactlog.yaml"):
        shutil.copy(SAMPLES / name, logs / "sub")
    shutil.copytree(SAMPLES / "walk_rough_added_mass", logs / "sub" / "walk_rough_added_mass")
    return logs


@dataclass(frozen=True)
class Batch:
    """A batch run: its inputs, output folder, exit code, output and summary."""

    logs: Path
    out: Path
    exit_code: int
    output: str
    summary: dict  # type: ignore[type-arg]


def run_batch(logs: Path, out: Path, *extra: str) -> Batch:
    """`contactlog analyze LOGS --out OUT` with BATCH_ARGS and `extra`."""
    result = CliRunner().invoke(app, ["analyze", str(logs), "--out", str(out), *BATCH_ARGS, *extra])
    summary = json.loads((out / "fleet.json").read_text()) if (out / "fleet.json").exists() else {}
    return Batch(logs, out, result.exit_code, result.output, summary)


@pytest.fixture(scope="session")
def fleet_logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The sample logs, plus `logs/u_broken.mcap`, a corrupt MCAP with a valid sidecar
    configuration, sorted fourth of five."""
    logs = copy_samples(tmp_path_factory.mktemp("fleet"))
    (logs / "u_broken.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 64)
    shutil.copy(SAMPLES / "walk_anymal_b.contactlog.yaml", logs / "u_broken.contactlog.yaml")
    return logs


@pytest.fixture(scope="session")
def local_batch(fleet_logs: Path) -> Batch:
    """The fleet analysed by the local engine (2 worker processes)."""
    return run_batch(fleet_logs, fleet_logs.parent / "out-local")
