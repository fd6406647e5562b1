"""The rule of ``method="auto"`` on a UAI task: exact contraction or approximation,
decided *before* anything is contracted, from the contraction tree's estimated cost.

The tree comes from :func:`~pgm.infer.contraction_plan.plan_contraction` with its
searches capped at :data:`SEARCH_SECONDS` of estimated search time and stopped at as
many seconds of the clock (so deciding takes bounded time even where every tree is
expensive or the machine is loaded; only under such load can the clock change the
choice). Exact inference is chosen when

- its memory bound (:func:`~pgm.infer.tensor_network.contraction_bytes`) fits the
  memory budget, and
- its estimated time, ``passes × estimated_seconds(tree)``, is at most
  :data:`EXACT_SECONDS`: ``passes`` is 3 for marginals (forward, backward and the
  environments), 1 for log Z (the forward pass alone), and for MAP 3 ×
  :data:`MAX_PLUS_PRICE` (its steps are broadcast maxima, not the BLAS products the
  price is calibrated on).

Every quantity is a price computed from the scopes and the module constants of
:mod:`~pgm.infer.contraction_plan`, not a clock, so the choice is the same on every
machine (for the seed of the tree search) unless the search's clock stop cut it short.
How :data:`EXACT_SECONDS` was fixed is in ``docs/pgm.md`` ("UAI competition problems:
method auto"): from the committed development subset (``tests/data/uai2014/MAR``),
not from the whole set's result.
"""

from __future__ import annotations

from dataclasses import dataclass

from pgm.errors import SpecError
from pgm.graph import FactorGraph
from pgm.infer.contraction_plan import ContractionPlan, estimated_seconds
from pgm.infer.tensor_network import contraction_bytes, plan_of_tables
from pgm.tables import LogTables

__all__ = ["EXACT_SECONDS", "MAX_PLUS_PRICE", "PASSES", "SEARCH_SECONDS", "Decision", "decide"]

EXACT_SECONDS = 6.0
"""Most estimated contraction seconds (passes × the tree's forward-pass price) that
``auto`` still runs exactly. The price underestimates this machine's wall time by about
5× for marginals on the development subset (CSP_13: price 3 × 1.86 s, 9.1 s measured
with little load); 6 leaves room for the 20 s limit, reading and a loaded machine."""
SEARCH_SECONDS = 1.0
"""Most seconds of tree search ``auto`` spends before deciding: both the searches'
estimated price and a wall-clock stop (the stop only drops the searches still to come
after the min-fill trees; ``searches`` then ends with ``"clock-stop"``). Quiet, no
development problem comes near it (``decide`` took 0.00–0.16 s on each of the 19, load
1.5); under load the price had let the searches run up to 12 s."""
MAX_PLUS_PRICE = 15
"""How many times dearer a max-plus (MAP) contraction step is than the sum-product step
the tree's price assumes: numpy has no max-times matrix product, so each step is a
broadcast sum and a maximum over a full intermediate. Fixed on the committed MAP
development subset (``tests/data/uai2014/MAP``) before the MAP set was evaluated: with
3 passes, exact MAP took 14.1× its estimate on Promedas_69 (2.2 s → 31.9 CPU s) and 11.9×
on ProteinFolding_11 (2.6 → 31.0 s), while the same trees' marginals took 0.65× and
0.60× (small problems: MAP 0.6–2.4×); 15 covers the largest."""
PASSES = {"MAR": 3, "MAP": 3 * MAX_PLUS_PRICE, "PR": 1}


@dataclass(frozen=True)
class Decision:
    """What ``auto`` chose and why.

    | field       | meaning                                                   |
    |-------------|-----------------------------------------------------------|
    | exact       | run the exact contraction along ``plan``                  |
    | plan        | the contraction tree the decision priced                  |
    | estimated_s | passes × the tree's estimated forward-pass seconds        |
    | bytes       | the contraction's memory bound                            |
    | reason      | one line: the figures against the limits                  |
    """

    exact: bool
    plan: ContractionPlan
    estimated_s: float
    bytes: int
    reason: str

    def report(self) -> dict:
        """Plain values for an answer's stats."""
        return {
            "exact": self.exact,
            "estimated_s": self.estimated_s,
            "bytes": self.bytes,
            "width": self.plan.width,
            "searches": list(self.plan.searches),
            "reason": self.reason,
        }


def decide(
    graph: FactorGraph | None,
    tables: LogTables,
    task: str,
    memory_budget: int,
    *,
    exact_seconds: float = EXACT_SECONDS,
    search_seconds: float = SEARCH_SECONDS,
    search_clock: float | None = None,
) -> Decision:
    """Exact or approximate for ``task`` (``"MAR"``, ``"PR"``, ``"MAP"``) on the
    conditioned ``tables``; the module doc gives the rule. ``search_seconds`` caps the
    tree search's estimated price, ``search_clock`` its wall-clock seconds (default:
    ``search_seconds``)."""
    if task not in PASSES:
        raise SpecError(f"auto rule: task must be one of {sorted(PASSES)}, got {task!r}")
    clock = search_seconds if search_clock is None else search_clock
    for name, value in (
        ("exact_seconds", exact_seconds),
        ("search_seconds", search_seconds),
        ("search_clock", clock),
    ):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise SpecError(f"auto rule: {name} must be a positive number, got {value!r}")
    plan = plan_of_tables(
        graph, tables, search_budget=float(search_seconds), search_seconds=float(clock)
    )
    need = contraction_bytes(plan, task == "MAR")
    seconds = PASSES[task] * estimated_seconds(plan)
    fits_memory = need <= memory_budget
    fits_time = seconds <= exact_seconds
    reason = (
        f"tree width {plan.width:.1f}: estimated {seconds:.3g} s "
        f"({'≤' if fits_time else '>'} {exact_seconds:g} s), {need / 1e9:.3g} GB "
        f"({'≤' if fits_memory else '>'} the budget of {memory_budget / 1e9:.3g} GB)"
    )
    return Decision(fits_memory and fits_time, plan, float(seconds), int(need), reason)
