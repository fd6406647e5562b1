"""Train M independent copies of one factor network at once (stacked weights).

Cross-validating a factor's weight decay (:func:`training.fit.select_weight_decays`)
trains (folds × grid) small networks of the same shape, each on its own rows with its
own decay. One at a time, each of the 300 full-batch Adam steps of each network costs a
few tiny matrix products plus torch's per-call overhead, and the overhead dominates. Here
the M networks' weights are stacked along a leading model axis, so one step is a few
batched matrix products (``baddbmm``) and one Adam update for all M.

Why this is each network's own training
---------------------------------------
* Loss: the sum over models of each model's mean NLL on its own training rows (padded
  to a common row count with zero-weight rows). Model m's parameters enter only its own
  term, so the gradient it gets is the gradient of its own loss — a mean across models
  would scale every gradient by 1/M.
* Weight decay: ``torch.optim.Adam(weight_decay=w)`` adds ``w · param`` to the gradient
  before the moment updates (L2, not AdamW's decoupled decay). Here the optimiser runs
  with ``weight_decay=0`` and ``w_m · param_m`` is added to each model's slice of the
  gradient, the same quantity per model.
* Adam is elementwise (moments, bias corrections, step), and every model takes the same
  number of steps, so one Adam over the stacked tensors is each model's own Adam.
* Initial weights and the context normalisation (mean / population std of the model's
  training rows, clamped at 1e-3) are copied from / computed as for each given network,
  so every model starts where the sequential fit would start it.

What differs from training the networks one by one is float rounding only: a batched
matrix product may sum in another order than ``addmm``, and those differences grow over
the steps (docs/training.md, "Batched cross-validation", gives the measured size).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import nn

from training.torch_threads import one_thread

__all__ = ["StackedNetworks", "train_stacked"]


@dataclass(frozen=True)
class StackedNetworks:
    """M networks of one shape, stacked along a leading model axis.

    ``weights[l]`` (M, out_l, in_l) and ``biases[l]`` (M, out_l) are the linear layers,
    ReLU between them; ``shift``, ``scale`` (M, C) the context normalisation (units of
    the context). ``train_loglik`` (M,): each model's mean training log-likelihood after
    the last step, nats per row (what :func:`training.fit.fit_graph` reports).
    """

    weights: tuple[torch.Tensor, ...]
    biases: tuple[torch.Tensor, ...]
    shift: torch.Tensor
    scale: torch.Tensor
    train_loglik: torch.Tensor

    def log_probs(self, context: torch.Tensor, onehot: torch.Tensor) -> torch.Tensor:
        """Every model on the same rows: ``(N, C)``, ``(N, D)`` → ``(M, N, S)`` log-probs."""
        with torch.no_grad():
            m = self.shift.shape[0]
            x = _inputs(context[None], onehot.expand(m, -1, -1), self.shift, self.scale)
            return _forward(self.weights, self.biases, x)

    def copy_into(self, networks: Sequence[nn.Module]) -> None:
        """Write model m's weights and normalisation into ``networks[m]`` (in place)."""
        with torch.no_grad():
            for i, network in enumerate(networks):
                for layer, w, b in zip(_linears(network), self.weights, self.biases):
                    layer.weight.copy_(w[i])
                    layer.bias.copy_(b[i])
                network.context_shift.copy_(self.shift[i])
                network.context_scale.copy_(self.scale[i])


def _linears(network: nn.Module) -> list[nn.Linear]:
    """The linear layers of a :class:`pgm.factors.neural.FactorNetwork`, checked to be
    Linear/ReLU only (the structure :func:`_forward` reproduces)."""
    layers = list(network.mlp)
    for i, layer in enumerate(layers):
        expected = nn.Linear if i % 2 == 0 else nn.ReLU
        if not isinstance(layer, expected):
            raise TypeError(
                f"network.mlp[{i}]: expected {expected.__name__}, got {type(layer).__name__}"
            )
    if not layers or not isinstance(layers[-1], nn.Linear):
        raise TypeError("network.mlp: expected to end with a Linear layer")
    return [layer for layer in layers if isinstance(layer, nn.Linear)]


