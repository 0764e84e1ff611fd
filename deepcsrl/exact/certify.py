"""Exact satisfaction probabilities: certify a controller strategy, and bound the optimum.

A controller strategy is memoryless on the k-copy product G* (its memory is the DRA state and
the copy): pure (one action per state) or randomized (a distribution over the state's game actions,
e.g. uniform over a tolerance set; an ε-switch is only ever played purely). Its **certified
probability** is the probability that the play satisfies
the LTL formula against the environment's worst response, computed from the model:

1. fix the strategy: the environment's MDP remains;
2. the formula holds iff some Rabin pair ``(C_i, B_i)`` of the automaton has ``Fin(C_i) &
   Inf(B_i)``; its complement, the environment's goal, is the Streett condition
   ``∀i: Inf(C_i) | Fin(B_i)``;
3. end components where the environment can meet its Streett condition are found by
   refinement (drop the ``B_i`` states of a component that has ``B_i`` but no ``C_i``, recompute
   the end components inside), and the environment's best is the maximal probability of reaching
   them; the certified probability is one minus that.

Marks count only where the original game takes a step: at environment states and at controller
states whose action is a game action. Dummy states and ε-switches are bookkeeping of the
controller's memory, so a play that eventually only switches copies satisfies nothing.

**Bounds on the optimum**: the certified probability of the discounted-optimal controller strategy
is a lower bound at every state; the controller's best response (any strategy, by maximal end
components) to the discounted-optimal environment strategy of each copy is an upper bound. The
discounted-optimal strategies are optimal once the discounts are close enough to 1; when the bounds
do not meet, :func:`optimum_bounds` tries tighter discounts.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from dataclasses import dataclass, field

import numpy as np

from deepcsrl.errors import DeepCSRLError, SolverError
from deepcsrl.exact.discounted import DiscountedSolution, solve_discounted
from deepcsrl.exact.mdp import (
    MDP,
    can_reach,
    end_components,
    max_reachability_values,
    reachable_from,
    restrict,
    verify_upper_bound,
)
from deepcsrl.games.game import CONTROLLER, ENVIRONMENT, StochasticGame
from deepcsrl.logic.automaton import RabinAutomaton
from deepcsrl.product import DEFAULT_MAX_STATES, Discounts, ProductGame, build_product
from deepcsrl.threads import blas_threads, limit_blas_threads
from deepcsrl.timeouts import ChildCall, ChildFailed

log = logging.getLogger(__name__)

EXACT_TOLERANCE = 1e-9
"""Bounds closer than this count as equal (the optimum is then exact)."""

TIGHTER_DISCOUNTS = ((0.99, 0.9999, 0.999999), (0.999, 0.999999, 0.999999999))
"""Discounts tried in turn by :func:`optimum_bounds`: the paper's ``(1-ε, 1-ε², 1-ε³)`` with
``ε = 10⁻²``, then ``ε = 10⁻³`` (tighter makes the linear solves too ill-conditioned)."""

PROOF_MARGIN = 1e-12
"""How far above a lower bound :func:`proven_best_response_bound` first tries to prove the best
response: solvers' values are this close, so bounds that meet stay as tight as solved ones."""

PROBE_SWEEPS = 10
"""Backups :func:`proven_best_response_bound` tries before it gives up: enough for round-off at
a guess that is the optimum, and cheap where the guess is plainly below it (the usual case at
all but the last discount setting of a large product)."""


def streett_winning_components(mdp: MDP, c_sets: np.ndarray, b_sets: np.ndarray) -> np.ndarray:
    """States of end components that satisfy ``∀i: Inf(C_i) | Fin(B_i)``.

    Args:
        c_sets, b_sets: ``bool [n, k]``.

    Returns:
        ``bool [n]``: the union of the end components (inside the MDP) in which the player can
        visit every state infinitely often and so meet the Streett condition.
    """
    winning = np.zeros(mdp.num_states, dtype=bool)
    component, actions = end_components(mdp, np.ones(mdp.num_states, dtype=bool))
    while True:
        inside = component >= 0
        if not inside.any():
            return winning
        ids, which = np.unique(component[inside], return_inverse=True)
        has_b = np.zeros((len(ids), c_sets.shape[1]), dtype=bool)
        has_c = np.zeros_like(has_b)
        np.logical_or.at(has_b, which, b_sets[inside])
        np.logical_or.at(has_c, which, c_sets[inside])
        violated = has_b & ~has_c  # [m, k]
        bad = violated.any(axis=1)
        states = np.flatnonzero(inside)
        winning[states[~bad[which]]] = True
        if not bad.any():
            return winning
        # in each bad component, drop the B states of its first violated pair, and look again
        pair = violated.argmax(axis=1)[which]
        drop = b_sets[states, pair]
        allowed = np.zeros(mdp.num_states, dtype=bool)
        allowed[states[bad[which] & ~drop]] = True
        component, actions = end_components(mdp, allowed, actions)


