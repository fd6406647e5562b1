from __future__ import annotations

import pytest

from pgm import SpecError, Variable


def test_variable_keeps_its_values_in_order():
    v = Variable("d", [8.0, 2.0])
    assert v.values == (8.0, 2.0) and v.size == 2
    assert v.index(2.0) == 1
    assert v.index(2) == 1


@pytest.mark.parametrize(
    ("name", "values", "match"),
    [
        ("", [1], "non-empty string"),
        ("x", [], "empty domain"),
        ("x", [1, 1], "duplicate values"),
        ("x", "abc", "must be a list"),
        ("x", [1, None], "not a number or string"),
        ("x", [1, True], "not a number or string"),
        ("x", [float("nan")], "not finite"),
    ],
    ids=["empty-name", "empty-domain", "duplicates", "string", "none", "bool", "nan"],
)
def test_bad_variables_are_rejected(name, values, match):
    with pytest.raises(SpecError, match=match):
        Variable(name, values)


def test_index_of_a_missing_value_names_the_variable():
    with pytest.raises(SpecError, match=r"variable 'h': 0.3 is not one of"):
        Variable("h", [0.12, 0.16]).index(0.3)
