"""Sparse MDP building blocks on padded arrays: end components and maximal reachability.

An MDP here is ``(successors [n, A, K], probabilities [n, A, K], mask [n, A])`` like a game's, with
every state's choice made by one maximizing player (a strategy fixed elsewhere is a mask with one
action). Everything is vectorized with numpy and scipy's sparse graph algorithms; no dense
``n × n`` matrix is ever formed.
"""

from __future__ import annotations

import hashlib
import logging
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from deepcsrl.errors import DeepCSRLError, SolverError
from deepcsrl.exact import linear, storm
from deepcsrl.exact.rows import all_last, row_max
from deepcsrl.graphs import reachable

log = logging.getLogger(__name__)

COARSE_TOLERANCE = 1e-9
"""Smallest gain a policy-iteration switch needs after a strict iteration failed (see
:func:`max_reachability`)."""

ACCURATE_TOLERANCE = 1e-13
"""Smallest gain a policy-iteration switch needs once evaluations are accurate (see
:func:`max_reachability`)."""

VERIFY_MARGIN = 1e-9
"""How far above the values :func:`max_reachability` returns it proves the maximum cannot be."""

FALLBACK_MARGINS = (1e-8, 1e-7, 1e-6)
"""Wider margins :func:`max_reachability` tries, in turn, where ``VERIFY_MARGIN`` cannot be
proven; with one of them it returns the proven upper bound itself (within that margin of the
maximum, and on the safe side of it for every caller: a certificate one minus an environment's
maximum, an optimum's upper bound a controller's). Seen at N = 20 (session 26): a trained
network's certification whose policy iteration stopped where one backup still raised 49,193
values by up to 9.9e-13, under its 1e-12 switching tolerance, and 200 backups could not prove
1e-9 — nor any of these margins. The accurate second phase of :func:`max_reachability` solves
that one (session 27); the margins stay as the last resort before refusing."""

VERIFY_SWEEPS = 200
"""Bellman backups :func:`verify_upper_bound` tries before it gives up."""

ROUNDING = 1e-13
"""Slack for float round-off when :func:`verify_upper_bound` compares a backup with its input.
Inside an end component a backup of equal values is an average of them, which float sums miss
by a few ulps (2e-15 seen at N = 10), so an exact comparison fails on exact values."""


BACKENDS = ("auto", "storm", "native")
"""How :func:`max_reachability_values` solves: ``storm`` (Storm's topological value iteration,
proven like the native solver's values: :func:`storm_max_reachability`), ``native``
(:func:`max_reachability`, policy iteration with sparse linear solves), ``auto`` (Storm when
stormpy is installed, native otherwise and where Storm gives up: its time limit, or values that
cannot be proven; for certifications restricted to what a strategy reaches from given states, a
run's evaluations, native first and Storm where it gives up: see
:func:`~deepcsrl.exact.certify.certified_probability`)."""


def check_backend(backend: str) -> str:
    """``backend`` if it is one of :data:`BACKENDS` and can run here, else a clear error."""
    if backend not in BACKENDS:
        raise DeepCSRLError(f"exact.backend={backend!r} is not one of {', '.join(BACKENDS)}")
    if backend == "storm" and not storm.available():
        raise DeepCSRLError("exact.backend=storm needs Storm's Python bindings, stormpy 2.0 or "
                            "later: pip install 'stormpy>=2' (or use exact.backend=auto or "
                            "native)")
    return backend