def rabin_winning_components(mdp: MDP, c_sets: np.ndarray, b_sets: np.ndarray) -> np.ndarray:
    """States of end components where ``∃i: Fin(C_i) & Inf(B_i)`` can be met: ``bool [n]``."""
    winning = np.zeros(mdp.num_states, dtype=bool)
    for i in range(c_sets.shape[1]):
        component, _ = end_components(mdp, ~c_sets[:, i])
        accepting = np.unique(component[(component >= 0) & b_sets[:, i]])
        winning |= (component >= 0) & np.isin(component, accepting)
    return winning


def _check_strategy(product: ProductGame, strategy: np.ndarray, player: int) -> np.ndarray:
    strategy = np.asarray(strategy, dtype=np.int64)
    if strategy.shape != (product.num_states,):
        raise DeepCSRLError(f"a strategy needs one action per product state, shape "
                            f"[{product.num_states}], got {strategy.shape}")
    states = np.flatnonzero(product.owner == player)
    ok = (strategy[states] >= 0) & (strategy[states] < product.num_actions)
    ok[ok] = product.action_mask[states[ok], strategy[states][ok]]
    if not ok.all():
        p = states[~ok][0]
        raise DeepCSRLError(f"the strategy picks unavailable action {strategy[p]} in state {p} "
                            f"({product.describe(p)})")
    return strategy


def fix_strategy(product: ProductGame, strategy: np.ndarray, player: int,
                 mask: np.ndarray | None = None) -> np.ndarray:
    """``bool [P, A*]``: ``mask`` (default the product's) with ``player``'s states allowed only
    the action ``strategy`` picks there; the other player's states keep their actions."""
    mask = (product.action_mask if mask is None else mask).copy()
    states = np.flatnonzero(product.owner == player)
    mask[states] = False
    mask[states, strategy[states]] = True
    return mask


def check_distribution(product: ProductGame, distribution: np.ndarray) -> np.ndarray:
    """Validate a randomized controller strategy ``float [P, A*]`` (rows at environment states are
    ignored): at each controller state non-negative weights on available actions summing to 1, and
    an ε-switch only with weight 1. Returns it as float64."""
    distribution = np.asarray(distribution, dtype=np.float64)
    if distribution.shape != product.action_mask.shape:
        raise DeepCSRLError(f"a randomized strategy needs shape {list(product.action_mask.shape)} "
                            f"(a distribution over actions per product state), got "
                            f"{list(distribution.shape)}")
    states = np.flatnonzero(product.owner == CONTROLLER)
    rows, mask = distribution[states], product.action_mask[states]
    problems = [
        (~np.isfinite(rows).all(axis=1) | (rows < 0).any(axis=1), "negative or non-finite weights"),
        (((rows > 0) & ~mask).any(axis=1), "weight on an unavailable action"),
        (np.abs(rows.sum(axis=1) - 1.0) > 1e-9, "weights that do not sum to 1"),
        (((rows[:, product.num_game_actions:] > 0).any(axis=1)
          & ((rows > 0).sum(axis=1) > 1)), "an ε-switch mixed with other actions"),
    ]
    for bad, what in problems:
        if bad.any():
            p = states[np.flatnonzero(bad)[0]]
            raise DeepCSRLError(f"the randomized strategy has {what} in state {p} "
                                f"({product.describe(p)}): {distribution[p].tolist()}")
    return distribution


