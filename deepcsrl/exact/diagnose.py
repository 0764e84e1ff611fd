"""Diagnosis of a learned strategy against the exact discounted game: where, among the controller
states a play can reach, the strategy's action is not optimal, and by how much. For users and
tests; learners never see it."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from deepcsrl.exact.certify import fix_strategy
from deepcsrl.exact.mdp import MDP, reachable_from
from deepcsrl.games.game import CONTROLLER
from deepcsrl.product import ProductGame


@dataclass(frozen=True)
class StrategyDiagnosis:
    """``wrong_states``: reachable controller states whose action is not optimal in the discounted
    game; ``worst_gap``: the largest ``V*(x) − Q*(x, a)`` among them (unscaled, 0 if none);
    ``reachable_states``: how many controller states were looked at."""

    wrong_states: int
    worst_gap: float
    reachable_states: int


def diagnose_strategy(product: ProductGame, strategy: np.ndarray, exact_q: np.ndarray,
                      starts: np.ndarray | None = None, tolerance: float = 1e-12
                      ) -> StrategyDiagnosis:
    """Compare a pure controller strategy ``int [P]`` with the exact discounted Q-values
    ``float [P, A*]`` (nan where unavailable, e.g. :func:`deepcsrl.exact.q_values`) on the
    controller states reachable from ``starts`` (``int`` indices; default the start state) when
    the controller plays ``strategy`` and the environment plays anything."""
    starts = np.array([product.start]) if starts is None else np.asarray(starts)
    sources = np.zeros(product.num_states, dtype=bool)
    sources[starts] = True
    mask = fix_strategy(product, strategy, CONTROLLER)
    seen = reachable_from(MDP(product.successors, product.probabilities, mask), sources)
    looked = np.flatnonzero(seen & (product.owner == CONTROLLER) & ~product.is_dummy)
    best = np.nanmax(exact_q[looked], axis=1)
    gap = best - exact_q[looked, strategy[looked]]
    wrong = gap > tolerance * np.maximum(np.abs(best), 1.0)
    return StrategyDiagnosis(int(wrong.sum()), float(gap[wrong].max(initial=0.0)), len(looked))


def minimal_corrections(candidates: Sequence[int], enough: Callable[[list[int]], bool]
                        ) -> tuple[list[int], int]:
    """A subset of ``candidates`` that is still ``enough`` (e.g. whose correction still
    certifies the optimum), found by dropping candidates in their order (put the least
    important first) while ``enough`` holds — in runs that double after each success and halve
    after each failure, so that it costs ``O(k log n)`` calls of ``enough`` when ``k`` of the
    ``n`` candidates are kept, instead of ``n`` (at N = 10, thousands of certifications).

    Every kept candidate failed to be dropped alone, given what was kept and what was not yet
    tried at that moment (the guarantee of the one-at-a-time loop it replaces). ``enough`` must
    hold for all of ``candidates``.

    Returns:
        ``(kept, calls)``: the kept candidates in their order, and how often ``enough`` ran.
    """
    kept: list[int] = []
    pending = list(candidates)
    run, calls = 1, 0
    while pending:
        calls += 1
        if enough(kept + pending[run:]):  # drop the first ``run`` pending candidates
            pending = pending[run:]
            run *= 2
        elif run > 1:
            run //= 2
        else:
            kept.append(pending.pop(0))
    return kept, calls
