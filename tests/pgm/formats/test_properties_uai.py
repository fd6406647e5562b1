"""UAI write -> read is the identity on random small graphs (issue 22)."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from pgm_strategies import small_graphs

from pgm.formats import format_uai, parse_uai


@given(small_graphs())
def test_uai_write_then_read_is_the_identity(graph):
    text = format_uai(graph)
    back = parse_uai(text)
    # UAI holds no names: variables come back as x0 ..., values 0 ...; the rest is kept
    assert back.sizes == graph.sizes
    assert len(back.factors) == len(graph.factors)
    for mine, theirs in zip(graph.factors, back.factors):
        assert [f"x{graph.variable_index(v)}" for v in mine.scope] == list(theirs.scope)
        np.testing.assert_allclose(theirs.log_potential, mine.log_potential, rtol=1e-15, atol=0)
    assert format_uai(back) == text  # and writing it again gives the same file
