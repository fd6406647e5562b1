"""Exact log Z and all marginals by contracting the tables along a contraction tree, with BLAS.

The forward pass contracts the tables pairwise along a
:class:`~pgm.infer.contraction_plan.ContractionPlan` to a scalar, log Z. Each pairwise
contraction is one batched matrix product (``numpy.matmul``, BLAS): the two tensors laid
out as ``(batch, left, summed)`` and ``(batch, summed, right)``.

**Scaling.** Tables are log-potentials; UAI's partition functions reach 10^±1000, far
outside float64. Every tensor is held in one of two forms:

- *linear*: ``values · exp(scale)``, with bounds ``e^lo ≤ v ≤ e^hi`` on every positive
  entry ``v`` of ``values``. A step multiplies two linear tensors only when
  ``lo_x + lo_y ≥ −700`` and ``hi_x + hi_y + log(summed entries) ≤ 700``: then every
  product term is ≥ 1e-304, above float64's smallest normal number, and no sum can
  overflow, so **no term underflows** and the result is as accurate as the inputs. The
  result's bounds follow from the inputs' without a pass over it; only when they leave
  ±300 is it rescaled to a largest entry of 1 (and its smallest positive entry measured
  when the bound is low).
- *log*: log-values, contracted by a per-row and per-column rescaled product,
  ``log Σ_j exp(A_ij + B_jk) = a_i + b_k + log Σ_j exp(A_ij − a_i)·exp(B_jk − b_k)``
  (``a_i``, ``b_k`` the row and column maxima), which never overflows; it is used where
  the linear form's guarantee does not hold, and its result returns to the linear form
  when its own range allows.
- *rescaled* (a product, not a form): where the linear guarantee fails but one operand
  can *anchor* — linear, no zero entry, every entry ≥ e^−650 — the other operand (either
  form) has each of its rows (over the summed indices) divided by its maximum and the
  two are multiplied in linear form by BLAS. Each sum is then at least the anchor's
  entry at the row's maximum, ≥ e^−650, so every term that underflows (< e^−708) is
  below 2^−60 of its sum: as accurate as the linear form, at the cost of one pass over
  the rescaled operand and a log of the result (instead of the log form's exp of both
  operands). Soft-constraint networks (CSP) need it in the backward pass, whose
  environments span more than 700 nats while the tables they meet do not.

Hard zeros (−inf) are exact in both forms.

The backward pass computes, for every tensor T of the tree, its *environment* O_T (the
contraction of everything except T): O_root = 1, and for a step C = X·Y,
O_X = contraction of O_C with Y (and O_Y likewise) — reverse-mode differentiation of Z,
twice the forward work, on the same kernels. A leaf table F then has the clique marginal
p(F's axes) ∝ F · O_F, and every variable's marginal is summed out of the smallest table
that holds it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pgm.infer.contraction_plan import ContractionPlan
from pgm.tables import logsumexp

__all__ = ["ContractResult", "contract_log_z", "contract_marginals", "pair_layout"]

_SAFE_PRODUCT = -700.0  # nats: exp(-700) ≈ 1e-304 > float64's smallest normal (2.2e-308)
_LINEAR_RANGE = -650.0  # a log tensor whose entries span less than this becomes linear
_RESCALE = 300.0  # a linear result is rescaled once its bounds leave ±300 nats
_ANCHOR = -650.0  # nats: the smallest entry of an anchor of a rescaled product


@dataclass(frozen=True, eq=False)
class ContractResult:
    """``log_z`` (nats; ``-inf`` when Z = 0) and, when asked, the log-marginal of every
    variable that some table holds (``log_marginals[v]``, shape ``(sizes[v],)``,
    normalised), ``None`` for the others. ``linear_steps`` / ``rescaled_steps`` /
    ``log_steps`` count the pairwise contractions done in each form (forward and
    backward; module doc)."""

    log_z: float
    log_marginals: tuple[np.ndarray | None, ...]
    linear_steps: int = 0
    log_steps: int = 0
    rescaled_steps: int = 0


@dataclass(frozen=True)
class _Layout:
    """How two tensors meet: index groups (variable indices, in the layout's order)."""

    batch: tuple[int, ...]
    left: tuple[int, ...]
    summed: tuple[int, ...]
    right: tuple[int, ...]


def pair_layout(x_axes: Sequence[int], y_axes: Sequence[int], out: set[int]) -> _Layout:
    """Index groups of a contraction of tensors over ``x_axes`` and ``y_axes`` (private
    indices already summed) into ``out``: in both and kept (batch), only in x (left), in
    both and summed (summed), only in y (right)."""
    ys, xs = set(y_axes), set(x_axes)
    batch = tuple(a for a in x_axes if a in ys and a in out)
    summed = tuple(a for a in x_axes if a in ys and a not in out)
    left = tuple(a for a in x_axes if a not in ys)
    right = tuple(a for a in y_axes if a not in xs)
    return _Layout(batch, left, summed, right)


@dataclass(eq=False)
class _T:
    """A tensor over ``axes``: linear (``values · e^scale``, entries > 0 within
    [e^lo, e^hi]) or log (``values`` are log-values; ``scale``, ``lo``, ``hi`` unused).
    ``positive``: no entry is zero (a linear tensor's every entry is then ≥ e^lo)."""

    values: np.ndarray
    axes: tuple[int, ...]
    linear: bool
    scale: float = 0.0
    lo: float = 0.0
    hi: float = 0.0
    positive: bool = False

    def as_log(self) -> np.ndarray:
        if not self.linear:
            return self.values
        with np.errstate(divide="ignore"):
            return np.log(self.values) + self.scale


def _from_log(values: np.ndarray, axes: tuple[int, ...]) -> _T:
    """A tensor from log-values: linear when its finite entries span less than 650 nats."""
    if values.size == 0:
        return _T(values, axes, False)
    top = float(np.max(values))
    if not np.isfinite(top):  # all zero
        return _T(values, axes, False)
    finite = np.isfinite(values)
    positive = bool(finite.all())
    bottom = float(np.min(values, where=finite, initial=top))
    if bottom - top < _LINEAR_RANGE:
        return _T(values, axes, False, positive=positive)
    return _T(np.exp(values - top), axes, True, top, bottom - top, 0.0, positive)


def _prod(sizes, axes) -> int:
    out = 1
    for a in axes:
        out *= sizes[a]
    return out


def _as3(t: np.ndarray, axes: tuple[int, ...], g0, g1, g2, n0, n1, n2) -> np.ndarray:
    """``t`` (over ``axes``) as a 3-d array over the groups ``(g0, g1, g2)``, of
    ``n0``, ``n1``, ``n2`` entries.

    A pure reshape when ``axes`` already run ``g0 g1 g2``, a strided view (no copy; BLAS
    takes transposed matrices) when they run ``g0 g2 g1``, else a transposed copy.
    """
    joined = g0 + g1 + g2
    if axes == joined:
        return t.reshape(n0, n1, n2)
    if axes == g0 + g2 + g1:
        return t.reshape(n0, n2, n1).transpose(0, 2, 1)
    return t.transpose([axes.index(a) for a in joined]).reshape(n0, n1, n2)


# a batch at least this long of tiny matrix-vector products (i·j·k ≤ 16, i or k = 1) runs in
# einsum's own loops: numpy's matmul pays a BLAS call per batch entry, which for the
# 10^6-entry batches of 1×2 · 2×4 and 2×4 · 4×1 products of CSP_13 and DBN_12 (development
# problems) took about twice einsum's time; from 1×4 · 4×4 up the two were equal, and
# for larger matrices (1×256 · 256×64) BLAS was faster
_EINSUM_BATCH = 64
_EINSUM_MATRIX = 16


def _bmm(a3: np.ndarray, b3: np.ndarray) -> np.ndarray:
    """The batched product ``a3[n] @ b3[n]`` (shapes ``(n, i, j)`` and ``(n, j, k)``),
    by the kernel that suits the shape: a broadcast product when nothing is summed
    (j = 1: exactly the same values), einsum for long batches of tiny matrix-vector
    products, BLAS otherwise."""
    n, i, j = a3.shape
    k = b3.shape[2]
    if j == 1:
        return a3 * b3
    if n >= _EINSUM_BATCH and (i == 1 or k == 1) and i * j * k <= _EINSUM_MATRIX:
        return np.einsum("nij,njk->nik", a3, b3)
    return np.matmul(a3, b3)


def _lse_matmul(a3: np.ndarray, b3: np.ndarray) -> np.ndarray:
    """``log Σ_j exp(a3[n, i, j] + b3[n, j, k])`` by a rescaled BLAS product (module doc)."""
    if a3.shape[2] == 1:
        return a3 + b3  # nothing summed: an outer sum, exact without exp/log
    am = np.max(a3, axis=2, keepdims=True)
    am[~np.isfinite(am)] = 0.0
    bm = np.max(b3, axis=1, keepdims=True)
    bm[~np.isfinite(bm)] = 0.0
    c = _bmm(np.exp(a3 - am), np.exp(b3 - bm))
    with np.errstate(divide="ignore"):
        np.log(c, out=c)
    c += am
    c += bm
    return c


class _Counter:
    def __init__(self) -> None:
        self.linear = 0
        self.log = 0
        self.rescaled = 0


def _anchors(t: _T, terms: float) -> bool:
    """Whether ``t`` can anchor a rescaled product (:func:`_rescaled_matmul`): linear,
    no zero entry, every entry within [e^-650, e^hi] and no sum over it can overflow."""
    return t.linear and t.positive and t.lo >= _ANCHOR and t.hi + terms <= -_SAFE_PRODUCT


def _rescaled_matmul(a3, b3, a_linear: bool, b_linear: bool, rescale_left: bool) -> np.ndarray:
    """``log Σ_j A[n, i, j] · B[n, j, k]`` (each operand linear values or log-values) by
    one BLAS product in linear form, one operand rescaled and the other its anchor.

    With ``rescale_left``, every row of A is divided by its maximum (m_i), so that its
    largest entry is 1 at some j*, and B anchors: linear, no zero, entries ≥ e^lo with
    lo ≥ −650. Then each sum is ≥ B[j*, k] ≥ e^lo, and every product term that
    underflows (< e^−708) is below 2^−60 of its sum: the result is as accurate as the
    inputs, with no log-space sum. (Mirrored: B's columns rescaled, A anchors.) The
    result is ``log(sum) + log m`` (log-values; −inf where a rescaled row is all zero).
    """
    axis = 2 if rescale_left else 1
    r = a3 if rescale_left else b3
    linear = a_linear if rescale_left else b_linear
    with np.errstate(divide="ignore", invalid="ignore"):
        if linear:
            m = np.max(r, axis=axis, keepdims=True)
            m[m <= 0.0] = 1.0  # an all-zero row stays zero
            e = r / m
            log_m = np.log(m)
        else:
            log_m = np.max(r, axis=axis, keepdims=True)
            log_m[~np.isfinite(log_m)] = 0.0
            e = np.exp(r - log_m)
        c = _bmm(e, b3) if rescale_left else _bmm(a3, e)
        np.log(c, out=c)
    c += log_m
    return c


def _pair(x: _T, y: _T, batch, left, summed, right, sizes, counter: _Counter) -> _T:
    """The contraction of ``x`` (over batch ∪ left ∪ summed) and ``y`` (over batch ∪
    summed ∪ right), summing ``summed``, into a tensor over batch + left + right.

    Within each group the axes follow the larger operand's memory order, so that it is
    reshaped (or viewed transposed) rather than copied; only the smaller one is copied.
    """
    big = x if x.values.size >= y.values.size else y
    # each group in its operand's memory order (batch and summed: the larger operand's);
    # filtering the axes keeps that order without sorting (this runs once per step and
    # is most of a small network's time)
    batch, summed, left, right = set(batch), set(summed), set(left), set(right)
    batch = tuple(a for a in big.axes if a in batch)
    summed = tuple(a for a in big.axes if a in summed)
    left = tuple(a for a in x.axes if a in left)
    right = tuple(a for a in y.axes if a in right)
    out_axes = batch + left + right
    shape = [sizes[a] for a in out_axes]
    nb, nl, ns, nr = (_prod(sizes, g) for g in (batch, left, summed, right))
    terms = math.log(max(1, ns))
    if (
        x.linear
        and y.linear
        and x.lo + y.lo >= _SAFE_PRODUCT
        and x.hi + y.hi + terms <= -_SAFE_PRODUCT
    ):
        c = _bmm(
            _as3(x.values, x.axes, batch, left, summed, nb, nl, ns),
            _as3(y.values, y.axes, batch, summed, right, nb, ns, nr),
        )
        counter.linear += 1
        out = _settle(
            c.reshape(shape), out_axes, x.scale + y.scale, x.lo + y.lo, x.hi + y.hi + terms
        )
        out.positive = x.positive and y.positive
        return out
    for safe in (y, x):  # the anchor; the other operand is rescaled
        if _anchors(safe, terms):
            counter.rescaled += 1
            a3 = _as3(x.values, x.axes, batch, left, summed, nb, nl, ns)
            b3 = _as3(y.values, y.axes, batch, summed, right, nb, ns, nr)
            c = _rescaled_matmul(a3, b3, x.linear, y.linear, rescale_left=safe is y)
            c += x.scale if x.linear else 0.0
            c += y.scale if y.linear else 0.0
            out = _from_log(c.reshape(shape), out_axes)
            out.positive = out.positive and x.positive and y.positive
            return out
    counter.log += 1
    c = _lse_matmul(
        np.ascontiguousarray(_as3(x.as_log(), x.axes, batch, left, summed, nb, nl, ns)),
        np.ascontiguousarray(_as3(y.as_log(), y.axes, batch, summed, right, nb, ns, nr)),
    )
    return _from_log(c.reshape(shape), out_axes)


def _settle(c: np.ndarray, axes, scale: float, lo: float, hi: float) -> _T:
    """A linear result with bounds ``lo``, ``hi``; rescaled when they leave ±300 nats."""
    if -_RESCALE <= lo and hi <= _RESCALE:
        return _T(c, axes, True, scale, lo, hi)
    top = float(np.max(c)) if c.size else 0.0
    if top <= 0.0:  # all zero
        return _T(np.full(c.shape, -np.inf), axes, False)
    c /= top
    lo = lo - np.log(top)
    if lo < -_RESCALE:  # measure: the bound only loosens from here
        lo = float(np.log(np.min(c, where=c > 0.0, initial=1.0)))
    return _T(c, axes, True, scale + np.log(top), lo, 0.0)


def _sum_private(t: _T, keep: set[int]) -> _T:
    drop = tuple(i for i, a in enumerate(t.axes) if a not in keep)
    if not drop:
        return t
    axes = tuple(a for a in t.axes if a in keep)
    if t.linear:  # a sum of non-negative entries: its positive entries stay ≥ e^lo
        v = np.sum(t.values, axis=drop)
        terms = np.log(max(1, t.values.size // max(1, v.size)))
        out = _settle(v, axes, t.scale, t.lo, t.hi + terms)
        out.positive = out.linear and t.positive
        return out
    return _from_log(logsumexp(t.values, axis=drop), axes)


def _log_total(t: _T) -> float:
    """log of the sum of all entries of ``t``."""
    if t.linear:
        total = float(np.sum(t.values))
        return np.log(total) + t.scale if total > 0.0 else -np.inf
    v = t.values
    return float(logsumexp(v, axis=tuple(range(v.ndim)))) if v.ndim else float(v)


def _forward(plan: ContractionPlan, tables: Sequence[np.ndarray], keep: bool, counter: _Counter):
    sizes = plan.sizes
    nodes: list[_T | None] = [
        _from_log(np.asarray(t, dtype=np.float64), tuple(ax)) for t, ax in zip(tables, plan.leaves)
    ]
    for step in plan.steps:
        x, y = nodes[step.left], nodes[step.right]
        out = set(step.axes)
        x = _sum_private(x, set(y.axes) | out)
        y = _sum_private(y, set(x.axes) | out)
        lay = pair_layout(x.axes, y.axes, out)
        nodes.append(_pair(x, y, lay.batch, lay.left, lay.summed, lay.right, sizes, counter))
        if not keep:  # log Z only: inputs are no longer needed
            nodes[step.left] = nodes[step.right] = None
    if not nodes:
        return 0.0, nodes
    return _log_total(nodes[-1]), nodes


def contract_log_z(plan: ContractionPlan, tables: Sequence[np.ndarray]) -> ContractResult:
    """log Σ exp(Σ tables) over every index (nats), by the forward pass alone."""
    counter = _Counter()
    value, _ = _forward(plan, tables, False, counter)
    return ContractResult(
        value, (None,) * len(plan.sizes), counter.linear, counter.log, counter.rescaled
    )


def contract_marginals(plan: ContractionPlan, tables: Sequence[np.ndarray]) -> ContractResult:
    """log Z and every held variable's log-marginal, by the forward and backward passes."""
    sizes = plan.sizes
    counter = _Counter()
    log_z, nodes = _forward(plan, tables, True, counter)
    n_leaves = len(plan.leaves)
    out: list[np.ndarray | None] = [None] * len(sizes)
    if not nodes or not np.isfinite(log_z):
        return ContractResult(log_z, tuple(out), counter.linear, counter.log, counter.rescaled)
    # each variable from the smallest leaf holding it
    best: dict[int, tuple[int, int]] = {}
    for i, leaf in enumerate(plan.leaves):
        size = int(np.prod([sizes[a] for a in leaf], dtype=np.int64))
        for a in leaf:
            if a not in best or size < best[a][1]:
                best[a] = (i, size)
    by_leaf: dict[int, list[int]] = {}
    for v, (i, _) in best.items():
        by_leaf.setdefault(i, []).append(v)
    # the tensors whose environment leads to a leaf a marginal is read from
    needed = set(by_leaf)
    for s, step in enumerate(plan.steps):
        if step.left in needed or step.right in needed:
            needed.add(n_leaves + s)
    env: list[_T | None] = [None] * len(nodes)
    root = nodes[-1]
    env[-1] = _T(np.ones(root.values.shape), root.axes, True, 0.0, 0.0, 0.0, True)
    for s in range(len(plan.steps) - 1, -1, -1):
        step = plan.steps[s]
        c_id = n_leaves + s
        o_c = env[c_id]
        env[c_id] = None
        nodes[c_id] = None  # its own backward needs only its inputs (leaves stay)
        if o_c is None:  # no marginal is read below this step
            continue
        x, y = nodes[step.left], nodes[step.right]
        outset = set(step.axes)
        x = _sum_private(x, set(y.axes) | outset)
        y = _sum_private(y, set(x.axes) | outset)
        lay = pair_layout(x.axes, y.axes, outset)
        # O_X over (batch, left, summed) = Σ_right O_C[b, l, r] · Y[b, s, r], only where
        # a marginal is read below it (each costs as much as the step)
        if step.left in needed:
            env[step.left] = _pair(
                o_c, y, lay.batch, lay.left, lay.right, lay.summed, sizes, counter
            )
        # O_Y over (batch, summed, right) = Σ_left X[b, s, l] · O_C[b, l, r]
        if step.right in needed:
            env[step.right] = _pair(
                x, o_c, lay.batch, lay.summed, lay.left, lay.right, sizes, counter
            )
    for i, variables in by_leaf.items():
        leaf, o = nodes[i], env[i]
        axes = leaf.axes
        # lay the environment over the leaf's axes (constant along its private ones)
        shape = [sizes[a] if a in o.axes else 1 for a in axes]
        order = [o.axes.index(a) for a in axes if a in o.axes]
        terms = math.log(max(1, leaf.values.size))
        if (
            leaf.linear
            and o.linear
            and leaf.lo + o.lo >= _SAFE_PRODUCT
            and leaf.hi + o.hi + terms <= -_SAFE_PRODUCT
        ):  # as in a linear step, no product term underflows: sum in linear form
            o_full = o.values.transpose(order).reshape(shape) if o.values.ndim else o.values
            joint = leaf.values * o_full
            with np.errstate(divide="ignore"):
                for v in variables:
                    drop = tuple(k for k, a in enumerate(axes) if a != v)
                    m = joint.sum(axis=drop) if drop else joint
                    out[v] = np.log(m / m.sum())
            continue
        o_log = o.as_log()
        o_full = np.transpose(o_log, order).reshape(shape) if o_log.ndim else o_log
        joint = leaf.as_log() + o_full
        for v in variables:
            drop = tuple(k for k, a in enumerate(axes) if a != v)
            lm = logsumexp(joint, axis=drop) if drop else joint
            out[v] = lm - logsumexp(lm, axis=0)
    return ContractResult(log_z, tuple(out), counter.linear, counter.log, counter.rescaled)
