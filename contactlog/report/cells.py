"""CSV cells of report numbers, shared by the comparison tables and the fleet tables."""

from __future__ import annotations

from collections.abc import Sequence

from contactlog.report.model import EventBlock

__all__ = ["event_cells", "number_cell"]


def number_cell(x: float | None, digits: int) -> str:
    """`x` as a CSV cell: empty for None, integers as they are, floats to `digits` digits."""
    return "" if x is None else (str(x) if isinstance(x, int) else f"{x:.{digits}g}")


def event_cells(
    e: EventBlock | None, counts: Sequence[str], delays: Sequence[str], digits: int
) -> list[str]:
    """The `counts` fields of `e` (e.g. "count", "labelled") then its `delays` statistics (e.g.
    "mean", "p95"), as CSV cells; all empty without `e`."""
    if e is None:
        return [""] * (len(counts) + len(delays))
    return [*(str(getattr(e, name)) for name in counts),
            *(number_cell(getattr(e.delay_ms, name), digits) for name in delays)]
