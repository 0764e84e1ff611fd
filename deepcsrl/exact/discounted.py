"""The discounted product game, solved exactly (paper Theorem 1).

``Q(p, a) = R(p, a) + Γ(p, a) · Σ_j P(p, a, j) · V(succ(p, a, j))`` with ``V = max Q`` at controller
states and ``min Q`` at environment states. With ``γ = 1 - 10⁻⁶`` plain value iteration needs
millions of sweeps; strategy iteration (Hoffman–Karp) needs a handful of sparse linear solves:
the environment's best response to a fixed controller strategy is found by policy iteration on
its MDP, then the controller improves where some action is strictly better, until neither can.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix

from deepcsrl.errors import SolverError
from deepcsrl.exact import linear
from deepcsrl.games.game import CONTROLLER
from deepcsrl.product import ProductGame

log = logging.getLogger(__name__)
PROGRESS_AFTER_S = 10.0
"""A solve running longer than this logs each strategy-iteration round (large products)."""


@dataclass(frozen=True)
class DiscountedSolution:
    """Values and optimal pure memoryless strategies of the discounted game.

    Attributes:
        values: ``float64 [P]``, the game's value.
        q_values: ``float64 [P, A*]`` (``nan`` for unavailable actions).
        strategy: ``int64 [P]``, one action per state: the controller's optimal choice at its
            states and the environment's at its states.
        iterations: linear solves used.
        residual: max |V - Bellman(V)| at the end.
        seconds: wall time.
    """

    values: np.ndarray
    q_values: np.ndarray
    strategy: np.ndarray
    iterations: int
    residual: float
    seconds: float


def q_values(product: ProductGame, values: np.ndarray) -> np.ndarray:
    """``float64 [P, A*]`` one-step look-ahead of ``values`` (``nan`` where unavailable)."""
    expected = (product.probabilities * values[product.successors]).sum(axis=2)
    states = np.arange(product.num_states)[:, None]
    actions = np.arange(product.num_actions)[None, :]
    reward, discount = product.reward_discount(states, actions)
    return np.where(product.action_mask, reward + discount * expected, np.nan)


def evaluate_strategy(product: ProductGame, strategy: np.ndarray,
                      guess: np.ndarray | None = None) -> np.ndarray:
    """Discounted value of both players following ``strategy [P]`` (one action per state);
    ``guess`` (e.g. the previous strategy's values) speeds the iterative solver up."""
    P = product.num_states
    rows = np.arange(P)
    succ = product.successors[rows, strategy]  # [P, K]
    prob = product.probabilities[rows, strategy]  # [P, K]
    reward, discount = product.reward_discount(rows, strategy)
    used = prob > 0
    matrix = csr_matrix(((discount[:, None] * prob)[used],
                         (np.broadcast_to(rows[:, None], succ.shape)[used], succ[used])),
                        shape=(P, P))
    return linear.solve_chain(matrix, reward, guess)


def _backup(product: ProductGame, q: np.ndarray, controller: np.ndarray) -> np.ndarray:
    """Max over available actions at controller states, min at environment states."""
    return np.where(controller, np.where(product.action_mask, q, -np.inf).max(axis=1),
                    np.where(product.action_mask, q, np.inf).min(axis=1))


def _greedy(product: ProductGame, q: np.ndarray, controller: np.ndarray) -> np.ndarray:
    best_max = np.where(product.action_mask, q, -np.inf).argmax(axis=1)
    best_min = np.where(product.action_mask, q, np.inf).argmin(axis=1)
    return np.where(controller, best_max, best_min)


def solve_discounted(product: ProductGame, tolerance: float = 1e-11, warm_sweeps: int = 100,
                     max_iterations: int = 10_000,
                     initial_strategy: np.ndarray | None = None) -> DiscountedSolution:
    """Values and optimal strategies of the discounted game by strategy iteration.

    Args:
        tolerance: an action replaces the current one only if it is better by more than this
            (guards against cycling on round-off).
        warm_sweeps: value-iteration sweeps whose greedy strategies start the iteration.
        initial_strategy: start from these strategies instead (e.g. the solution at other
            discounts); ``warm_sweeps`` is then ignored.
    """
    started = time.perf_counter()
    P = product.num_states
    rows = np.arange(P)
    controller = product.owner == CONTROLLER
    if initial_strategy is not None:
        strategy = np.asarray(initial_strategy, dtype=np.int64).copy()
        values = None
    else:
        values = value_iteration(product, warm_sweeps)
        strategy = _greedy(product, q_values(product, values), controller)
    solves = 0
    while True:
        # environment: policy iteration for its best response to the controller's strategy
        while True:
            if solves >= max_iterations:
                raise SolverError(f"strategy iteration did not converge in {solves} solves")
            values = evaluate_strategy(product, strategy, guess=values)
            solves += 1
            q = q_values(product, values)
            current = q[rows, strategy]
            best = np.where(product.action_mask, q, np.inf).min(axis=1)
            switch = ~controller & (best < current - tolerance)
            if not switch.any():
                break
            strategy = np.where(switch, _greedy(product, q, controller), strategy)
        best = np.where(product.action_mask, q, -np.inf).max(axis=1)
        switch = controller & (best > current + tolerance)
        if not switch.any():
            break
        if time.perf_counter() - started > PROGRESS_AFTER_S:  # a long solve says where it is
            log.info("discounted solve of %s states: %d linear solves, %d controller states "
                     "switch, %.0f s", f"{P:,}", solves, int(switch.sum()),
                     time.perf_counter() - started)
        strategy = np.where(switch, _greedy(product, q, controller), strategy)
    residual = float(np.abs(_backup(product, q, controller) - values).max())
    return DiscountedSolution(values=values, q_values=q, strategy=strategy, iterations=solves,
                              residual=residual, seconds=time.perf_counter() - started)


def value_iteration(product: ProductGame, sweeps: int,
                    values: np.ndarray | None = None) -> np.ndarray:
    """``sweeps`` Shapley (value-iteration) sweeps from ``values`` (default 0); returns V."""
    controller = product.owner == CONTROLLER
    values = np.zeros(product.num_states) if values is None else values.copy()
    for _ in range(sweeps):
        values = _backup(product, q_values(product, values), controller)
    return values