def _mixed_controller_mdp(product: ProductGame, distribution: np.ndarray) -> MDP:
    """The environment's MDP when the controller plays ``distribution``: each controller state
    keeps one action (its most likely one) whose successors are those of every action in the
    support, weighted; branching widens to ``K · (largest support)``."""
    controller = product.owner == CONTROLLER
    P, A, K = product.successors.shape
    support = (distribution > 0) & controller[:, None]
    width = max(int(support.sum(axis=1).max(initial=1)), 1)
    successors = np.zeros((P, A, K * width), dtype=product.successors.dtype)
    probabilities = np.zeros((P, A, K * width))
    successors[:, :, :K], probabilities[:, :, :K] = product.successors, product.probabilities
    kept = distribution.argmax(axis=1)
    states = np.flatnonzero(controller)
    successors[states, kept[states]] = 0
    probabilities[states, kept[states]] = 0.0
    slot = np.zeros(P, dtype=np.int64)  # next free block of K columns per controller state
    for a in range(A):
        chosen = states[support[states, a]]
        columns = slot[chosen, None] * K + np.arange(K)[None, :]  # [m, K]
        successors[chosen[:, None], kept[chosen, None], columns] = product.successors[chosen, a]
        probabilities[chosen[:, None], kept[chosen, None], columns] = (
            distribution[chosen, a, None] * product.probabilities[chosen, a])
        slot[chosen] += 1
    return MDP(successors, probabilities, fix_strategy(product, kept, CONTROLLER))


def environment_objective(product: ProductGame, strategy: np.ndarray,
                          sources: np.ndarray | None = None) -> tuple[MDP, np.ndarray, np.ndarray]:
    """What the environment maximizes against a controller strategy (see
    :func:`certified_probability` for ``strategy`` and ``sources``): the probability of reaching
    ``target`` in ``mdp``, the product with the controller's choices fixed, restricted to the
    ``keep`` states (``bool [P]``, all without ``sources``) and renumbered in order.

    Returns:
        ``(mdp, target [m], keep [P])``; ``target`` are the states of the environment's winning
        end components (the Streett complement ``∀i: Inf(C_i) | Fin(B_i)`` of the formula).
    """
    controller = product.owner == CONTROLLER
    if np.ndim(strategy) == 2:
        distribution = check_distribution(product, strategy)
        switches = (distribution[:, product.num_game_actions:] > 0).any(axis=1)
        mdp = _mixed_controller_mdp(product, distribution)
    else:
        strategy = _check_strategy(product, strategy, CONTROLLER)
        switches = product.is_epsilon(strategy)
        mdp = MDP(product.successors, product.probabilities,
                  fix_strategy(product, strategy, CONTROLLER))
    steps = ~product.is_dummy & ~(controller & switches)
    fin, inf = product.fin & steps[:, None], product.inf & steps[:, None]
    if sources is None:
        keep = np.ones(product.num_states, dtype=bool)
    else:
        start = np.zeros(product.num_states, dtype=bool)
        start[np.asarray(sources, dtype=np.int64)] = True
        keep = reachable_from(mdp, start)
        mdp, fin, inf = restrict(mdp, keep), fin[keep], inf[keep]
    return mdp, streett_winning_components(mdp, fin, inf), keep


def certified_probability(product: ProductGame, strategy: np.ndarray,
                          sources: np.ndarray | None = None, backend: str = "auto",
                          environment_strategy: np.ndarray | None = None) -> np.ndarray:
    """Worst-case probability of satisfying the formula under a controller strategy.

    Args:
        strategy: pure, ``int [P]``: the controller's action at each of its states; or
            randomized, ``float [P, A*]``: a distribution over each controller state's actions
            (see :func:`check_distribution`). Entries at environment states are ignored.
        sources: product states (indices) to certify; None: all. The probability at a state
            depends only on the states that the strategy (and any environment move) can reach
            from it, so only that sub-game is solved (exact, not an approximation), which is
            what makes certification cheap when the strategy keeps to a small part of a large
            product.
        backend: how the environment's maximal reachability is solved
            (:data:`deepcsrl.exact.mdp.BACKENDS`). With ``auto`` and ``sources`` given, native
            policy iteration goes first and Storm answers where it gives up; without
            ``sources``, Storm first. Measured at N = 20 (``scripts/bench_certify.py``):
            learned and random strategies restricted to the evaluated states, 21 of them, 162 s
            native against 250 s Storm first in session 28 (at most 14 s against 62 s: Storm's
            value iteration stalls on some until its time limit), 134 s with this order in
            session 29; the optimum's whole-product
            certifications of discounted-optimal strategies (session 29, ``solve.py
            +exp=adversary20``'s two settings), Storm 19.2 and 7.5 s against native 17.1 and
            13.2 s.
        environment_strategy: ``int [P]``, e.g. the environment's half of the discounted
            solution ``strategy`` comes from: where it applies it starts native policy
            iteration (the result is the same; N = 20: see :func:`optimum_bounds`).

    Returns:
        ``float64 [P]``: from each product state, the minimum over all environment strategies
        (with any memory) of the probability that the play satisfies the formula; ``nan`` at
        states not reachable from ``sources``.
    """
    mdp, target, keep = environment_objective(product, strategy, sources)
    start = None if environment_strategy is None else np.asarray(environment_strategy)[keep]
    environment_wins = max_reachability_values(mdp, target, backend, initial_strategy=start,
                                               native_first=sources is not None)
    certified = np.full(product.num_states, np.nan)
    certified[keep] = np.clip(1.0 - environment_wins, 0.0, 1.0)
    return certified


