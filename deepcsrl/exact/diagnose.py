"""Diagnosis of a learned strategy against the exact discounted game: where, among one player's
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
    """``wrong_states``: the player's reachable states whose action is not optimal in the
    discounted game; ``worst_gap``: the largest ``|V*(x) − Q*(x, a)|`` among them (unscaled, 0 if
    none: what the action loses the player); ``reachable_states``: how many states were looked
    at."""

    wrong_states: int
    worst_gap: float
    reachable_states: int


def diagnose_strategy(product: ProductGame, strategy: np.ndarray, exact_q: np.ndarray,
                      starts: np.ndarray | None = None, tolerance: float = 1e-12,
                      player: int = CONTROLLER) -> StrategyDiagnosis:
    """Compare ``player``'s half of a pure strategy ``int [P]`` with the exact discounted
    Q-values ``float [P, A*]`` (nan where unavailable, e.g. :func:`deepcsrl.exact.q_values`) on
    that player's states reachable from ``starts`` (``int`` indices; default the start state)
    when it plays ``strategy`` and the other player plays anything. The controller maximises,
    the environment minimises (``player=ENVIRONMENT``: how far a learned environment is from the
    worst case, which its values assume)."""
    starts = np.array([product.start]) if starts is None else np.asarray(starts)
    sources = np.zeros(product.num_states, dtype=bool)
    sources[starts] = True
    mask = fix_strategy(product, strategy, player)
    seen = reachable_from(MDP(product.successors, product.probabilities, mask), sources)
    looked = np.flatnonzero(seen & (product.owner == player) & ~product.is_dummy)
    sign = 1.0 if player == CONTROLLER else -1.0  # the environment's best is the smallest
    best = sign * np.nanmax(sign * exact_q[looked], axis=1)
    gap = sign * (best - exact_q[looked, strategy[looked]])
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


def value_ratios(product: ProductGame, learned: np.ndarray, exact: np.ndarray,
                 floor: float = 1e-3, player: int = CONTROLLER) -> np.ndarray:
    """``learned / exact`` at ``player``'s live states (not ε-dummies, exact value above
    ``floor``), ``float [n]``: how far learned values ``float [P]`` (e.g. the learned Q of the
    strategy's action, unscaled) have caught up with the exact discounted values ``float [P]``
    (:func:`deepcsrl.exact.solve_discounted`'s at the same discounts). Dead states (exact 0)
    say nothing about it and are left out."""
    learned, exact = np.asarray(learned, dtype=np.float64), np.asarray(exact, dtype=np.float64)
    if learned.shape != (product.num_states,) or exact.shape != (product.num_states,):
        raise ValueError(f"learned and exact values must be [P] = [{product.num_states}], got "
                         f"{learned.shape} and {exact.shape}")
    live = (product.owner == player) & ~product.is_dummy & (exact > floor)
    return learned[live] / exact[live]
