"""The JSON Schema of report.json, generated from the pydantic model, and its currency check.

Run `python -m contactlog.report.schema --write` after changing contactlog/report/model.py;
`--check` exits 1 if schemas/report.schema.json is out of date.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from contactlog.report.atomic import atomic_write_text
from contactlog.report.model import Report

__all__ = [
    "REPORT_SCHEMA_PATH",
    "check_report_schema",
    "main",
    "report_schema",
    "report_schema_text",
    "write_report_schema",
]

REPORT_SCHEMA_PATH = Path(__file__).resolve().parents[2] / "schemas" / "report.schema.json"
SCHEMA_ID = "https://contactlog.invalid/schemas/report.schema.json"


def report_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of report.json."""
    schema = Report.model_json_schema(mode="serialization")
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": SCHEMA_ID,
        **schema,
    }


def report_schema_text() -> str:
    """The schema as the checked-in file's exact text."""
    return json.dumps(report_schema(), indent=2, sort_keys=True) + "\n"


def write_report_schema(path: str | Path = REPORT_SCHEMA_PATH) -> Path:
    """Regenerate the schema file; returns its path."""
    return atomic_write_text(path, report_schema_text())


def check_report_schema(path: str | Path = REPORT_SCHEMA_PATH) -> bool:
    """True if the schema file exists and matches the model."""
    p = Path(path)
    return p.is_file() and p.read_text(encoding="utf-8") == report_schema_text()


def main(argv: Sequence[str] | None = None) -> int:
    """`--check`: exit 1 if the schema file is stale; `--write`: regenerate it."""
    parser = argparse.ArgumentParser(prog="python -m contactlog.report.schema")
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--check", action="store_true", help="fail if the schema is stale")
    group.add_argument("--write", action="store_true", help="regenerate the schema file")
    parser.add_argument("--path", type=Path, default=REPORT_SCHEMA_PATH)
    args = parser.parse_args(argv)
    if args.write:
        print(f"wrote {write_report_schema(args.path)}")
        return 0
    if check_report_schema(args.path):
        print(f"{args.path}: current")
        return 0
    print(
        f"{args.path}: stale or missing; run `python -m contactlog.report.schema --write`",
        file=sys.stderr,
    )
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
