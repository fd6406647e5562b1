from __future__ import annotations

import numpy as np
import pytest

from pgm import SpecError, TabularFactor


def test_table_answers_per_assignment_and_per_context_row():
    f = TabularFactor("t", ["a", "b"], [[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]]).bind([2, 3])
    np.testing.assert_array_equal(
        f.log_potentials(np.array([[1, 2], [0, 1]]), np.zeros((2, 0))), [5.0, 1.0]
    )
    assert f.table(np.zeros((4, 0))).shape == (4, 2, 3)


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ([[0.0, float("nan")]], "NaN or inf"),
        ([[0.0, float("inf")]], "NaN or inf"),
        ([0.0, 1.0], "1 dimensions"),
        ([[0.0, 1.0], [2.0]], "nested list"),
    ],
    ids=["nan", "inf", "wrong-ndim", "ragged"],
)
def test_bad_tables_are_rejected(table, match):
    with pytest.raises(SpecError, match=match):
        TabularFactor("t", ["a", "b"], table)


def test_wrong_shape_names_the_factor_and_the_sizes():
    with pytest.raises(SpecError, match=r"factor 't': log_potential has shape \[2, 2\].*\[2, 3\]"):
        TabularFactor("t", ["a", "b"], np.zeros((2, 2))).bind([2, 3])


def test_tables_take_no_context():
    with pytest.raises(SpecError, match="take no context"):
        TabularFactor("t", ["a"], [0.0], context=["E"])
