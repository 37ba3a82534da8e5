"""The JSON Schema of fleet.json, generated from `FleetSummary`; checked in CI.

`python -m contactlog.schemas --write` regenerates schemas/fleet.schema.json, `--check` fails
when it is stale.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from contactlog.fleet.model import FleetSummary
from contactlog.report.atomic import atomic_write_text

__all__ = ["FLEET_SCHEMA_PATH", "check_fleet_schema", "fleet_schema_text", "write_fleet_schema"]

FLEET_SCHEMA_PATH = Path(__file__).resolve().parents[2] / "schemas" / "fleet.schema.json"
SCHEMA_ID = "https://contactlog.invalid/schemas/fleet.schema.json"


def fleet_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of fleet.json."""
    schema = FleetSummary.model_json_schema(mode="serialization")
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": SCHEMA_ID, **schema}


def fleet_schema_text() -> str:
    """The schema as the checked-in file's exact text."""
    return json.dumps(fleet_schema(), indent=2, sort_keys=True) + "\n"


def write_fleet_schema(path: str | Path = FLEET_SCHEMA_PATH) -> Path:
    """Regenerate the schema file; returns its path."""
    return atomic_write_text(path, fleet_schema_text())


def check_fleet_schema(path: str | Path = FLEET_SCHEMA_PATH) -> bool:
    """True if the schema file exists and matches the model."""
    p = Path(path)
    return p.is_file() and p.read_text(encoding="utf-8") == fleet_schema_text()
