"""report.md and the compact terminal table, both rendered from a `Report`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from contactlog.report.atomic import atomic_write_text
from contactlog.report.model import EventBlock, Report, SamplesBlock

__all__ = [
    "blind_term_warnings",
    "calibration_summary",
    "fmt_delay",
    "render_markdown",
    "summary_table",
    "write_markdown",
]


def _g(x: object) -> str:
    """A parameter value: 4 significant digits for floats."""
    return f"{x:.4g}" if isinstance(x, float) else str(x)


def _f(x: float | None, digits: int = 2) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def fmt_delay(e: EventBlock | None) -> str:
    """Mean ± std in ms, or "–" when nothing was matched."""
    if e is None or e.delay_ms.mean is None:
        return "–"
    return f"{e.delay_ms.mean:.2f} ± {_f(e.delay_ms.std)}"


def _grid(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out.extend("| " + " | ".join(r) + " |" for r in rows)
    return out


def _event_cells(e: EventBlock | None) -> list[str]:
    if e is None:
        return ["–"] * 5
    d = e.delay_ms
    return [
        f"{e.count}/{e.labelled}",
        fmt_delay(e),
        _f(d.median),
        _f(d.p95),
        _f(d.max),
    ]


def _sample_cells(s: SamplesBlock | None) -> list[str]:
    if s is None:
        return ["–"] * 4
    return [_f(s.accuracy, 3), _f(s.f1, 3), _f(s.brier, 4), _f(s.log_loss, 3)]


EVENT_HEADER = ["matched", "mean ± std", "median", "p95", "max"]


def render_markdown(report: Report) -> str:
    """The human-readable report."""
    log = report.log
    lines = [
        f"# contactlog report: {Path(log.path).name}",
        "",
        f"- log: `{log.path}` ({log.duration_s:.2f} s, {log.steps} samples, {log.rate_hz:.1f} Hz)",
        f"- contactlog {report.contactlog_version}"
        + (f", run label: {report.label}" if report.label else ""),
    ]
    gt = report.ground_truth
    if gt.available:
        lines.append(f"- ground truth: **{gt.default}**: {gt.sources[gt.default or '']}")
        lines.extend(
            f"- also evaluated against **{k}**: {v}"
            for k, v in gt.sources.items()
            if k != gt.default
        )
    lines.append("")
    if not report.evaluation.possible:
        lines += [f"**{report.evaluation.message}.**", ""]
    else:
        lines += ["## Summary", "", "Delays in ms (estimate minus label; negative = early).", ""]
        rows = []
        for name, est in report.estimators.items():
            rows.append(
                [
                    name,
                    fmt_delay(est.touchdown),
                    _f(est.touchdown.delay_ms.p95 if est.touchdown else None),
                    fmt_delay(est.takeoff),
                    str(est.failures if est.failures is not None else "–"),
                    str(est.missed if est.missed is not None else "–"),
                    *_sample_cells(est.samples),
                ]
            )
        lines += _grid(
            [
                "estimator",
                "touch-down",
                "TD p95",
                "take-off",
                "failures",
                "missed",
                "accuracy",
                "F1",
                "Brier",
                "log-loss",
            ],
            rows,
        )
        lines.append("")
        for name, est in report.estimators.items():
            if not est.evaluated:
                continue
            lines += [f"## {name}", "", f"Against **{est.truth}** ground truth.", ""]
            foot_rows = []
            for foot, fb in est.per_foot.items():
                foot_rows.append(
                    [
                        foot,
                        "touch-down",
                        *_event_cells(fb.touchdown),
                        str(fb.failures),
                        str(fb.missed),
                        *_sample_cells(fb.samples),
                    ]
                )
                foot_rows.append(
                    [foot, "take-off", *_event_cells(fb.takeoff), "", "", "", "", "", ""]
                )
            foot_rows.append(
                [
                    "all",
                    "touch-down",
                    *_event_cells(est.touchdown),
                    str(est.failures),
                    str(est.missed),
                    *_sample_cells(est.samples),
                ]
            )
            foot_rows.append(
                ["all", "take-off", *_event_cells(est.takeoff), "", "", "", "", "", ""]
            )
            lines += _grid(
                [
                    "foot",
                    "event",
                    *EVENT_HEADER,
                    "failures",
                    "missed",
                    "accuracy",
                    "F1",
                    "Brier",
                    "log-loss",
                ],
                foot_rows,
            )
            lines.append("")
            for src, sc in est.against.items():
                lines.append(
                    f"Against **{src}**: touch-down {fmt_delay(sc.touchdown)} ms "
                    f"({sc.touchdown.count}/{sc.touchdown.labelled}), take-off "
                    f"{fmt_delay(sc.takeoff)} ms ({sc.takeoff.count}/{sc.takeoff.labelled}), "
                    f"{sc.failures} failures, {sc.missed} missed, F1 {_f(sc.samples.f1, 3)}."
                )
                lines.append("")
    lines += ["## Estimators", ""]
    if report.scales:
        scales = ", ".join(f"{k} {_g(v)}" for k, v in report.scales.items() if v is not None)
        lines += [f"Robot scales on this log (the scaled defaults multiply these): {scales}.", ""]
    for name, est in report.estimators.items():
        lines.append(f"### {name} ({', '.join(est.feet)})")
        lines.append("")
        lines.extend(f"- note: {n}" for n in est.notes)
        if est.notes:
            lines.append("")
        rows = []
        for key, value in est.parameters.items():
            origin = est.parameter_sources.get(key)
            how = "" if origin is None else origin.source + (
                f": {origin.detail}" if origin.detail else ""
            )
            rows.append([key, _g(value), how])
        if rows:
            lines += _grid(["parameter", "value", "source"], rows)
        else:
            lines.append("Parameters: defaults.")
        lines.append("")
    lines += _calibration_lines(report)
    if report.evaluation.possible:
        lines += [
            "## Matching rule",
            "",
            report.evaluation.matching_rule[0].upper() + report.evaluation.matching_rule[1:],
            f"Window: {report.evaluation.window_before_s * 1e3:g} ms before the labelled event; "
            + (
                "after it, until the labelled phase ends."
                if report.evaluation.window_after_s is None
                else f"at most {report.evaluation.window_after_s * 1e3:g} ms after it."
            ),
            "",
        ]
    if report.notes:
        lines += ["## Notes", ""]
        lines.extend(f"- {n}" for n in report.notes)
        lines.append("")
    t = report.timing
    rtf = "" if t.realtime_factor is None else f", {t.realtime_factor:.1f}x real time"
    lines += [f"Analysis took {t.wall_s:.2f} s{rtf}.", ""]
    return "\n".join(lines)


def calibration_summary(report: Report) -> str:
    """One line on the calibration, for the terminal."""
    cal = report.calibration
    if cal is None or cal.mode == "off":
        return "calibration: off (scaled defaults and given values only)"
    if cal.mode == "file":
        return f"calibration: {len(cal.values)} values read from {cal.source}"
    part = "the whole log" if cal.until_s is None else f"its first {cal.until_s:g} s"
    took = report.timing.calibration_s
    return (f"calibration: {len(cal.values)} values found in {part} "
            f"({cal.confident_steps.get('contact', 0)} contact and "
            f"{cal.confident_steps.get('air', 0)} air foot-steps"
            + ("" if took is None else f", {took:.2f} s") + ")")


def _calibration_lines(report: Report) -> list[str]:
    """The report's calibration section."""
    cal = report.calibration
    if cal is None:
        return []
    lines = ["## Calibration", "", calibration_summary(report)[0].upper()
             + calibration_summary(report)[1:] + ".", ""]
    if cal.values:
        lines += _grid(["parameter", "value", "how"],
                       [[k, _g(v.value), v.detail] for k, v in cal.values.items()])
        lines.append("")
    lines.extend(f"- {n}" for n in cal.notes)
    if cal.notes:
        lines.append("")
    return lines