def _best_response_mdp(product: ProductGame, strategy: np.ndarray) -> tuple[MDP, np.ndarray]:
    """The controller's MDP against a fixed environment strategy (no copy switches) and the
    states of its winning end components, ``bool [P]``: its best response reaches them."""
    strategy = _check_strategy(product, strategy, ENVIRONMENT)
    no_switches = product.action_mask.copy()
    no_switches[:, product.num_game_actions:] &= product.is_dummy[:, None]
    mask = fix_strategy(product, strategy, ENVIRONMENT, no_switches)
    mdp = MDP(product.successors, product.probabilities, mask)
    return mdp, rabin_winning_components(mdp, product.fin, product.inf)


def best_response_probability(product: ProductGame, strategy: np.ndarray,
                              backend: str = "native",
                              controller_strategy: np.ndarray | None = None) -> np.ndarray:
    """Best probability of satisfying the formula against a fixed environment strategy.

    The controller plays any strategy but never switches copies, so in copy ``c`` it faces the
    environment strategy ``strategy(·, ·, c)``: a strategy of the original game with the DRA state
    as memory. Returns ``float64 [P]`` (``nan`` at dummy states). ``controller_strategy`` (``int
    [P]``, e.g. the controller's half of the discounted solution ``strategy`` comes from) starts
    native policy iteration where it applies: at N = 20 it needs fewer evaluations than
    starting from moves towards the target; the result is the same.
    """
    mdp, target = _best_response_mdp(product, strategy)
    values = max_reachability_values(mdp, target, backend, initial_strategy=controller_strategy)
    return np.where(product.is_dummy, np.nan, values)


def proven_best_response_bound(product: ProductGame, strategy: np.ndarray, lower: np.ndarray,
                               margins: Sequence[float] = (PROOF_MARGIN,)) -> np.ndarray | None:
    """A proof that the best response to ``strategy`` is nowhere above ``lower + margin``, for
    the first of ``margins`` that can be proven, without solving for it: ``float64 [P]`` (``nan``
    at dummy states), the proven bound, or None where no margin passes — ``lower`` is below the
    best response by more somewhere, or too close to it for a few backups to show
    (:func:`~deepcsrl.exact.mdp.verify_upper_bound`).

    ``lower`` is ``float64 [P]`` with ``nan`` at dummies, typically a lower bound on the optimum:
    where it passes, the bounds meet at every state for the price of a few Bellman backups.
    """
    mdp, target = _best_response_mdp(product, strategy)
    zero = ~can_reach(mdp, target)
    # dummies are unreachable without switches: 1 there is sound and constrains nothing
    values = np.where(product.is_dummy, 1.0, lower)
    for margin in margins:
        proven = verify_upper_bound(mdp, target, zero, values, margin, sweeps=PROBE_SWEEPS)
        if proven is not None:
            return np.where(product.is_dummy, np.nan, proven)
    return None


def upper_bound_from_environment(product: ProductGame, strategy: np.ndarray,
                                 backend: str = "native",
                                 controller_strategy: np.ndarray | None = None) -> np.ndarray:
    """Upper bound on the optimum at every real product state ``(s, q, i)``: the smallest best
    response over the copies' environment strategies at ``(s, q)``. ``nan`` at dummies.

    Native by default, like :func:`best_response_probability` (``controller_strategy`` is its
    starting point): Storm's value iteration converges slowly on the controller's best-response
    MDPs (N = 20: over 15 minutes, native ~4)."""
    return _smallest_over_copies(product, best_response_probability(
        product, strategy, backend, controller_strategy))


