"""gaitgraph: CPG parameter inference with factor graphs for path-following legged robots.

This package is the command-line interface and the evaluation protocols; the libraries
live in the sibling packages :mod:`pgm`, :mod:`cpg`, :mod:`sim` and :mod:`training`.
"""

__version__ = "0.1.0"
__all__ = ["__version__"]
