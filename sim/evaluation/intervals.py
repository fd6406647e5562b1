"""95 % confidence intervals for the benchmark's cells (SPEC §6.11).

* Success rates: the **Wilson score interval** for k successes in n episodes,
  (p̂ + z²/2n ± z·sqrt(p̂(1 − p̂)/n + z²/4n²)) / (1 + z²/n), z = Φ⁻¹(0.975). Unlike the
  normal approximation it stays inside [0, 1] and is not empty at 0 or n successes,
  which are common here.
* Means (crosstrack, cost of transport, ...): the **percentile bootstrap**, the 2.5 % and
  97.5 % quantiles of the means of ``resamples`` resamples drawn with replacement by a
  seeded ``numpy.random.Generator`` (the same seed gives the same interval).
* **One bootstrap per set of records**: :func:`bootstrap_records` seeds the bootstrap of a
  mean over episode records with :func:`record_set_seed`, a hash of the sorted episode
  keys of the records the mean is over, so the same records give the same interval in
  every table (a cell of Table I and the same cell's row of the benchmark).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable, Mapping
from statistics import NormalDist

import numpy as np

__all__ = [
    "EPISODE_KEY_FIELDS",
    "Interval",
    "bootstrap_mean",
    "bootstrap_records",
    "record_set_seed",
    "wilson",
]

#: the record fields that name an episode (``variant`` and ``condition`` when present)
EPISODE_KEY_FIELDS = ("controller", "variant", "path", "terrain", "condition", "seed")


class Interval(tuple):
    """(estimate, low, high); NaN for an interval over no data."""

    __slots__ = ()

    def __new__(cls, estimate: float, low: float, high: float) -> Interval:
        return super().__new__(cls, (float(estimate), float(low), float(high)))

    @property
    def estimate(self) -> float:
        return self[0]

    @property
    def low(self) -> float:
        return self[1]

    @property
    def high(self) -> float:
        return self[2]


def _z(level: float) -> float:
    if not (isinstance(level, float) and 0.0 < level < 1.0):
        raise ValueError(f"level: expected a float in (0, 1), got {level!r}")
    return NormalDist().inv_cdf(0.5 + level / 2)


def wilson(successes: int, trials: int, level: float = 0.95) -> Interval:
    """Wilson score interval of a binomial proportion: (k/n, low, high)."""
    for name, value in (("successes", successes), ("trials", trials)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ValueError(f"{name}: expected an int >= 0, got {value!r}")
    if successes > trials:
        raise ValueError(f"successes: expected <= trials ({trials}), got {successes}")
    if trials == 0:
        return Interval(math.nan, math.nan, math.nan)
    z = _z(level)
    n, p = float(trials), successes / trials
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    # at k = 0 or k = n one bound is exactly 0 or 1 (rounding would leave 1e-17)
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return Interval(p, low, high)


def bootstrap_mean(values, seed: int, level: float = 0.95, resamples: int = 10_000) -> Interval:
    """Percentile-bootstrap interval of the mean of ``values`` (1-D): (mean, low, high).

    None and NaN entries are left out (an undefined metric, e.g. the cost of transport of
    a robot that did not move); no values left gives NaNs.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected an int >= 0, got {seed!r}")
    if not (isinstance(resamples, int) and resamples >= 100):
        raise ValueError(f"resamples: expected an int >= 100, got {resamples!r}")
    _z(level)
    data = np.array([np.nan if v is None else v for v in values], dtype=float).reshape(-1)
    data = data[np.isfinite(data)]
    if len(data) == 0:
        return Interval(math.nan, math.nan, math.nan)
    rng = np.random.default_rng(seed)
    means = data[rng.integers(0, len(data), size=(resamples, len(data)))].mean(axis=1)
    alpha = (1 - level) / 2
    low, high = np.quantile(means, [alpha, 1 - alpha])
    return Interval(float(data.mean()), float(low), float(high))


def _key(record: Mapping) -> list[str]:
    return [str(record.get(name, "")) for name in EPISODE_KEY_FIELDS]


def record_set_seed(records: Iterable[Mapping]) -> int:
    """Bootstrap seed of a set of episode records: the first 4 bytes of the sha256 of the
    sorted episode keys (:data:`EPISODE_KEY_FIELDS`) as JSON, an int in [0, 2**32). The
    order of ``records`` does not matter; the same records give the same seed."""
    keys = sorted(_key(r) for r in records)
    digest = hashlib.sha256(json.dumps(keys, separators=(",", ":")).encode()).digest()
    return int.from_bytes(digest[:4], "big")


def bootstrap_records(
    records: Iterable[Mapping], metric: str, level: float = 0.95, resamples: int = 10_000
) -> Interval:
    """:func:`bootstrap_mean` of ``record[metric]`` over the records where it is defined
    (not None, finite), in the order of their keys, seeded by :func:`record_set_seed` of
    those records: the same records in any order give the same interval."""
    kept = []
    for rec in records:
        value = rec.get(metric)
        if value is not None and math.isfinite(float(value)):
            kept.append(rec)
    if not kept:
        return Interval(math.nan, math.nan, math.nan)
    # in key order: the resamples index the values, so their order must not matter either
    kept.sort(key=_key)
    values = [float(r[metric]) for r in kept]
    return bootstrap_mean(values, record_set_seed(kept), level=level, resamples=resamples)
