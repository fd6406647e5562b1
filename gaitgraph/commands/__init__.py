"""Sub-commands of the ``gaitgraph`` console script, one module per area.

Modules here import the libraries lazily (inside the command functions) so that
``gaitgraph --help`` stays fast and does not load torch or pybullet.
"""
