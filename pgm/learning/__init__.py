"""Learning the tables of a factor graph from data, and sampling data from a graph.

| function        | what                                                            |
|-----------------|-----------------------------------------------------------------|
| `sample_data`   | ``n`` seeded samples (ancestral for a BN, exact otherwise)      |
| `fit_mle`       | maximum likelihood with a Dirichlet pseudo-count, complete data |
| `fit_em`        | EM with missing values (NaN / -1) and hidden variables          |
| `log_likelihood`| the data's log-likelihood under a graph                         |
| `kl_divergence` | exact KL(p ‖ q) between two graphs of one structure             |

Data: value indices ``(N, num_variables)`` in the graph's variable order, or a mapping
name → column (:mod:`pgm.learning.data`).
"""

from __future__ import annotations

from pgm.learning.data import MISSING, as_matrix
from pgm.learning.em import fit_em
from pgm.learning.metrics import kl_divergence, log_likelihood
from pgm.learning.mle import Fit, fit_mle
from pgm.learning.sampling import sample_data

__all__ = [
    "MISSING",
    "Fit",
    "as_matrix",
    "fit_em",
    "fit_mle",
    "kl_divergence",
    "log_likelihood",
    "sample_data",
]