def proven_upper_bound(product: ProductGame, strategy: np.ndarray, lower: np.ndarray,
                       margins: Sequence[float] = (PROOF_MARGIN,)) -> np.ndarray | None:
    """:func:`upper_bound_from_environment` without solving the best response: proven nowhere
    above ``lower`` plus one of ``margins`` (:func:`proven_best_response_bound`), or None."""
    response = proven_best_response_bound(product, strategy, lower, margins)
    return None if response is None else _smallest_over_copies(product, response)


def _smallest_over_copies(product: ProductGame, response: np.ndarray) -> np.ndarray:
    """``float64 [P]``: at each real ``(s, q, i)`` the smallest of ``response`` over the copies
    of ``(s, q)``; ``nan`` at dummies."""
    upper = np.full(product.num_states, np.inf)
    real = ~product.is_dummy
    s, q = product.game_state, product.dra_state
    for c in range(product.num_pairs):
        index = product.encode(s, q, c)
        known = real & (index >= 0)
        upper[known] = np.minimum(upper[known], response[index[known]])
    return np.where(real, upper, np.nan)


@dataclass
class BoundsAttempt:
    """One solve at one set of discounts."""

    discounts: Discounts
    solution: DiscountedSolution
    lower: np.ndarray
    upper: np.ndarray
    seconds: float
    """Wall time from its discounted solve's start to its bounds (from
    :data:`PARALLEL_FROM` states it overlaps the next setting's solve)."""
    upper_by: str = "best response"
    """How ``upper`` was found (:data:`UPPER_BY`)."""

    @property
    def gap(self) -> float:
        return float(np.nanmax(self.upper - self.lower))


UPPER_BY = {
    "proof": "the lower bound, proven by a few backups",
    "best response": "the best response, solved",
    "skipped": "1, left to the next discounts",
    "failed": "1, the best response could not be solved",
}
"""What ``BoundsAttempt.upper_by`` may say."""


@dataclass
class OptimumBounds:
    """Certified bounds on the optimal satisfaction probability at every product state.

    Attributes:
        product: the product at the first discounts (all attempts share its state indices).
        lower, upper: ``float64 [P]`` (``nan`` at dummy states); ``lower`` is achieved by a
            strategy found, ``upper`` holds against every controller strategy.
        attempts: every discount setting tried, in order.
        certified_by: the discounts whose discounted-optimal strategy closed the gap, or None.
        cached_from: the cache file these bounds were read from (None: solved in this process;
            see :mod:`deepcsrl.exact.cache`).
    """

    product: ProductGame
    lower: np.ndarray
    upper: np.ndarray
    attempts: list[BoundsAttempt] = field(default_factory=list)
    certified_by: Discounts | None = None
    cached_from: str | None = None

    @property
    def exact(self) -> bool:
        """Whether lower and upper meet at every state (the optimum is known exactly)."""
        return self.gap <= EXACT_TOLERANCE

    @property
    def gap(self) -> float:
        return float(np.nanmax(self.upper - self.lower))

    def at(self, state: int) -> tuple[float, float]:
        return float(self.lower[state]), float(self.upper[state])


def _bound_or_none(bound: Callable[..., np.ndarray], product: ProductGame,
                   strategy: np.ndarray, backend: str, what: str, **options) -> np.ndarray | None:
    """``bound(product, strategy, backend=backend, **options)``, or None where the exact module
    cannot compute it (logged: the caller uses the trivial bound there)."""
    try:
        return bound(product, strategy, backend=backend, **options)
    except SolverError as failure:
        log.warning("%s could not be computed (%s); using the trivial bound there", what, failure)
        return None


def _solve_skipped_best_responses(result: OptimumBounds, product: ProductGame,
                                  backend: str) -> None:
    """Where the last setting's best response could not be solved, solve the skipped ones',
    latest first, until one is: at N = 25 (session 26) the last one's failed where the first
    one's had given the bound. The product's states are the same at every setting."""
    for attempt in reversed(result.attempts[:-1]):
        if attempt.upper_by != "skipped":
            continue
        # the solution's controller half starts the best response (the same array)
        upper = _bound_or_none(upper_bound_from_environment, product, attempt.solution.strategy,
                               backend, f"the upper bound at {attempt.discounts}",
                               controller_strategy=attempt.solution.strategy)
        if upper is not None:
            attempt.upper, attempt.upper_by = upper, "best response"
            result.upper = np.fmin(result.upper, upper)
            return


