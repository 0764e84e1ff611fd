"""The discounted product game, solved exactly (paper Theorem 1).

``Q(p, a) = R(p, a) + Γ(p, a) · Σ_j P(p, a, j) · V(succ(p, a, j))`` with ``V = max Q`` at controller
states and ``min Q`` at environment states. With ``γ = 1 - 10⁻⁶`` plain value iteration needs
millions of sweeps; strategy iteration (Hoffman–Karp) needs a handful of sparse linear solves:
the environment's best response to a fixed controller strategy is found by policy iteration on
its MDP, then the controller improves where some action is strictly better, until neither can.
Improvements look several Bellman steps ahead (:data:`LOOKAHEAD`), which carries them across the
product in a third of the linear solves.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix

from deepcsrl.errors import SolverError
from deepcsrl.exact import linear
from deepcsrl.exact.mdp import MDP
from deepcsrl.exact.rows import row_max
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
    bellman = _Bellman(product)
    return bellman.q(bellman.signed(values))


class _Bellman:
    """The game's one-step look-ahead with its arrays laid out once, for repeated use.

    It works in the controller's terms at every state: ``signed = σ·Q`` with σ = +1 at the
    controller's states and −1 at the environment's, and −∞ where an action is unavailable, so
    both players' best is a row maximum and their greedy action an argmax, and a backup is one
    sparse product and one multiply-add, with no masks per call (N = 20: a backup and its best
    ~2× faster than masking ``Q`` with NaN and ±∞ for each player). Negation is exact, so
    values, switches and ties are those of the masked form bit for bit.
    The expectation over successors is one sparse product with ``expected [P·A*, P]``
    (:attr:`MDP.expectation <deepcsrl.exact.mdp.MDP.expectation>` of the game's arrays): 4.3×
    faster at N = 10 than a gather of ``[P, A*, K]`` values, once the matrix is built.
    """

    def __init__(self, product: ProductGame) -> None:
        P, A, _ = product.successors.shape
        self.expected = MDP(product.successors, product.probabilities,
                            product.action_mask).expectation
        states, actions = np.arange(P)[:, None], np.arange(A)[None, :]
        reward, discount = product.reward_discount(states, actions)
        self.mask = product.action_mask
        self.controller = product.owner == CONTROLLER
        self.sign = np.where(self.controller, 1.0, -1.0)
        # σ·(R + Γ·E) = σR + σΓ·E, with −∞ for unavailable actions in the constant term
        self.signed_reward = np.where(self.mask, self.sign[:, None] * reward, -np.inf)
        self.signed_discount = np.where(self.mask, self.sign[:, None] * discount, 0.0)
        self.shape = (P, A)

    def signed(self, values: np.ndarray) -> np.ndarray:
        """``float64 [P, A*]``: ``σ·Q`` of ``values``, ``−∞`` where unavailable."""
        signed = (self.expected @ values).reshape(self.shape)
        signed *= self.signed_discount
        signed += self.signed_reward
        return signed

    def q(self, signed: np.ndarray) -> np.ndarray:
        """``float64 [P, A*]``: ``Q`` itself, ``nan`` where unavailable."""
        return np.where(self.mask, self.sign[:, None] * signed, np.nan)

    def best(self, signed: np.ndarray) -> np.ndarray:
        """``[P]``: max over available actions at controller states, min at the environment's."""
        return self.sign * row_max(signed)

    def greedy(self, signed: np.ndarray) -> np.ndarray:
        """``int64 [P]``: an action achieving :meth:`best` at each state (the first one)."""
        return signed.argmax(axis=1)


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
    # the players alternate in the product games: the environment's states are substituted out
    return linear.solve_chain(matrix, reward, guess, substitute=product.owner != CONTROLLER)


LOOKAHEAD = 10
"""Bellman steps an improvement step of :func:`solve_discounted` looks ahead (1: Hoffman–Karp's
one-step switches). N = 10: 18 linear solves instead of 55; N = 20: see the README."""


OPTIMISTIC_ROUNDS = 16
"""Controller improvements of :func:`solve_discounted` that may answer an environment strategy
improved only :data:`RESPONSE_SOLVES` times instead of its best response; after them (or once
the controller has nothing to switch) the iteration is Hoffman–Karp's, which terminates."""

RESPONSE_SOLVES = 2
"""Evaluations of the environment's response per optimistic round (see :data:`OPTIMISTIC_ROUNDS`).
N = 20 at the paper's discounts: 16 linear solves instead of 35, values within 6e-16; N = 10:
13 instead of 18, and 20 instead of 38 at the tighter discounts. One evaluation a round makes the
players chase each other (Pollatschek–Avi-Itzhak's iteration, which can cycle): at N = 10 it ran
until the rounds ran out, 106 solves with 100 rounds."""


WARM_SWEEPS = 200
"""Value-iteration sweeps whose greedy strategies start :func:`solve_discounted`. A sweep costs
~1/60 of a linear solve and the sweeps carry the first values further across the product: N = 20
at the first setting's discounts 15 linear solves (12.0–12.7 s) with 200 sweeps against 26
(19.1–20.5 s) with 100 or 150 and 17 with 250; N = 10 13 solves either way (+0.05 s); adversary
5 × 5 11 against 14 (session 31, docs/findings.md)."""


def solve_discounted(product: ProductGame, tolerance: float = 1e-11,
                     warm_sweeps: int = WARM_SWEEPS,
                     max_iterations: int = 10_000,
                     initial_strategy: np.ndarray | None = None,
                     lookahead: int = LOOKAHEAD,
                     optimistic_rounds: int = OPTIMISTIC_ROUNDS) -> DiscountedSolution:
    """Values and optimal strategies of the discounted game by strategy iteration.

    Each improvement step switches to the strategy greedy with respect to ``lookahead - 1``
    Bellman sweeps of the evaluated values (the environment's sweeps with the controller's
    strategy fixed), not to the one-step greedy one: multi-step greedy improvement (Efroni et al.,
    ICML 2018) is monotone like the one-step switch — the sweeps move the values towards the
    improved strategy's — and carries an improvement several steps across the product per
    linear solve. Where it finds no switch, the one-step switch is taken. Optimality is decided as
    in Hoffman–Karp: by the one-step test at exactly evaluated values, so the result is the same.

    The environment's best response to each controller strategy is itself found by strategy
    iteration, several linear solves a round. In the first ``optimistic_rounds`` rounds the
    controller moves on after :data:`RESPONSE_SOLVES` of them (optimistic, in the manner of
    modified policy iteration: early controller strategies are far from optimal, and so are the
    exact answers to them); then the rounds are exact, so the iteration ends, and it ends only
    where neither player can switch at exactly evaluated values — the same optimality test.

    Args:
        tolerance: an action replaces the current one only if it is better by more than this
            (guards against cycling on round-off).
        warm_sweeps: value-iteration sweeps whose greedy strategies start the iteration.
        initial_strategy: start from these strategies instead (e.g. the solution at other
            discounts); ``warm_sweeps`` is then ignored.
        lookahead: Bellman steps an improvement looks ahead, ≥ 1 (1: one-step switches).
        optimistic_rounds: rounds whose environment response is cut short (0: Hoffman–Karp
            throughout).
    """
    if lookahead < 1:
        raise ValueError(f"lookahead must be at least 1, got {lookahead}")
    started = time.perf_counter()
    bellman = _Bellman(product)
    P = product.num_states
    if initial_strategy is not None:
        strategy = np.asarray(initial_strategy, dtype=np.int64).copy()
        values = None
    else:
        values = _sweep(bellman, np.zeros(P), warm_sweeps)
        strategy = bellman.greedy(bellman.signed(values))
    solves = rounds = 0
    while True:
        # environment: policy iteration for its best response to the controller's strategy
        # (cut short in the optimistic rounds)
        responses = 0
        while True:
            if solves >= max_iterations:
                raise SolverError(f"strategy iteration did not converge in {solves} solves")
            values = evaluate_strategy(product, strategy, guess=values)
            solves += 1
            responses += 1
            signed = bellman.signed(values)
            answer = _improvable(bellman, signed, strategy, tolerance, controller_moves=False)
            if not answer.any() or (rounds < optimistic_rounds
                                    and responses >= RESPONSE_SOLVES):
                break
            strategy = _improve(bellman, values, signed, strategy, answer, tolerance,
                                lookahead, controller_moves=False)
        better = _improvable(bellman, signed, strategy, tolerance, controller_moves=True)
        if not better.any():
            if not answer.any():
                break  # neither player switches at exactly evaluated values: optimal
            # the controller is done against an unfinished response: finish it exactly
            rounds = optimistic_rounds
            strategy = _improve(bellman, values, signed, strategy, answer, tolerance,
                                lookahead, controller_moves=False)
            continue
        rounds += 1
        if time.perf_counter() - started > PROGRESS_AFTER_S:  # a long solve says where it is
            log.info("discounted solve of %s states: %d linear solves, %d controller states "
                     "switch, %.0f s", f"{P:,}", solves, int(better.sum()),
                     time.perf_counter() - started)
        strategy = _improve(bellman, values, signed, strategy, better, tolerance, lookahead,
                            controller_moves=True)
    residual = float(np.abs(bellman.best(signed) - values).max())
    return DiscountedSolution(values=values, q_values=bellman.q(signed), strategy=strategy,
                              iterations=solves,
                              residual=residual, seconds=time.perf_counter() - started)


def _improvable(bellman: _Bellman, signed: np.ndarray, strategy: np.ndarray, tolerance: float,
                controller_moves: bool) -> np.ndarray:
    """``bool [P]``: the moving player's states where some action beats ``strategy`` by more
    than ``tolerance`` under ``signed`` (:meth:`_Bellman.signed`: better is larger for both)."""
    current = signed[np.arange(len(strategy)), strategy]
    mover = bellman.controller if controller_moves else ~bellman.controller
    return mover & (row_max(signed) > current + tolerance)


def _improve(bellman: _Bellman, values: np.ndarray, signed: np.ndarray, strategy: np.ndarray,
             one_step: np.ndarray, tolerance: float, lookahead: int,
             controller_moves: bool) -> np.ndarray:
    """The moving player's improved strategy: greedy after ``lookahead - 1`` sweeps from the
    evaluated ``values`` (the other player's moves: the game's operator when the controller
    improves — the environment answers best — and ``strategy`` fixed when the environment does),
    switching only where that beats ``strategy`` by more than ``tolerance``; the one-step
    switches ``one_step`` (under ``signed``) where the sweeps find none."""
    rows = np.arange(len(strategy))
    if lookahead > 1:
        ahead = values
        for _ in range(lookahead - 1):
            swept = bellman.signed(ahead)
            ahead = bellman.best(swept)
            if not controller_moves:  # the controller keeps its strategy (σ = 1 there)
                ahead = np.where(bellman.controller, swept[rows, strategy], ahead)
        swept = bellman.signed(ahead)
        better = _improvable(bellman, swept, strategy, tolerance, controller_moves)
        if better.any():
            return np.where(better, bellman.greedy(swept), strategy)
    return np.where(one_step, bellman.greedy(signed), strategy)


def value_iteration(product: ProductGame, sweeps: int,
                    values: np.ndarray | None = None) -> np.ndarray:
    """``sweeps`` Shapley (value-iteration) sweeps from ``values`` (default 0); returns V."""
    values = np.zeros(product.num_states) if values is None else values
    return _sweep(_Bellman(product), values, sweeps)


def _sweep(bellman: _Bellman, values: np.ndarray, sweeps: int) -> np.ndarray:
    """``sweeps`` applications of the game's Bellman operator to ``values`` (not modified)."""
    for _ in range(sweeps):
        values = bellman.best(bellman.signed(values))
    return values
