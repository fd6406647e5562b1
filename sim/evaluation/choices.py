"""What the convergence filter and the score s(P) did at each replan (SPEC §6.13).

A filtering controller (``proposed`` and its variants) scores its N candidates, sorted
most probable first, by s(P) = w_p · p(P) + w_t · (H − T_P) and drops those whose
convergence time T_P is infinite or over the horizon H (:func:`cpg.candidate_scores`).
Its replan record holds ``candidates`` (N), ``survivors``, ``candidate_T_P`` and
``candidate_s`` (None where dropped). From them, per replan:

* ``dropped``: the filter dropped a candidate (survivors < candidates);
* ``filter_changed``: the most probable survivor is not the most probable candidate
  (the first one was dropped; with no survivor at all the controller keeps its last
  parameters, which counts as changed);
* ``sp_changed``: the executed candidate, argmax s, is not the most probable survivor
  (False when nothing survived).

A record's own ``filter_changed``/``sp_changed`` (bools) are read as they are. For older
records they are recomputed: p_i = (s_i − w_t · (H − T_P,i)) / w_p; since H and w_p only
shift and scale every survivor's p alike, only w_t (0.1 by default, the weight every
committed record was made with) matters for the argmax. Ties in the recomputed p (within
1e-9, rounding) go to the earlier, more probable candidate; the executed candidate is
``np.argmax`` of the stored scores, as in the controller.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

__all__ = ["ChoiceCounts", "ReplanChoice", "choice_counts", "replan_choice"]

_TIE = 1e-9


@dataclass(frozen=True)
class ReplanChoice:
    """One scored replan: N candidates, the survivors and what changed the choice."""

    candidates: int
    survivors: int
    dropped: bool
    filter_changed: bool
    sp_changed: bool


def _scores(replan: Mapping, key: str, n: int) -> np.ndarray:
    values = replan.get(key)
    if not isinstance(values, (list, tuple)) or len(values) != n:
        raise ValueError(
            f"replan at t = {replan.get('t')!r} s: {key}: expected a list of {n} values "
            f"(one per candidate), got {values!r}"
        )
    return np.array([np.nan if v is None else float(v) for v in values], dtype=float)


def _recomputed(replan: Mapping, n: int, time_weight: float) -> tuple[bool, bool]:
    s = _scores(replan, "candidate_s", n)
    alive = np.flatnonzero(np.isfinite(s))
    if alive.size == 0:
        return True, False
    t_p = _scores(replan, "candidate_T_P", n)
    p = s[alive] + time_weight * t_p[alive]  # minus w_t·H: the same for every survivor
    most_probable = int(alive[np.flatnonzero(p >= p.max() - _TIE)[0]])
    chosen = int(alive[np.argmax(s[alive])])
    return most_probable != 0, chosen != most_probable


def replan_choice(replan: Mapping, time_weight: float = 0.1) -> ReplanChoice | None:
    """What the filter and s(P) did at one replan; None for a replan that scored no
    candidates (controllers without the filter, or the first replan of some)."""
    n = int(replan.get("candidates") or 0)
    if n <= 0:
        return None
    survivors = int(replan.get("survivors") or 0)
    if not 0 <= survivors <= n:
        raise ValueError(
            f"replan at t = {replan.get('t')!r} s: survivors: expected 0..{n}, got {survivors}"
        )
    filter_changed, sp_changed = replan.get("filter_changed"), replan.get("sp_changed")
    if filter_changed is None or sp_changed is None:
        computed = _recomputed(replan, n, time_weight)
        filter_changed = computed[0] if filter_changed is None else filter_changed
        sp_changed = computed[1] if sp_changed is None else sp_changed
    filter_changed, sp_changed = bool(filter_changed), bool(sp_changed)
    return ReplanChoice(n, survivors, survivors < n, filter_changed, sp_changed)


@dataclass(frozen=True)
class ChoiceCounts:
    """Totals over the replans of some episodes: ``replans`` (all), ``scored`` (those with
    candidates), and of the scored ones how many dropped a candidate, had the choice
    changed by the filter, by s(P), and kept the last parameters (no survivor)."""

    replans: int
    scored: int
    dropped: int
    filter_changed: int
    sp_changed: int
    no_survivor: int

    def fraction(self, name: str) -> float:
        """``name`` (dropped, filter_changed, sp_changed, no_survivor) / scored; NaN
        when no replan was scored."""
        return getattr(self, name) / self.scored if self.scored else math.nan


def choice_counts(records: Iterable[Mapping], time_weight: float = 0.1) -> ChoiceCounts:
    """:class:`ChoiceCounts` over every replan of ``records`` (episode records)."""
    replans = scored = dropped = filter_changed = sp_changed = no_survivor = 0
    for record in records:
        for replan in record.get("replans") or ():
            replans += 1
            choice = replan_choice(replan, time_weight)
            if choice is None:
                continue
            scored += 1
            dropped += choice.dropped
            filter_changed += choice.filter_changed
            sp_changed += choice.sp_changed
            no_survivor += choice.survivors == 0
    return ChoiceCounts(replans, scored, dropped, filter_changed, sp_changed, no_survivor)