def write_markdown(path: str | Path, report: Report) -> Path:
    """Write report.md atomically; returns the path."""
    return atomic_write_text(path, render_markdown(report))


def summary_table(report: Report) -> str:
    """A compact plain-text table for the terminal (one line per estimator)."""
    if not report.evaluation.possible:
        names = ", ".join(report.estimators) or "none"
        return f"estimators: {names}\n{report.evaluation.message}"
    header = ["estimator", "touch-down ms", "take-off ms", "fail", "missed", "F1", "Brier"]
    rows = [header]
    for name, est in report.estimators.items():
        s = est.samples
        rows.append(
            [
                name,
                fmt_delay(est.touchdown),
                fmt_delay(est.takeoff),
                "–" if est.failures is None else str(est.failures),
                "–" if est.missed is None else str(est.missed),
                _f(None if s is None else s.f1, 3),
                _f(None if s is None else s.brier, 4),
            ]
        )
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    out = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    out.insert(1, "  ".join("-" * w for w in widths))
    out.append(f"(against {report.ground_truth.default} ground truth; mean ± std)")
    return "\n".join(out)


def blind_term_warnings(report: Report) -> list[str]:
    """One line per blind term of every estimator, for the terminal."""
    return [f"warning: {name}: {b.term} term blind on {100 * b.fraction:.0f} % of the log: "
            f"{b.reason}" for name, est in report.estimators.items() for b in est.blind_terms]