PARALLEL_FROM = 100_000
"""Products at least this large certify each discount setting's lower bound in a forked child,
beside the next setting's discounted solve (and, at the last setting, beside the best response):
two cores at work where there was one. N = 20 (session 30, two cores): the first certification
beside the second solve 12.0 s where one after the other took 19.7 s; the last certification
beside the best response 13.8 s instead of 17.7 s. The work done beside a certification is
speculative — dropped, with the same bounds as one at a time, when the certification shows the
bounds already meet — and a smaller product solves in seconds, where a fork and wasted work cost
more than they save."""


class _Attempt:
    """One discount setting's attempt between its discounted solve and its bounds: its lower
    bound certified here or in a forked child (``in_child``), the best response solved beside it
    where :meth:`solve_best_response` is called before :meth:`finish`."""

    def __init__(self, product: ProductGame, discounts: Discounts, solution: DiscountedSolution,
                 started: float, last: bool, backend: str, in_child: bool) -> None:
        self.product, self.discounts, self.solution = product, discounts, solution
        self.started, self.last = started, last
        self.best_response: np.ndarray | None = None  # None once solved: it failed
        self.best_response_solved = False

        def lower() -> np.ndarray | None:
            if in_child:  # beside the parent's work: one BLAS thread each (deepcsrl.threads)
                limit_blas_threads(1)
            # the solution's environment half (the same array) starts the certification's solve
            return _bound_or_none(certified_probability, product, solution.strategy, backend,
                                  f"the lower bound at {discounts}",
                                  environment_strategy=solution.strategy)

        self._lower = ChildCall(lower, daemon=False) if in_child else None
        self._lower_now = None if in_child else lower()

    def cancel(self) -> None:
        """Stop the child's certification if it still runs (the solve was interrupted)."""
        if self._lower is not None:
            self._lower.cancel()

    def solve_best_response(self, upper_backend: str) -> None:
        """The upper bound from the controller's best response (None where it fails)."""
        # the solution's controller half (the same array) starts the best response
        self.best_response = _bound_or_none(
            upper_bound_from_environment, self.product, self.solution.strategy, upper_backend,
            f"the upper bound at {self.discounts}", controller_strategy=self.solution.strategy)
        self.best_response_solved = True

    def finish(self, result: OptimumBounds | None, on_attempt, tolerance: float,
               upper_backend: str) -> OptimumBounds:
        """This attempt's bounds, combined into ``result`` (a new one if None)."""
        product, solution, discounts = self.product, self.solution, self.discounts
        if self._lower is not None:
            try:
                lower = self._lower.result()[1]
            except ChildFailed as failure:
                log.warning("the lower bound at %s could not be computed (%s); using the "
                            "trivial bound there", discounts, failure)
                lower = None
        else:
            lower = self._lower_now
        lower = np.where(product.is_dummy, np.nan, 0.0 if lower is None else lower)
        trivial = np.where(product.is_dummy, np.nan, 1.0)
        # Where the lower bound is already the optimum, a few backups prove it: no solve.
        upper, upper_by = proven_upper_bound(product, solution.strategy, lower,
                                             (PROOF_MARGIN, tolerance / 2)), "proof"
        if upper is None and not self.last:
            # Measured (N = 5 to 10): the last setting's best response alone gives the combined
            # upper bound to 1e-16; at N = 20 the first one's solve fails after minutes.
            upper, upper_by = trivial, "skipped"
            log.info("bounds at %s do not meet; the upper bound is left to the next discounts",
                     discounts)
        elif upper is None:
            if not self.best_response_solved:  # not solved beside the certification
                self.solve_best_response(upper_backend)
            upper, upper_by = ((trivial, "failed") if self.best_response is None
                               else (self.best_response, "best response"))
        attempt = BoundsAttempt(discounts, solution, lower, upper,
                                time.perf_counter() - self.started, upper_by)
        if on_attempt is not None:
            on_attempt(attempt)
        if result is None:
            result = OptimumBounds(product, lower.copy(), upper.copy())
        else:
            result.lower = np.fmax(result.lower, lower)
            result.upper = np.fmin(result.upper, upper)
        result.attempts.append(attempt)
        if attempt.gap <= tolerance:
            result.certified_by = discounts
        return result


