"""Per-foot figures: the panels exist, the truth is shaded, and PNG files are written."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from contactlog.errors import DataError
from contactlog.report.plots import figure_name, plot_foot, write_figures


def test_panels_like_the_papers_figures(case: Any) -> None:
    fig = plot_foot("LF_FOOT", case.estimates, case.truth.default)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == [
        "fused estimate",
        "measurement\nmodels",
        "T(F | N)",
        "T(N | F)",
        "estimated\nforce z [N]",
    ]
    legend = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert {"dynamics", "differential", "kinematics"} <= set(legend)
    assert "ground truth contact" in legend
    assert fig.axes[0].get_title() == "LF_FOOT (truth: forces)"


def test_deterministic_estimate_gets_only_its_panels(case: Any) -> None:
    fig = plot_foot("RH_FOOT", case.estimates[1:], None)
    assert [ax.get_ylabel() for ax in fig.axes] == ["fused estimate", "estimated\nforce z [N]"]


def test_write_figures_one_png_per_foot(case: Any, tmp_path: Path) -> None:
    paths = write_figures(tmp_path, case.estimates, case.truth.default, t_range=(0.2, 1.0), dpi=40)
    assert [p.name for p in paths] == ["contact_LF_FOOT.png", "contact_RH_FOOT.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths)


def test_bad_foot_or_range(case: Any) -> None:
    with pytest.raises(DataError, match="no estimate has foot"):
        plot_foot("XX", case.estimates)
    with pytest.raises(DataError, match="no samples"):
        plot_foot("LF_FOOT", case.estimates, t_range=(50.0, 60.0))
    assert figure_name("leg/1 foot") == "contact_leg_1_foot.png"
