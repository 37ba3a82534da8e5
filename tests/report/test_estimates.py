"""estimates.parquet: one row per sample and foot with every signal, nulls where absent."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from contactlog.errors import DataError
from contactlog.estimators.result import ContactEstimate
from contactlog.report.estimates import estimates_table, write_estimates_parquet


def test_table_layout_and_values(case: Any, tmp_path: Path) -> None:
    valid = np.ones(case.t.size, dtype=bool)
    valid[10] = False
    path = write_estimates_parquet(
        tmp_path / "estimates.parquet", case.estimates, case.truth, valid
    )
    table = pq.read_table(path)
    assert table.num_rows == 800 * 2
    names = table.column_names
    for col in (
        "step",
        "t",
        "foot",
        "valid",
        "truth",
        "truth/forces",
        "truth/simulator",
        "prob/probability",
        "prob/contact",
        "prob/term/dynamics",
        "prob/term/differential",
        "prob/term/kinematics",
        "prob/transition_from_contact",
        "prob/transition_from_air",
        "prob/force/z",
        "gm/probability",
        "gm/contact",
        "gm/force/z",
    ):
        assert col in names
    assert "gm/term/dynamics" not in names
    df = table.to_pandas()
    lf = df[df["foot"] == "LF_FOOT"].reset_index(drop=True)
    rh = df[df["foot"] == "RH_FOOT"].reset_index(drop=True)
    assert lf["step"].tolist() == list(range(800))
    assert np.allclose(lf["t"], case.t)
    assert lf["truth"].astype(bool).tolist() == case.truth.labels["forces"].contact[:, 0].tolist()
    assert rh["truth/simulator"].astype(bool).tolist() == (
        case.truth.labels["simulator"].contact[:, 1].tolist()
    )
    assert np.allclose(lf["prob/probability"], case.estimates[0].probability[:, 0])
    assert np.allclose(rh["gm/force/z"], case.estimates[1].force[:, 1, 2])
    assert not bool(lf.loc[10, "valid"])
    assert bool(lf.loc[11, "valid"])


def test_feet_an_estimator_lacks_are_null(case: Any) -> None:
    prob = case.estimates[0]
    one = ContactEstimate("one", ("LF_FOOT",), prob.t, prob.probability[:, :1], prob.contact[:, :1])
    table = estimates_table([prob, one])
    df = table.to_pandas()
    rh = df[df["foot"] == "RH_FOOT"]
    assert rh["one/probability"].isna().all()
    assert df[df["foot"] == "LF_FOOT"]["one/probability"].notna().all()
    assert "truth" not in table.column_names


def test_mismatched_lengths_and_empty_input_raise(case: Any) -> None:
    prob = case.estimates[0]
    short = ContactEstimate("s", prob.feet, prob.t[:-1], prob.probability[:-1], prob.contact[:-1])
    with pytest.raises(DataError, match="samples"):
        estimates_table([prob, short])
    with pytest.raises(DataError, match="no estimates"):
        estimates_table([])


@pytest.mark.parametrize(
    "values",
    [
        np.array([0.5, -1.0, np.nan, 3.0, 7.25, 0.0, 1e-300, -2.0, 9.0]),
        np.array([3, -1, 0, 2**40, 5, 6, 7, 8, 9], dtype=np.int64),
        np.array([True, False, True, True, False, False, True, False, True]),
    ],
)
def test_columns_from_buffers_equal_pyarrow_arrays(values: np.ndarray) -> None:
    import pyarrow as pa

    from contactlog.report.estimates import _column

    present = np.array([True, True, False, True, True, True, True, False, True])
    assert _column(values, present).equals(pa.array(values, mask=~present))
    whole = _column(values)
    assert whole.type == pa.array(values).type and whole.null_count == 0
    np.testing.assert_array_equal(whole.to_numpy(zero_copy_only=False), values)  # NaN stays
    assert _column(values, np.ones(values.size, dtype=bool)).null_count == 0


def test_repeated_strings_equal_a_tiled_string_column() -> None:
    import pyarrow as pa

    from contactlog.report.estimates import _repeated_strings

    feet = ["LF", "RF", "LH_FOOT", "rh", "é"]
    got = _repeated_strings(feet, 3)
    assert got.equals(pa.array(feet * 3, type=pa.string()))
