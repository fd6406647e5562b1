from __future__ import annotations

import numpy as np
import pytest

from pgm import Context, SpecError


def test_point_is_one_particle_of_weight_one():
    ctx = Context.point({"E": 0.02, "B": -0.5})
    assert ctx.num_particles == 1
    np.testing.assert_array_equal(ctx.matrix(["B", "E"]), [[-0.5, 0.02]])
    np.testing.assert_array_equal(ctx.weights, [1.0])


def test_particle_weights_are_normalised():
    ctx = Context.particles({"E": [0.0, 0.1, 0.2]}, [1.0, 1.0, 2.0])
    np.testing.assert_allclose(ctx.weights, [0.25, 0.25, 0.5])
    np.testing.assert_allclose(Context.particles({"E": [0, 1]}).weights, [0.5, 0.5])


@pytest.mark.parametrize(
    ("values", "weights", "match"),
    [
        ({"E": [0.0, 1.0], "B": [0.0]}, None, "particles"),
        ({"E": [0.0, float("inf")]}, None, "finite"),
        ({"E": []}, None, "no particle"),
        ({"E": [0.0, 1.0]}, [1.0], "2 particles"),
        ({"E": [0.0, 1.0]}, [1.0, -1.0], "non-negative"),
        ({"E": [0.0, 1.0]}, [0.0, 0.0], "not all zero"),
        ({"E": ["a"]}, None, "numbers"),
    ],
    ids=["lengths", "inf", "empty", "weight-count", "negative", "all-zero", "text"],
)
def test_bad_particles_are_rejected(values, weights, match):
    with pytest.raises(SpecError, match=match):
        Context.particles(values, weights)