@dataclass(frozen=True)
class MDP:
    """Padded transition arrays; ``mask[p, a]`` says action ``a`` is available in ``p``."""

    successors: np.ndarray
    probabilities: np.ndarray
    mask: np.ndarray

    @property
    def num_states(self) -> int:
        return int(self.mask.shape[0])

    @cached_property
    def expectation(self) -> csr_matrix:
        """``[n·A, n]``: row ``p·A + a`` holds the successor probabilities of action ``a`` in
        ``p`` (empty where unavailable), so that one sparse product gives every action's
        expected value. Built once per MDP: policy iteration and its check take tens to hundreds
        of such backups of the same MDP, and the gather of ``[n, A, K]`` values each time was
        the larger part of a backup (N = 25: 90 ms)."""
        n, A, K = self.successors.shape
        used = (self.probabilities > 0) & self.mask[:, :, None]
        pair = np.broadcast_to(np.arange(n * A).reshape(n, A, 1), (n, A, K))
        return csr_matrix((self.probabilities[used], (pair[used], self.successors[used])),
                          shape=(n * A, n))

    def edges(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(source, target)`` of every positive-probability edge of the allowed ``actions``."""
        used = actions[:, :, None] & (self.probabilities > 0)
        flat = np.flatnonzero(used)  # row-major: source-major, as the boolean index was
        return flat // (used.shape[1] * used.shape[2]), self.successors.reshape(-1)[flat]

    def stays_within(self, actions: np.ndarray, label: np.ndarray,
                     own: np.ndarray | None = None) -> np.ndarray:
        """``bool [n, A]``: every successor of the action has the same ``label`` as its source
        (``label < 0`` means outside everything). ``own`` (default ``label``) is the label of
        this MDP's states where they are rows of a larger one whose states ``label`` labels
        (successors keep the larger MDP's numbering, as in :func:`end_components`)."""
        own = label if own is None else own
        same = (label[self.successors] == own[:, None, None]) | (self.probabilities <= 0)
        return actions & all_last(same) & (own >= 0)[:, None]

    def playing(self, strategy: np.ndarray) -> MDP:
        """The MDP with one action per state, ``strategy``'s (``int [n]``); a state whose action
        is unavailable or out of range has none."""
        every = np.arange(self.num_states)
        valid = (strategy >= 0) & (strategy < self.mask.shape[1])
        action = np.where(valid, strategy, 0)
        return MDP(self.successors[every, action][:, None],
                   self.probabilities[every, action][:, None],
                   (valid & self.mask[every, action])[:, None])


def end_components(mdp: MDP, allowed: np.ndarray, actions: np.ndarray | None = None):
    """Maximal end components of the sub-MDP on the ``allowed`` states.

    The classic decomposition (de Alfaro 1997): strongly connected components of the graph of the
    actions that stay inside their component, dropping the others, until nothing changes. Only
    the components where something changed are decomposed again: a component whose every state
    keeps an action and every action stays inside is final, whatever happens elsewhere (at
    N = 20 most components are final after the first round, and each round's full graph was
    most of a certification's time).

    Args:
        allowed: ``bool [n]``.
        actions: ``bool [n, A]`` to start from (default: ``mdp.mask``).

    Returns:
        ``(component [n], actions [n, A])``: component id of each state in some MEC (``-1``
        otherwise, ids are arbitrary non-negative ints) and the actions that stay inside it.
    """
    actions = (mdp.mask if actions is None else actions) & allowed[:, None]
    label = np.where(allowed, 0, -1)
    actions = mdp.stays_within(actions, label)
    todo = np.flatnonzero(allowed)  # states whose component may still split
    while todo.size:
        kept = actions[todo]  # [m, A]: each stays inside the state's current component
        position = np.full(mdp.num_states, -1)
        position[todo] = np.arange(todo.size)
        # the components being split consist of ``todo`` states only, so all edges stay there
        sub = MDP(mdp.successors[todo], mdp.probabilities[todo], kept)
        sources, targets = sub.edges(kept)
        graph = csr_matrix((np.ones(len(sources), dtype=np.int8),
                            (sources, position[targets])), shape=(todo.size, todo.size))
        _, scc = connected_components(graph, directed=True, connection="strong")
        fresh = np.where(kept.any(axis=1), label.max() + 1 + scc, -1)  # new ids, never reused
        label[todo] = fresh
        staying = sub.stays_within(kept, label, own=fresh)
        actions[todo] = staying
        changed = (staying != kept).any(axis=1) & (fresh >= 0)
        todo = todo[np.isin(fresh, np.unique(fresh[changed]))]
    return label, actions


def can_reach(mdp: MDP, target: np.ndarray, actions: np.ndarray | None = None) -> np.ndarray:
    """``bool [n]``: states with a path to ``target`` using the given actions (graph reachability).
    """
    sources, targets = mdp.edges(mdp.mask if actions is None else actions)
    # backwards: from the target states along reversed edges
    return reachable(mdp.num_states, targets, sources, np.flatnonzero(target))


def almost_surely_reach(mdp: MDP, target: np.ndarray) -> np.ndarray:
    """``bool [n]``: states from which some strategy reaches ``target`` with probability 1 (the
    graph algorithm "Prob1E" of de Alfaro 1997 / Baier & Katoen, Algorithm 45): the largest set
    ``R`` from whose states ``target`` is reachable using only actions that never leave ``R``."""
    keep = np.ones(mdp.num_states, dtype=bool)
    while True:
        inside = can_reach(mdp, target, _staying_actions(mdp, keep)) & keep
        if np.array_equal(inside, keep):
            return keep
        keep = inside


def _staying_actions(mdp: MDP, region: np.ndarray) -> np.ndarray:
    """``bool [n, A]``: the available actions of ``region``'s states (``bool [n]``) that never
    leave it."""
    return mdp.stays_within(mdp.mask, np.where(region, 0, -1))


def reachable_from(mdp: MDP, sources: np.ndarray) -> np.ndarray:
    """``bool [n]``: states reachable from the ``sources`` (``bool [n]``) with the MDP's actions."""
    edge_sources, edge_targets = mdp.edges(mdp.mask)
    return reachable(mdp.num_states, edge_sources, edge_targets, np.flatnonzero(sources))


def restrict(mdp: MDP, keep: np.ndarray) -> MDP:
    """The sub-MDP on the states ``keep`` (``bool [n]``, closed under the successors of the
    available actions), renumbered in order (state ``np.flatnonzero(keep)[j]`` becomes ``j``);
    unavailable actions keep no successors."""
    position = np.cumsum(keep) - 1  # new index of each kept state
    successors, mask = mdp.successors[keep], mdp.mask[keep]
    used = (mdp.probabilities[keep] > 0) & mask[:, :, None]
    if not keep[successors[used]].all():
        raise ValueError("restrict: the kept states are not closed under their successors")
    return MDP(np.where(used, position[successors], 0),
               np.where(used, mdp.probabilities[keep], 0.0), mask)


def _distance_to(mdp: MDP, target: np.ndarray) -> np.ndarray:
    """Fewest steps from each state to ``target`` over the graph (``inf`` where unreachable)."""
    n = mdp.num_states
    distance = np.full(n, np.inf)
    frontier = target.copy()
    distance[frontier] = 0
    sources, targets = mdp.edges(mdp.mask)
    step = 0
    while frontier.any():
        step += 1
        hit = frontier[targets]
        newly = np.zeros(n, dtype=bool)
        newly[sources[hit]] = True
        newly &= np.isinf(distance)
        distance[newly] = step
        frontier = newly
    return distance


def _closer_strategy(mdp: MDP, target: np.ndarray) -> np.ndarray:
    """``int64 [n]``: an available action with a successor one step closer to ``target`` over
    the graph of ``mdp.mask`` (the first available action where there is none)."""
    distance = _distance_to(mdp, target)
    closer = (distance[mdp.successors] == (distance - 1)[:, None, None]) & (mdp.probabilities > 0)
    closer = closer.any(axis=2) & mdp.mask
    return np.where(closer.any(axis=1), closer.argmax(axis=1), mdp.mask.argmax(axis=1))


def _start_from(mdp: MDP, target: np.ndarray, hint: np.ndarray,
                closer: np.ndarray) -> np.ndarray:
    """``int64 [n]``: ``hint``'s action where it is available and the states playing it have a
    path to ``target`` under it, ``closer``'s (:func:`_closer_strategy`) elsewhere. Still
    proper: a state that keeps ``hint`` reaches the target through states that keep it too, and
    one that does not comes one step closer with positive probability."""
    hint = np.asarray(hint, dtype=np.int64)
    played = mdp.playing(hint)
    keeps = played.mask[:, 0] & can_reach(played, target)
    return np.where(keeps, hint, closer)


def action_values(mdp: MDP, values: np.ndarray) -> np.ndarray:
    """``float64 [n, A]``: expected ``values`` after each action (``-inf`` where unavailable)."""
    q = (mdp.expectation @ values).reshape(mdp.mask.shape)
    return np.where(mdp.mask, q, -np.inf)


def verify_upper_bound(mdp: MDP, target: np.ndarray, zero: np.ndarray, values: np.ndarray,
                       margin: float = VERIFY_MARGIN,
                       sweeps: int = VERIFY_SWEEPS) -> np.ndarray | None:
    """A proof that the maximal probability of reaching ``target`` is nowhere above ``values +
    margin``, or ``None`` where none was found.

    The maximum is the *least* fixed point of the Bellman operator ``T`` on ``[0, 1]^n``, so any
    ``u`` with ``T(u) <= u`` bounds it from above (Knaster–Tarski), whatever end components the
    MDP has. This guesses ``u = values + margin`` and, where a backup still rises above it,
    applies ``T`` again up to ``sweeps`` times (the check of optimistic value iteration,
    Hartmanns & Kaminski, CAV 2020). Values below the maximum by more than ``margin`` can never
    pass: that is what makes a result of policy iteration safe to certify with. (In float
    arithmetic the comparison allows :data:`ROUNDING`; a value short of the maximum hides under
    that slack only where plays stay ~``margin / ROUNDING`` steps among undecided states.)

    Args:
        target, zero: ``bool [n]``: states worth 1, and states that cannot reach ``target``.
        values: ``float64 [n]``, e.g. a strategy's reachability probabilities.

    Returns:
        ``float64 [n]``: the proven upper bound ``u`` (``<= values + margin``), or ``None``.
    """
    undecided = ~target & ~zero
    guess = np.where(target, 1.0, np.where(zero, 0.0, np.minimum(values + margin, 1.0)))
    upper = guess
    for _ in range(sweeps):
        # probabilities are at most 1, so is the maximum: clipping keeps T monotone, same lfp
        backup = np.where(undecided, np.minimum(row_max(action_values(mdp, upper)), 1.0),
                          upper)
        if (backup <= upper + ROUNDING).all():
            return upper
        # the backup where it is lower too: a tighter candidate, still above the maximum if
        # ``upper`` was; never above the guess, which is all the caller is told
        upper = np.minimum(backup, guess)
    return None


def evaluate_reachability(mdp: MDP, strategy: np.ndarray, target: np.ndarray,
                          zero: np.ndarray, guess: np.ndarray | None = None,
                          accurate: bool = False) -> np.ndarray:
    """Probability of reaching ``target`` under a pure strategy, given the states ``zero`` that
    cannot reach it under any strategy.

    States from which the strategy itself has no path to ``target`` get 0 too: without that, a
    strategy that closes a loop never leaving the undecided states (a policy-iteration switch
    on round-off can) makes the linear system singular. (Loops that leave only with a tiny
    probability are :func:`max_reachability`'s to avoid.)

    ``accurate`` solves the components where plays stay long by subtraction-free elimination
    (:func:`deepcsrl.exact.linear.solve_chain`'s accurate mode): slower, and accurate there
    where LU is not."""
    n = mdp.num_states
    values = target.astype(float)
    stuck = ~can_reach(mdp.playing(strategy), target)  # a quarter of the MDP's edges
    maybe = np.flatnonzero(~target & ~zero & ~stuck)
    if maybe.size == 0:
        return values
    succ = mdp.successors[maybe, strategy[maybe]]  # [m, K]
    prob = mdp.probabilities[maybe, strategy[maybe]]  # [m, K]
    position = np.full(n, -1)
    position[maybe] = np.arange(maybe.size)
    inside = (position[succ] >= 0) & (prob > 0)
    rows = np.broadcast_to(np.arange(maybe.size)[:, None], succ.shape)
    matrix = csr_matrix((prob[inside], (rows[inside], position[succ][inside])),
                        shape=(maybe.size, maybe.size))
    rhs = (prob * target[succ]).sum(axis=1)
    # to the target, zero or stuck states: summed from those probabilities, never 1 - the rest
    leave = np.where(inside, 0.0, prob).sum(axis=1) if accurate else None
    # States with one action (the fixed player's, in a game's MDP) go into their predecessors'
    # rows where they have no edge to one another: in the alternating product games that halves
    # the system and squares its contraction (linear.solve_chain). N = 20, session 30: the
    # optimum's best response 24 -> 15 s, a whole-product certification 17.6 -> 12.4 s, and the
    # best response's values nearer an accurate evaluation of the same strategy (5.6e-12 against
    # 8.3e-10 below it without).
    fixed = mdp.mask[maybe].sum(axis=1) == 1
    values[maybe] = linear.solve_chain(matrix, rhs, None if guess is None else guess[maybe],
                                       leave, substitute=fixed)
    return values


def max_reachability_values(mdp: MDP, target: np.ndarray, backend: str = "auto",
                            initial_strategy: np.ndarray | None = None,
                            native_first: bool = False) -> np.ndarray:
    """Maximal probability of reaching ``target`` (``bool [n]``) from every state, ``float64
    [n]``, by the ``backend`` (see :data:`BACKENDS`; the two agree to ~1e-12, tested);
    ``initial_strategy`` starts native policy iteration (:func:`max_reachability`).
    ``native_first`` turns ``auto``'s order round: native policy iteration first, Storm where it
    gives up (a run's certifications of learned strategies, see
    :func:`~deepcsrl.exact.certify.certified_probability`).

    Raises:
        SolverError: the backend could not compute it (``auto`` tries the other after the first).
    """
    check_backend(backend)
    solvers = {"Storm": lambda: storm_max_reachability(mdp, target),
               "native policy iteration":
                   lambda: max_reachability(mdp, target, initial_strategy=initial_strategy)[0]}
    if backend != "auto":
        order = ["Storm" if backend == "storm" else "native policy iteration"]
    elif not storm.available():
        order = ["native policy iteration"]
    else:
        order = ["Storm", "native policy iteration"][::-1 if native_first else 1]
    for first, then in zip(order, order[1:]):
        try:
            return solvers[first]()
        except SolverError as failure:
            log.warning("%s; solving by %s instead", failure, then)
    return solvers[order[-1]]()


def storm_max_reachability(mdp: MDP, target: np.ndarray) -> np.ndarray:
    """Storm's maximal reachability (:func:`deepcsrl.exact.storm.max_reachability`), ``float64
    [n]``, accepted only with the proof :func:`max_reachability`'s values pass: the maximum is
    nowhere above them by more than :data:`VERIFY_MARGIN` (:func:`verify_upper_bound`). Storm's
    value iteration from below stays below the maximum (up to round-off), so the values are within
    the margin under it, the native solver's guarantee; the proof costs a few backups (N = 20:
    ~0.5 s of a 4–8 s certification).

    Raises:
        SolverError: Storm failed or ran out of time, or its values could not be proven (value
            iteration stopped short of the maximum where plays stay long).
    """
    values = storm.max_reachability(mdp, target)
    zero = ~can_reach(mdp, target)
    values = np.where(target, 1.0, np.where(zero, 0.0, values))
    if verify_upper_bound(mdp, target, zero, values) is None:
        raise SolverError(f"Storm's values on {mdp.num_states} states could not be proven within "
                          f"{VERIFY_MARGIN:.0e} of the maximum (its value iteration stopped short "
                          f"of it)")
    return values


def max_reachability(mdp: MDP, target: np.ndarray, tolerance: float = 1e-12,
                     max_iterations: int = 1000,
                     coarse_tolerance: float = COARSE_TOLERANCE,
                     accurate_tolerance: float = ACCURATE_TOLERANCE,
                     initial_strategy: np.ndarray | None = None,
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Maximal probability of reaching ``target`` from every state, by policy iteration.

    The first strategy moves closer to the target (so it reaches target or a zero state almost
    surely and its linear system is non-singular); strict improvements keep that property in
    exact arithmetic. ``initial_strategy`` (``int [n]``, e.g. a discounted game's solution)
    replaces it wherever it is available and has a path to the target
    (:func:`_start_from`): fewer iterations (N = 20's best response: 18 instead of 22), the
    same result. In floating point, switches on gains at the ``tolerance`` can close loops that
    leave the undecided states only with probability ~10^-12 per step (seen on N = 20 products:
    BiCGSTAB diverges on the nearly singular system). When an evaluation fails so,
    the iteration goes back to the last strategy it could evaluate and from then on switches
    only on gains above ``coarse_tolerance`` (logged). Results are unchanged wherever the
    strict iteration succeeds. After such a back-off the values are a strategy's, hence never
    above the maximum, but they can be below it by far more than ``coarse_tolerance``: gains
    under it add up along long paths (N = 20, session 11: 3.6e-4 below at 286,856 states after a
    warm start that backed off). The check below refuses such values. A strategy met again is
    the other sign of round-off (strict improvements never return to one): the iteration then
    switches only on gains above ``coarse_tolerance`` from there (logged), and a cycle even so
    raises.

    States that reach ``target`` almost surely are found by graph (:func:`almost_surely_reach`)
    and join it before the iteration, as in Storm and PRISM. Without that, regions worth exactly
    1 whose plays need a long run of rare moves to arrive were the iteration's trouble: proper
    strategies there take ~10^10 steps to arrive, so even LU's values carry errors above 10^-10,
    and on an N = 10 certification the strict iteration cycled (period 15, 1,000 iterations)
    while the coarse one stopped 0.35 below the maximum (Storm: 1.0).

    The result is checked before it is returned: :func:`verify_upper_bound` proves the maximum
    at most ``VERIFY_MARGIN`` above the values everywhere (values attained by the strategy, so
    never above the maximum). Where it cannot, the iteration goes on once more from there with
    accurate evaluations (:func:`evaluate_reachability`'s ``accurate``: components where plays
    stay long solved by subtraction-free elimination) and switches on gains above
    ``accurate_tolerance``. That is for regions a strategy leaves only after ~10^8 steps: LU's
    values there are off by ~10^-8, and a gain of 10^-12 per step, under ``tolerance``, adds up
    over those steps to a large difference (an N = 20 certification, session 27: switching the
    54 states whose gains of at most 9.9e-13 had been left raised other values by up to 0.07;
    evaluated accurately, six more iterations reached proven values, in 8 s). Where that does not
    prove either, the wider :data:`FALLBACK_MARGINS` are tried and the first proven upper bound
    is returned instead (logged); a result none of them proves raises instead of being
    returned.

    Returns:
        ``(values [n], strategy [n])``.

    Raises:
        SolverError: no convergence, or values the check could not prove near the maximum.
    """
    sure = almost_surely_reach(mdp, target)
    # where the target is reached almost surely: an action that never leaves that region and
    # comes one step closer inside it (so it does reach the target w.p. 1; iteration keeps it)
    staying = MDP(mdp.successors, mdp.probabilities, _staying_actions(mdp, sure))
    inside = _closer_strategy(staying, target)
    target = sure
    zero = ~can_reach(mdp, target)
    undecided = ~target & ~zero
    strategy = np.where(sure, inside, _closer_strategy(mdp, target))
    if initial_strategy is not None:
        strategy = np.where(sure, strategy, _start_from(mdp, target, initial_strategy, strategy))
    values, solved = None, None  # solved: (strategy, values) of the last evaluation that worked
    accurate = False
    visited = {_fingerprint(strategy)}
    for _ in range(max_iterations):
        try:
            values = evaluate_reachability(mdp, strategy, target, zero, guess=values,
                                           accurate=accurate)
            solved = (strategy, values)
        except SolverError as failure:
            if solved is None or tolerance >= coarse_tolerance:
                raise
            log.warning("max_reachability: %s after switches on gains of %.0e; back to the last "
                        "strategy evaluated, switching only on gains above %.0e", failure,
                        tolerance, coarse_tolerance)
            (strategy, values), tolerance = solved, coarse_tolerance
            visited = {_fingerprint(strategy)}
        q = action_values(mdp, values)
        current = q[np.arange(mdp.num_states), strategy]
        best = row_max(q)
        better = (best > current + tolerance) & undecided
        if not better.any():
            if verify_upper_bound(mdp, target, zero, values) is not None:
                return values, strategy
            if not accurate:
                log.info("max_reachability: values not proven within %.0e; evaluating again "
                         "with slow components solved by elimination, switching on gains "
                         "above %.0e", VERIFY_MARGIN, accurate_tolerance)
                accurate, tolerance = True, min(tolerance, accurate_tolerance)
                # other evaluations from here: a strategy met again is no cycle yet
                visited = {_fingerprint(strategy)}
                continue
            rise = np.where(undecided, best - values, 0.0)
            stopped = (f"policy iteration stopped at values that could not be proven within "
                       f"{VERIFY_MARGIN:.0e} of the maximum (switches on gains above "
                       f"{tolerance:.0e}; one backup still raises {int((rise > 0).sum())} values, "
                       f"by up to {rise.max():.1e})")
            for margin in FALLBACK_MARGINS:
                upper = verify_upper_bound(mdp, target, zero, values, margin)
                if upper is not None:
                    log.warning("max_reachability: %s; proven within %.0e instead, and returning "
                                "that upper bound", stopped, margin)
                    return upper, strategy
            raise SolverError(f"max_reachability: {stopped}, nor within "
                              f"{FALLBACK_MARGINS[-1]:.0e}; refusing them rather than certify "
                              f"too high")
        strategy = np.where(better, q.argmax(axis=1), strategy)
        fingerprint = _fingerprint(strategy)
        if fingerprint in visited:  # gains that were round-off: the values cannot have risen
            if tolerance >= coarse_tolerance:
                raise SolverError(f"max_reachability: policy iteration cycles through strategies "
                                  f"even on gains above {tolerance:.0e}")
            log.warning("max_reachability: policy iteration came back to a strategy it had "
                        "evaluated (switches on gains of %.0e are round-off here); switching "
                        "only on gains above %.0e from now on", tolerance, coarse_tolerance)
            tolerance, visited = coarse_tolerance, set()
        visited.add(fingerprint)
    raise SolverError(f"max_reachability: policy iteration did not converge in {max_iterations} "
                      f"iterations")


def _fingerprint(strategy: np.ndarray) -> bytes:
    """A short digest of a strategy ``int [n]`` (a set of them stays small at 10^6 states)."""
    return hashlib.blake2b(np.ascontiguousarray(strategy).tobytes(), digest_size=16).digest()
