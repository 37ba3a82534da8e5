"""The lazily imported public API of the `contactlog` package."""

from __future__ import annotations

from pathlib import Path

import pytest

import contactlog

SAMPLE = Path(__file__).resolve().parents[1] / "sample_logs" / "rail_leg_hop.csv"


def test_every_public_name_resolves() -> None:
    for name in contactlog.__all__:
        assert getattr(contactlog, name) is not None


def test_unknown_attribute_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = contactlog.nope


def test_analyze_log_on_the_bundled_rail_leg_hop() -> None:
    analysis = contactlog.analyze_log(SAMPLE, estimators=("prob",))
    (estimate,) = analysis.estimates
    assert estimate.probability.shape == (4000, 1)
    assert analysis.evaluations["prob"][0].touchdown.count > 10


def test_ray_is_an_optional_extra_not_a_core_dependency() -> None:
    import tomllib
    from pathlib import Path

    project = tomllib.loads(
        (Path(__file__).resolve().parents[1] / "pyproject.toml").read_text()
    )["project"]
    assert not any(dep.split(">")[0].split("[")[0].strip() == "ray"
                   for dep in project["dependencies"])
    assert any(dep.startswith("ray") for dep in project["optional-dependencies"]["ray"])
