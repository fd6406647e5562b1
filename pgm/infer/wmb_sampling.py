"""Importance sampling with the weighted mini-bucket proposal: log Z with probabilistic bounds.

Liu, Fisher & Ihler (2015, "Probabilistic variational bounds for graphical models"):
the tightened bound of :func:`pgm.infer.wmb.wmb` defines a proposal that samples the
variables backwards along the elimination order, each from the mixture, with its
bucket's Hölder weights, of its mini-buckets' conditionals
``q_j(x_v | x_sep) = exp((B_j − m_j) / w_j)``, renormalised over the values that every
one of them gives mass (a value one of them excludes has ``f = 0`` below it, so the
support of ``f`` is kept and no sample is spent there). Then

- the importance weight ``f(x) / q(x)`` has mean **Z** (unbiased), and
- it is at most the bound ``U`` for every ``x`` (the weighted arithmetic mean of the
  conditionals is at least their weighted geometric mean, whose product telescopes to
  ``f(x) / U``, and renormalising only raises it), so the weights are bounded and
  finite-sample bounds hold.

From ``n`` weights with mean ``Ẑ`` this reports ``log Ẑ``, and a **lower bound on log
Z holding with probability at least** ``1 − delta``: the larger of Markov's
(``Z ≥ Ẑ · delta/2`` with probability ``1 − delta/2``) and the empirical Bernstein bound
(Maurer & Pontil 2009) on weights scaled into ``[0, 1]`` by ``U`` (at ``delta/2``), a
union bound over the two. The upper bound stays the deterministic ``U``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from pgm.errors import SpecError
from pgm.infer.wmb import WMBResult, conditional, forward_messages
from pgm.tables import LogTables, expand, logsumexp

__all__ = ["ISResult", "wmb_importance"]


@dataclass(frozen=True, eq=False)
class ISResult:
    """Importance-sampling estimate of log Z (nats).

    | field      | type  | meaning                                                    |
    |------------|-------|------------------------------------------------------------|
    | log_z      | float | log of the mean importance weight (Ẑ is unbiased for Z)    |
    | lower      | float | lower bound on log Z with probability ≥ ``confidence``     |
    | upper      | float | the mini-bucket bound (deterministic)                      |
    | confidence | float | ``1 − delta``                                              |
    | samples    | int   | weights drawn                                              |
    | zero       | int   | of which zero (the sample has no mass)                     |
    | ess        | float | effective sample size ``(Σ w)² / Σ w²``                    |
    | stopped    | str   | ``"samples"`` or ``"time_limit"``                          |
    """

    log_z: float
    lower: float
    upper: float
    confidence: float
    samples: int
    zero: int
    ess: float
    stopped: str

    def report(self) -> dict:
        """A JSON-able summary."""
        return dict(self.__dict__)


def _draw(tables: LogTables, bound: WMBResult, messages, n: int, rng) -> np.ndarray:
    """``n`` samples of the proposal → their log importance weights ``(n,)``."""
    sizes = tables.sizes
    nodes = bound.nodes
    x = np.zeros((len(sizes), n), dtype=np.intp)  # one contiguous row per variable
    log_q = np.zeros(n)
    dead = np.zeros(n, dtype=bool)
    rows = np.arange(n)
    for v, ids in zip(reversed(bound.order), reversed(bound.buckets)):
        if not ids:  # no table: uniform
            x[v] = rng.integers(sizes[v], size=n)
            log_q -= math.log(sizes[v])
            continue
        parts = []
        for j in ids:
            node = nodes[j]
            b = node.theta
            for c in node.children:
                b = b + expand(messages[c], nodes[c].sep, node.axes)
            axis = node.axes.index(v)
            lq = np.moveaxis(conditional(b, messages[j], axis, node.weight), axis, -1)
            if node.sep:  # the rows at the samples' separator values, by flat index
                flat = np.ravel_multi_index([x[a] for a in node.sep], lq.shape[:-1])
                parts.append(np.ascontiguousarray(lq).reshape(-1, sizes[v])[flat])
            else:
                parts.append(np.broadcast_to(lq, (n, sizes[v])))
        if len(parts) == 1:  # one mini-bucket: its conditional (-inf: excluded)
            mix = parts[0]
        else:
            comp = np.stack(parts)  # (mini-buckets, n, size)
            weights = np.array([nodes[j].weight for j in ids])
            mix = logsumexp(np.log(weights)[:, None, None] + comp, 0)  # (n, size)
            # a value some mini-bucket gives no mass has f = 0 below it: never drawn
            mix = np.where(np.all(np.isfinite(comp), axis=0), mix, -np.inf)
        top = mix.max(axis=1)
        empty = ~np.isfinite(top)  # no value left: this sample's weight is zero
        dead |= empty
        top = np.where(empty, 0.0, top)
        cum = np.exp(mix - top[:, None]).cumsum(axis=1)
        total = np.where(empty, 1.0, cum[:, -1])
        xv = np.minimum((cum < (rng.random(n) * total)[:, None]).sum(axis=1), sizes[v] - 1)
        x[v] = xv
        # the probability of the value drawn, renormalised exactly as it was drawn
        log_q += np.where(empty, 0.0, mix[rows, xv] - top - np.log(total))
    with np.errstate(invalid="ignore"):
        log_w = tables.score(x.T) - log_q  # score holds the constant tables
    return np.where(dead | ~np.isfinite(log_w), -np.inf, log_w)


def _lower(log_w: np.ndarray, upper: float, delta: float) -> float:
    n = log_w.size
    log_mean = float(logsumexp(log_w, 0)) - math.log(n)
    markov = log_mean + math.log(delta / 2)
    if n < 2:
        return markov
    s = np.exp(log_w - upper)  # in [0, 1] (the weights are at most the bound)
    mean, var = float(s.mean()), float(s.var(ddof=1))
    log_term = math.log(4 / delta)
    bernstein = mean - math.sqrt(2 * var * log_term / n) - 7 * log_term / (3 * (n - 1))
    return max(markov, upper + math.log(bernstein)) if bernstein > 0 else markov


def wmb_importance(
    tables: LogTables,
    bound: WMBResult,
    *,
    samples: int = 100_000,
    batch: int = 2048,
    seed: int = 0,
    time_limit: float | None = None,
    grace: float = 0.0,
    delta: float = 0.05,
) -> ISResult:
    """Estimate log Z by importance sampling with ``bound``'s proposal (``bound`` from
    :func:`pgm.infer.wmb.wmb` on the same ``tables``).

    Draws batches of ``batch``, ``2 batch``, ``4 batch``… (each batch recomputes the
    mini-buckets' tables once: larger batches share that cost) until ``samples`` are
    drawn or ``time_limit`` seconds would pass (checked before each batch from the last
    one's duration; at least one batch; while every weight drawn is zero, ``grace``
    seconds more); ``seed`` seeds the generator; ``delta`` the lower bound's failure
    probability.
    """
    for name, value in (("samples", samples), ("batch", batch)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise SpecError(f"wmb_importance: {name} must be a positive integer, got {value!r}")
    if not grace >= 0:
        raise SpecError(f"wmb_importance: grace must be a number of seconds ≥ 0, got {grace!r}")
    if not 0 < delta < 1:
        raise SpecError(f"wmb_importance: delta must be in (0, 1), got {delta!r}")
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    messages = forward_messages(bound.nodes, bound.buckets)
    drawn: list[np.ndarray] = []
    count, stopped, last, alive = 0, "samples", 0.0, False
    while count < samples:
        limit = None if time_limit is None else time_limit + (0.0 if alive else grace)
        if drawn and limit is not None and time.perf_counter() - t0 + last > limit:
            stopped = "time_limit"
            break
        start = time.perf_counter()
        size = min(batch << min(len(drawn), 20), samples - count)
        drawn.append(_draw(tables, bound, messages, size, rng))
        alive = alive or bool(np.isfinite(drawn[-1]).any())
        count += size
        last = 2 * (time.perf_counter() - start)  # the next batch is twice as large
    log_w = np.concatenate(drawn)
    # the weights cannot exceed the bound; rounding may put one a hair above it
    log_w = np.minimum(log_w, bound.upper)
    finite = np.isfinite(log_w)
    log_mean = float(logsumexp(log_w, 0)) - math.log(log_w.size)
    if finite.any():
        ess = float(math.exp(2 * logsumexp(log_w[finite], 0) - logsumexp(2 * log_w[finite], 0)))
    else:
        ess = 0.0
    return ISResult(
        log_z=log_mean,
        lower=_lower(log_w, bound.upper, delta),
        upper=bound.upper,
        confidence=1 - delta,
        samples=int(log_w.size),
        zero=int((~finite).sum()),
        ess=ess,
        stopped=stopped,
    )
