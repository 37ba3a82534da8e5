"""`contactlog analyze LOG... | DIR`: a batch on the local engine, its summary and its reruns."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from contactlog.cli import app
from contactlog.report.json import load_report

from .conftest import Batch, run_batch

runner = CliRunner()
SCHEMA = Path(__file__).resolve().parents[2] / "schemas" / "fleet.schema.json"
NAMES = {
    "sub/rail_leg_hop",
    "sub/walk_rough_added_mass",
    "trot_anymal_b",
    "u_broken",
    "walk_anymal_b",
}


def test_a_failing_log_in_the_middle_is_listed_and_the_others_finish(local_batch: Batch) -> None:
    assert local_batch.exit_code == 1, local_batch.output
    assert "error: 1 of 5 logs failed" in local_batch.output
    assert "u_broken: FAILED:" in local_batch.output
    s = local_batch.summary
    assert {e["name"] for e in s["logs"]} == NAMES
    assert [f["name"] for f in s["failed"]] == ["u_broken"]
    assert "MCAP" in s["failed"][0]["error"]
    assert s["timing"]["analysed"] == 4 and s["timing"]["failed"] == 1
    for name in NAMES - {"u_broken"}:
        assert (local_batch.out / name / "report.json").is_file()
        assert (local_batch.out / name / "run.json").is_file()
    assert not (local_batch.out / "u_broken").exists()


def test_summary_files_are_valid_and_worst_first(local_batch: Batch) -> None:
    s = local_batch.summary
    jsonschema.validate(s, json.loads(SCHEMA.read_text()))
    assert s["logs"][0]["name"] == "u_broken"  # failed logs first
    f1 = [e["estimators"]["prob"]["samples"]["f1"] for e in s["logs"][1:]]
    assert f1 == sorted(f1)
    assert set(s["robots"]) == {"anymal_b", "rail_leg"}
    anymal = s["robots"]["anymal_b"]  # u_broken's configuration names anymal_b
    assert (anymal["logs"], anymal["failed"], s["overall"]["logs"]) == (4, 1, 5)
    assert anymal["estimators"]["prob"]["logs"] == 3
    md = (local_batch.out / "fleet.md").read_text()
    assert "## Logs, worst first" in md and "## Failed logs" in md
    table = pd.read_csv(local_batch.out / "fleet.csv")
    logs = table[table.scope == "log"]
    assert set(logs.name) == NAMES
    assert logs[logs.name == "u_broken"].error.str.contains("MCAP").all()
    assert set(table[table.scope == "robot"].name) == {"anymal_b", "rail_leg"}
    entry = next(e for e in s["logs"] if e["name"] == "trot_anymal_b")["estimators"]["prob"]
    row = logs[(logs.name == "trot_anymal_b") & (logs.estimator == "prob")].iloc[0]
    assert row.f1 == pytest.approx(entry["samples"]["f1"])
    assert row.touchdown_mean_ms == pytest.approx(entry["touchdown"]["delay_ms"]["mean"])
    assert row.failures == entry["failures"] and row.truth == entry["truth"]
    overall = table[(table.scope == "overall") & (table.estimator == "gm")].iloc[0]
    assert overall.f1 == pytest.approx(s["overall"]["estimators"]["gm"]["samples"]["f1"])


def _reports(batch: Batch) -> dict[str, dict]:  # type: ignore[type-arg]
    return {
        e["name"]: json.loads((batch.out / e["name"] / "report.json").read_text())
        for e in batch.summary["logs"]
        if e["status"] != "failed"
    }


def test_pooled_numbers_equal_a_recomputation_from_the_per_log_reports(local_batch: Batch) -> None:
    reports = _reports(local_batch)
    robot_of = {e["name"]: e["robot"] for e in local_batch.summary["logs"]}
    groups = {
        "all": list(reports),
        **{r: [n for n in reports if robot_of[n] == r] for r in ("anymal_b", "rail_leg")},
    }
    for group, names in groups.items():
        block = (
            local_batch.summary["overall"]
            if group == "all"
            else local_batch.summary["robots"][group]
        )
        for est in ("prob", "gm"):
            pooled = block["estimators"][est]
            ests = [reports[n]["estimators"][est] for n in names]
            for kind in ("touchdown", "takeoff"):
                n_i = np.array([e[kind]["count"] for e in ests], dtype=float)
                m_i = np.array([e[kind]["delay_ms"]["mean"] for e in ests], dtype=float)
                s_i = np.array([e[kind]["delay_ms"]["std"] for e in ests], dtype=float)
                total = n_i.sum()
                mean = (n_i * m_i).sum() / total
                var = (((n_i - 1) * s_i**2).sum() + (n_i * (m_i - mean) ** 2).sum()) / (total - 1)
                assert pooled[kind]["count"] == total
                assert pooled[kind]["labelled"] == sum(e[kind]["labelled"] for e in ests)
                assert pooled[kind]["delay_ms"]["mean"] == pytest.approx(mean, rel=1e-9)
                assert pooled[kind]["delay_ms"]["std"] == pytest.approx(math.sqrt(var), rel=1e-9)
                assert pooled[kind]["delay_ms"]["max"] == max(
                    e[kind]["delay_ms"]["max"] for e in ests
                )
            sums = {k: sum(e["samples"][k] for e in ests) for k in ("tp", "fp", "tn", "fn")}
            f1 = 2 * sums["tp"] / (2 * sums["tp"] + sums["fp"] + sums["fn"])
            assert pooled["samples"]["f1"] == pytest.approx(f1, rel=1e-9)
            brier = sum(e["samples"]["count"] * e["samples"]["brier"] for e in ests) / sum(
                e["samples"]["count"] for e in ests
            )
            assert pooled["samples"]["brier"] == pytest.approx(brier, rel=1e-9)
            assert pooled["failures"] == sum(e["failures"] for e in ests)
            assert pooled["logs"] == len(names)


def test_pooled_delays_equal_the_delays_of_every_event(local_batch: Batch) -> None:
    """The pooled mean and std from summaries equal those of the raw events.csv delays."""
    frames = [pd.read_csv(local_batch.out / n / "events.csv") for n in _reports(local_batch)]
    events = pd.concat(frames)
    for est in ("prob", "gm"):
        rows = events[(events.estimator == est) & (events.kind == "touchdown")]
        truth = {e: r["estimators"][est]["truth"] for e, r in _reports(local_batch).items()}
        assert len(set(truth.values())) == 1  # every log's default truth is the same source
        delays = rows[rows.truth == next(iter(truth.values()))].delay_ms.dropna().to_numpy()
        pooled = local_batch.summary["overall"]["estimators"][est]["touchdown"]
        assert pooled["count"] == delays.size
        assert pooled["delay_ms"]["mean"] == pytest.approx(delays.mean(), abs=1e-3)
        assert pooled["delay_ms"]["std"] == pytest.approx(delays.std(ddof=1), abs=1e-3)


def test_progress_is_one_line_per_log_with_a_running_count(local_batch: Batch) -> None:
    lines = [ln for ln in local_batch.output.splitlines() if ln.startswith("[")]
    assert len(lines) == 5
    assert lines[-1].startswith("[5/5, 1 failed]")


def test_a_rerun_skips_what_is_up_to_date_and_force_recomputes(
    local_batch: Batch, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    first = run_batch(local_batch.logs, out, "-e", "gm")
    stamp = {n: (out / n / "report.json").stat().st_mtime_ns for n in NAMES - {"u_broken"}}
    again = run_batch(local_batch.logs, out, "-e", "gm")
    assert first.summary["timing"]["analysed"] == 4
    assert again.summary["timing"]["skipped"] == 4 and again.summary["timing"]["analysed"] == 0
    assert again.summary["timing"]["failed"] == 1  # a failed log is tried again
    assert "up to date, skipped" in again.output
    assert {n: (out / n / "report.json").stat().st_mtime_ns for n in stamp} == stamp
    for key in ("overall", "robots"):
        assert again.summary[key] == first.summary[key]
    changed = run_batch(local_batch.logs, out, "-e", "gm", "--set", "estimators.gm.threshold_on=50")
    assert changed.summary["timing"]["analysed"] == 4  # another configuration: recomputed
    forced = run_batch(
        local_batch.logs, out, "-e", "gm", "--set", "estimators.gm.threshold_on=50", "--force", "-q"
    )
    assert forced.summary["timing"]["analysed"] == 4
    assert not [ln for ln in forced.output.splitlines() if ln.startswith("[")]  # --quiet
    (out / "trot_anymal_b" / "report.json").write_text("{ damaged")
    repaired = run_batch(
        local_batch.logs, out, "-e", "gm", "--set", "estimators.gm.threshold_on=50"
    )
    status = {e["name"]: e["status"] for e in repaired.summary["logs"]}
    assert status["trot_anymal_b"] == "analysed"  # an unreadable report is computed again
    assert repaired.summary["timing"]["skipped"] == 3


def test_compare_reads_fleet_summaries(local_batch: Batch, tmp_path: Path) -> None:
    other = run_batch(
        local_batch.logs,
        tmp_path / "stiff",
        "--label",
        "stiff",
        "--set",
        "estimators.gm.threshold_on=60",
    )
    result = runner.invoke(app, ["compare", str(local_batch.out), str(other.out / "fleet.json")])
    assert result.exit_code == 0, result.output
    assert "| gm (out-local) |" in result.output and "| gm (stiff) |" in result.output
    assert "| touch-down delay [ms] | all | anymal_b | rail_leg |" in result.output
    assert "F1 of prob per log, out-local -> stiff" in result.output
    loaded = other.summary["overall"]["estimators"]["gm"]
    assert f"{loaded['samples']['f1']:.3f}" in result.output
    csv = runner.invoke(app, ["compare", str(local_batch.out), str(other.out), "--format", "csv"])
    table = pd.read_csv(__import__("io").StringIO(csv.output))
    assert set(table.row) == {"prob (out-local)", "prob (stiff)", "gm (out-local)", "gm (stiff)"}


def test_compare_does_not_mix_fleets_and_reports(local_batch: Batch) -> None:
    report = local_batch.out / "trot_anymal_b" / "report.json"
    load_report(report)
    result = runner.invoke(app, ["compare", str(local_batch.out), str(report)])
    assert result.exit_code == 2
    assert "not a fleet summary" in result.output


ANALYSIS_LIBRARIES = frozenset({"matplotlib", "pandas", "pinocchio", "pyarrow", "scipy"})
"""What analysing a log imports; the driver and a skipped log need none of it."""

_DRIVER_PROBE = """
import json, sys
from pathlib import Path
from contactlog.fleet.batch import FleetOptions, plan_batch
from contactlog.fleet.files import write_fleet
from contactlog.fleet.summary import build_summary
from contactlog.fleet.task import run_task
logs, out, fleet = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[4])
options = FleetOptions(end=float(sys.argv[3]), figures=False)
tasks = [t for t in plan_batch([logs], out, options) if t.name != "u_broken"]
entries = [run_task(t) for t in tasks]
summary = build_summary(entries, options.estimators, label=None, wall_s=1.0, engine="local", jobs=1)
write_fleet(fleet, summary)  # the driver's last step, beside the shared batch's own
print(json.dumps({"status": sorted({e.status for e in entries}),
                  "modules": sorted({m.split(".")[0] for m in sys.modules})}))
