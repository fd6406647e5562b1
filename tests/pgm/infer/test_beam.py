from __future__ import annotations

import numpy as np
import pytest

from pgm import infer


def test_full_width_beam_equals_enumerate(graph_case):
    graph, context, _ = graph_case
    want = infer(graph, context, 5, "enumerate")
    got = infer(graph, context, 5, "beam", width=graph.joint_size)
    np.testing.assert_array_equal(got.indices, want.indices)
    np.testing.assert_allclose(got.log_potentials, want.log_potentials, atol=1e-6, rtol=0)


@pytest.mark.parametrize("width", [1, 4], ids=lambda w: f"width{w}")
def test_narrow_beam_never_beats_exact(graph_case, width):
    graph, context, _ = graph_case
    best = infer(graph, context, 1, "exact").log_potentials[0]
    got = infer(graph, context, 1, "beam", width=width)
    assert got.log_potentials[0] <= best + 1e-9


def test_beam_rejects_a_bad_width():
    from pgm import SpecError, make_backend

    with pytest.raises(SpecError, match="width"):
        make_backend("beam", width=0)