def _inputs(context, onehot, shift, scale) -> torch.Tensor:
    """``cat((context - shift) / scale, onehot)`` per model: (M|1, N, C), (M, N, D) →
    (M, N, C + D), the input of ``FactorNetwork.forward``."""
    normed = (context - shift[:, None, :]) / scale[:, None, :]
    return torch.cat((normed, onehot), dim=2)


def _forward(weights, biases, x: torch.Tensor) -> torch.Tensor:
    for i, (w, b) in enumerate(zip(weights, biases)):
        if i:
            x = torch.relu(x)
        x = torch.baddbmm(b[:, None, :], x, w.transpose(1, 2))
    return torch.log_softmax(x, dim=2)


def train_stacked(
    networks: Sequence[nn.Module],
    context: torch.Tensor,
    onehot: torch.Tensor,
    target: torch.Tensor,
    train_rows: Sequence[torch.Tensor],
    weight_decays: Sequence[float],
    epochs: int,
    learning_rate: float,
) -> StackedNetworks:
    """Train ``networks[m]``'s copy on rows ``train_rows[m]`` with decay ``weight_decays[m]``.

    ``context`` (N, C) float32, ``onehot`` (N, D) float32 and ``target`` (N,) int64 are
    the design of all rows (:func:`training.fit._design`); ``train_rows[m]`` indexes the
    rows model m trains on, in the order the sequential fit sees them. Full-batch Adam,
    ``epochs`` steps of size ``learning_rate``. The networks themselves are not changed
    (:meth:`StackedNetworks.copy_into` writes the result back).
    """
    m = len(networks)
    if not (m == len(train_rows) == len(weight_decays)) or m == 0:
        raise ValueError(
            f"networks, train_rows, weight_decays: expected as many (>= 1) of each, got "
            f"{m}, {len(train_rows)}, {len(weight_decays)}"
        )
    counts = [len(rows) for rows in train_rows]
    if min(counts) < 1:
        raise ValueError("train_rows: expected at least one training row per model")
    n_max = max(counts)
    layers = [_linears(net) for net in networks]
    with torch.no_grad():
        weights = [torch.stack([ls[k].weight for ls in layers]) for k in range(len(layers[0]))]
        biases = [torch.stack([ls[k].bias for ls in layers]) for k in range(len(layers[0]))]
    params = [t.clone().requires_grad_(True) for t in (*weights, *biases)]
    weights, biases = params[: len(weights)], params[len(weights) :]

    c = context.shape[1]
    shift = torch.zeros(m, c)
    scale = torch.ones(m, c)
    ctx = torch.zeros(m, n_max, c)
    hot = torch.zeros(m, n_max, onehot.shape[1])
    tgt = torch.zeros(m, n_max, 1, dtype=torch.int64)
    weight = torch.zeros(m, n_max)  # 1/n on a model's rows, 0 on its padding
    for i, rows in enumerate(train_rows):
        own = context[rows]
        if c:
            shift[i] = own.mean(dim=0)
            scale[i] = own.std(dim=0, correction=0).clamp_min(1e-3)
        ctx[i, : len(rows)] = own
        hot[i, : len(rows)] = onehot[rows]
        tgt[i, : len(rows), 0] = target[rows]
        weight[i, : len(rows)] = 1.0 / len(rows)
    x = _inputs(ctx, hot, shift, scale)
    # padding rows are not normalised data; their zero weight keeps them out of every sum
    decay = torch.tensor([float(w) for w in weight_decays], dtype=torch.float32)
    decays = [decay.view(m, *([1] * (p.dim() - 1))) for p in params]
    optim = torch.optim.Adam(params, lr=learning_rate, weight_decay=0.0)
    per_model = torch.zeros(m)
    with one_thread():
        for _ in range(epochs):
            optim.zero_grad()
            picked = _forward(weights, biases, x).gather(2, tgt).squeeze(2)  # (M, n_max)
            per_model = -(picked * weight).sum(dim=1)  # each model's mean NLL
            per_model.sum().backward()
            with torch.no_grad():
                for p, d in zip(params, decays):
                    p.grad.add_(p * d)
            optim.step()
    return StackedNetworks(
        weights=tuple(w.detach() for w in weights),
        biases=tuple(b.detach() for b in biases),
        shift=shift,
        scale=scale,
        train_loglik=-per_model.detach(),
    )