"""


def test_the_driver_and_a_skipped_log_import_no_analysis_library(
    local_batch: Batch, tmp_path: Path
) -> None:
    import subprocess
    import sys

    from .conftest import END_S

    proc = subprocess.run(
        [sys.executable, "-c", _DRIVER_PROBE, str(local_batch.logs), str(local_batch.out), END_S,
         str(tmp_path)],
        capture_output=True, text=True, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    found = json.loads(proc.stdout.splitlines()[-1])
    assert found["status"] == ["skipped"]  # every log up to date: nothing was analysed
    assert set(found["modules"]) & ANALYSIS_LIBRARIES == set()
    assert (tmp_path / "fleet.json").is_file()


def test_the_batch_command_imports_no_analysis_library_in_the_driver(
    local_batch: Batch, tmp_path: Path, cli_modules: Any
) -> None:
    """The driver starts the workers' server before anything slow, and needs none of the
    analysis itself (the workers import it)."""
    from .conftest import BATCH_ARGS

    out = tmp_path / "out"
    modules, proc = cli_modules(
        "analyze", str(local_batch.logs), "--out", str(out), *BATCH_ARGS, "-e", "gm"
    )
    assert proc.returncode == 1, proc.stderr  # the broken log fails; the others are analysed
    assert "1 of 5 logs failed" in proc.stdout + proc.stderr
    assert modules & ANALYSIS_LIBRARIES == set()
