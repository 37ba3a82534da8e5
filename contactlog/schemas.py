"""The JSON Schemas in schemas/ (config, report, fleet): `--check` in CI, `--write` to refresh.

Run: `python -m contactlog.schemas --check` (exit 1 naming each stale file) or `--write`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from contactlog.config import SCHEMA_PATH as CONFIG_SCHEMA_PATH
from contactlog.config import check_schema_current, write_schema
from contactlog.fleet.schema import FLEET_SCHEMA_PATH, check_fleet_schema, write_fleet_schema
from contactlog.report.schema import (
    REPORT_SCHEMA_PATH,
    check_report_schema,
    write_report_schema,
)

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Check or regenerate schemas/config.schema.json, report.schema.json, fleet.schema.json."""
    parser = argparse.ArgumentParser(prog="python -m contactlog.schemas")
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--check", action="store_true", help="fail if a schema file is stale")
    group.add_argument("--write", action="store_true", help="regenerate the schema files")
    args = parser.parse_args(argv)
    if args.write:
        print(f"wrote {write_schema()}")
        print(f"wrote {write_report_schema()}")
        print(f"wrote {write_fleet_schema()}")
        return 0
    stale = [
        str(path)
        for path, current in (
            (CONFIG_SCHEMA_PATH, check_schema_current()),
            (REPORT_SCHEMA_PATH, check_report_schema()),
            (FLEET_SCHEMA_PATH, check_fleet_schema()),
        )
        if not current
    ]
    for path in stale:
        print(f"{path}: stale or missing; run `python -m contactlog.schemas --write`",
              file=sys.stderr)
    if not stale:
        print("schemas: current")
    return 1 if stale else 0


if __name__ == "__main__":
    raise SystemExit(main())
