from __future__ import annotations

import numpy as np

from pgm import FactorGraph, NeuralFactor, TabularFactor, Variable, draw_png, to_dot


def _graph():
    return FactorGraph(
        [Variable("a", [0, 1]), Variable("b", [0, 1, 2])],
        [
            TabularFactor("ab", ["a", "b"], np.zeros((2, 3))),
            NeuralFactor("nb", ["b"], context=["E"], hidden=[3]),
        ],
        contexts=["E"],
    )


def test_dot_lists_every_node_and_edge():
    dot = to_dot(_graph())
    assert dot.startswith("graph factor_graph {") and dot.rstrip().endswith("}")
    for line in ['"var:a"', '"var:b"', '"fac:ab"', '"fac:nb"', '"ctx:E"']:
        assert line in dot
    assert '"fac:ab" -- "var:a";' in dot and '"fac:ab" -- "var:b";' in dot
    assert '"ctx:E" -- "fac:nb" [style=dashed];' in dot
    assert dot.count(" -- ") == 4


def test_png_is_written(tmp_path):
    import matplotlib

    backend = matplotlib.get_backend()
    out = draw_png(_graph(), tmp_path / "g.png")
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 2000
    assert matplotlib.get_backend() == backend  # no global backend switch