def optimum_bounds(
    game: StochasticGame,
    automaton: RabinAutomaton,
    discount_schedule: Sequence[Discounts | Sequence[float]] = TIGHTER_DISCOUNTS,
    max_states: int = DEFAULT_MAX_STATES,
    tolerance: float = EXACT_TOLERANCE,
    on_attempt: Callable[[BoundsAttempt], None] | None = None,
    backend: str = "auto",
) -> OptimumBounds:
    """Bounds on the optimum, tightening the discounts until they meet at every state.

    Each attempt solves the discounted game, certifies its controller strategy (lower bound) and
    answers its environment strategy with the controller's best response (upper bound). Bounds
    from all attempts are combined state by state. Stops at the first attempt whose own bounds
    meet everywhere to ``tolerance``. The best response is solved only where it is needed
    (``BoundsAttempt.upper_by``): first a few backups try to prove the lower bound an upper
    bound too (then the bounds meet); where that fails, every attempt but the last leaves its
    upper bound at 1, because the last one's best response gave the combined bound alone on
    every product measured (and at N = 20 the first one's takes minutes to fail). ``on_attempt``
    is called after each attempt (progress).
    ``backend`` solves the maximal reachability of the lower bound's certification
    (:data:`deepcsrl.exact.mdp.BACKENDS`); the upper bound's is solved natively unless
    ``backend="storm"``: Storm's value iteration converges slowly on the controller's
    best-response MDPs (N = 20: over 15 minutes, where native policy iteration takes ~4).

    From :data:`PARALLEL_FROM` product states each setting's lower bound is certified in a forked
    child beside the next setting's solve (the last one's beside its best response): the same
    bounds, two cores at work.

    A bound the exact module cannot compute (:class:`~deepcsrl.errors.SolverError`, e.g. values
    it cannot prove) is replaced by the trivial one for that attempt — 0 below, 1 above, still
    sound — and logged; the other attempts' bounds still tighten it.
    """
    upper_backend = "storm" if backend == "storm" else "native"
    schedule = [d if isinstance(d, Discounts) else Discounts(*d) for d in discount_schedule]
    result: OptimumBounds | None = None
    waiting: _Attempt | None = None  # solved, its lower bound still being certified
    warm = None  # the previous discounts' strategies, usually nearly optimal here too
    try:  # an interrupted solve (Ctrl-C, an error) leaves no child certifying behind
        for number, discounts in enumerate(schedule, 1):
            last = number == len(schedule)
            started = time.perf_counter()
            product = build_product(game, automaton, discounts, max_states=max_states)
            parallel = product.num_states >= PARALLEL_FROM
            if waiting is not None and not parallel:  # one thing at a time: the previous first
                result = waiting.finish(result, on_attempt, tolerance, upper_backend)
                if result.certified_by is not None:
                    break
            # beside a child's certification both use one BLAS thread (two cores, two processes)
            with blas_threads(1) if waiting is not None and parallel else nullcontext():
                solution = solve_discounted(product, initial_strategy=warm)
            warm = solution.strategy
            if waiting is not None and parallel:  # certified beside this solve
                result = waiting.finish(result, on_attempt, tolerance, upper_backend)
                if result.certified_by is not None:
                    break  # this solve was speculative: the previous discounts settled it
            waiting = _Attempt(product, discounts, solution, started, last, backend,
                               in_child=parallel)
            if last and parallel:
                # the best response is needed unless the bounds meet (known once the lower bound
                # is): solved beside the certification, dropped if they do
                with blas_threads(1):
                    waiting.solve_best_response(upper_backend)
    except BaseException:
        if waiting is not None:
            waiting.cancel()
        raise
    if waiting is not None and (result is None or result.certified_by is None):
        result = waiting.finish(result, on_attempt, tolerance, upper_backend)
    assert result is not None, "the discount schedule is empty"
    if result.attempts[-1].upper_by == "failed":
        _solve_skipped_best_responses(result, product, upper_backend)
    return result
