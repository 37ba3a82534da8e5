"""CSV cells of report numbers."""

from __future__ import annotations

from contactlog.report.cells import event_cells, number_cell
from contactlog.report.model import DelayBlock, EventBlock


def test_number_cell_keeps_integers_and_rounds_floats() -> None:
    assert number_cell(None, 6) == ""
    assert number_cell(3, 6) == "3"
    assert number_cell(1.0 / 3.0, 6) == "0.333333"
    assert number_cell(1.0 / 3.0, 10) == "0.3333333333"


def test_event_cells_pick_the_fields_in_order() -> None:
    delays = DelayBlock(mean=1.5, std=0.5, median=1.0, p95=2.0, max=2.5, min=0.25)
    e = EventBlock(count=4, labelled=5, unmatched=1, delay_ms=delays)
    assert event_cells(e, ("count", "unmatched"), ("min", "p95"), 6) == ["4", "1", "0.25", "2"]
    assert event_cells(None, ("count",), ("mean", "max"), 6) == ["", "", ""]
