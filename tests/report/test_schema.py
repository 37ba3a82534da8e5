"""The checked-in report schema is generated from the model and current."""

from __future__ import annotations

import json
from pathlib import Path

from contactlog.report.schema import (
    REPORT_SCHEMA_PATH,
    check_report_schema,
    main,
    report_schema_text,
)


def test_checked_in_schema_is_current() -> None:
    assert REPORT_SCHEMA_PATH.is_file()
    assert check_report_schema()


def test_check_detects_a_stale_file_and_write_fixes_it(tmp_path: Path) -> None:
    path = tmp_path / "report.schema.json"
    assert main(["--check", "--path", str(path)]) == 1
    path.write_text("{}\n")
    assert not check_report_schema(path)
    assert main(["--write", "--path", str(path)]) == 0
    assert main(["--check", "--path", str(path)]) == 0
    schema = json.loads(path.read_text())
    assert schema["title"] == "Report"
    assert "estimators" in schema["required"]
    assert report_schema_text().endswith("\n")
