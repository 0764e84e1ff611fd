"""Maximal reachability in an MDP by Storm's sparse engine (optional: ``pip install stormpy``).

Storm's optimistic value iteration (Hartmanns & Kaminski, CAV 2020) runs after its own graph
precomputation (the states that reach the target with probability 0 or 1 under the best strategy
are found exactly, without numbers): value iteration from below until it stalls, then a guessed
upper bound that is verified by one more sweep, so it returns a lower and an upper bound at every
state. We accept the answer only when they are within :data:`ACCEPTED_WIDTH` everywhere: it
carries its own certificate. This is a matter of speed, not of trust: at N = 20 (500k-state
MDPs) it certifies most strategies in 12–58 s where the native policy iteration
(:func:`deepcsrl.exact.mdp.max_reachability`, sparse linear solves) takes 0.5–2.5 minutes; where it
converges slowly it is stopped and the native solver answers (``exact.backend=auto``).
(Storm's sound value iteration, Quatmann & Katoen, CAV 2018, took 146 s on the upper bound's
MDP at N = 10 where this takes 0.07 s and native policy iteration 0.6 s; interval iteration
5.4 s.)
"""

from __future__ import annotations

import functools
import importlib.metadata
import re

import numpy as np

from deepcsrl.errors import SolverError
from deepcsrl.timeouts import ChildFailed, call_with_timeout

PRECISION = 1e-12
"""Absolute precision Storm's iteration aims at (its bounds end within ``2 * PRECISION``)."""

ACCEPTED_WIDTH = 1e-10
"""Largest distance of the bounds at any state for which the answer is accepted (a little above
``2 * PRECISION``: the bounds are floating-point sums)."""

SECONDS_PER_STATE = 1e-4
MIN_SECONDS = 2.0
"""Storm runs in a forked child that is killed after ``max(MIN_SECONDS, SECONDS_PER_STATE * n)``
seconds (50 s at N = 20), and then we raise: value iteration converges slowly on some MDPs, and
Storm's C++ cannot be interrupted from Python. Measured at N = 20 (500k states,
``scripts/bench_certify.py``): the whole certification takes 12–58 s where Storm converges
(native: 27–157 s); without the limit Storm ran for 5 minutes before its iteration limit on one
untrained network's strategy (native 91 s), and over 15 minutes on the optimum's upper bound."""

MAX_ITERATIONS = 1_000_000
"""Storm's own iteration limit (it counts over the phases of optimistic value iteration: with
10^4 or 10^5 a random strategy's certification at N = 20 gave up after 5–12 s, with 10^6 it
converged in 6.8 s); reaching it leaves the answer without bounds, and we raise."""


MINIMUM_VERSION = (2, 0)
"""stormpy's API for building sparse models from arrays and its environments changed in 2.0."""


@functools.cache
def available() -> bool:
    """Whether stormpy ≥ :data:`MINIMUM_VERSION` is installed (read from its metadata, without
    importing it)."""
    try:
        version = importlib.metadata.version("stormpy")
    except importlib.metadata.PackageNotFoundError:
        return False
    numbers = tuple(int(part) for part in re.findall(r"\d+", version)[:2])
    return numbers >= MINIMUM_VERSION


def _rows(mdp) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """The MDP as Storm's row-grouped sparse matrix: one row per available (state, action), rows
    of a state consecutive, columns ascending within a row, duplicates merged.

    Returns ``(row [E], column [E], value [E], group_start [n], rows)``: the E non-zero entries,
    the first row of each state, and the number of rows."""
    n = mdp.num_states
    mask = mdp.mask.copy()
    stuck = ~mask.any(axis=1)  # no action: Storm needs one, a self-loop changes nothing
    mask[stuck, 0] = True
    states, actions = np.nonzero(mask)  # row-major: state by state, actions ascending
    successors = mdp.successors[states, actions]  # [R, K]
    probabilities = np.where(stuck[states][:, None], 0.0, mdp.probabilities[states, actions])
    self_loop = stuck[states]
    successors[self_loop, 0], probabilities[self_loop, 0] = states[self_loop], 1.0
    order = np.argsort(successors, axis=1, kind="stable")
    successors = np.take_along_axis(successors, order, axis=1)
    probabilities = np.take_along_axis(probabilities, order, axis=1)
    # merge equal successors of a row into the first of them
    same = np.zeros_like(successors, dtype=bool)
    same[:, 1:] = successors[:, 1:] == successors[:, :-1]
    for k in range(successors.shape[1] - 1, 0, -1):  # K is small (a game's branching)
        probabilities[:, k - 1] += np.where(same[:, k], probabilities[:, k], 0.0)
        probabilities[:, k] = np.where(same[:, k], 0.0, probabilities[:, k])
    used = probabilities > 0
    rows = np.broadcast_to(np.arange(len(states))[:, None], successors.shape)
    group_start = np.searchsorted(states, np.arange(n))
    return rows[used], successors[used], probabilities[used], group_start, len(states)


def max_reachability(mdp, target: np.ndarray) -> np.ndarray:
    """Maximal probability of reaching ``target`` (``bool [n]``) from every state of ``mdp``
    (a :class:`deepcsrl.exact.mdp.MDP`), ``float64 [n]``: the midpoint of Storm's bounds, which
    are within :data:`ACCEPTED_WIDTH` of each other.

    Raises:
        SolverError: Storm took longer than its time limit (see :data:`SECONDS_PER_STATE`),
            failed, or stopped without bounds that meet.
    """
    n = mdp.num_states
    limit = max(MIN_SECONDS, SECONDS_PER_STATE * n)
    try:
        finished, answer = call_with_timeout(lambda: _bounds(mdp, target), limit)
    except ChildFailed as failure:
        raise SolverError(f"Storm on {n} states failed: {failure}") from None
    if not finished:
        raise SolverError(f"Storm's optimistic value iteration on {n} states took longer than "
                          f"{limit:.0f} s")
    if answer is None:  # it gave up
        raise SolverError(f"Storm's optimistic value iteration on {n} states returned no "
                          f"bounds (not converged within {MAX_ITERATIONS} iterations)")
    values, widest = answer
    if not widest <= ACCEPTED_WIDTH:
        raise SolverError(f"Storm's optimistic value iteration on {n} states stopped with "
                          f"bounds {widest:.1e} apart")
    return np.clip(values, 0.0, 1.0)


def _bounds(mdp, target: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Storm's values and the largest distance between its bounds; None without bounds."""
    import stormpy
    from stormpy import environments, models
    from stormpy.datastructures import BitVector, SparseMatrixBuilder

    n = mdp.num_states
    row, column, value, group_start, rows = _rows(mdp)
    builder = SparseMatrixBuilder[float](rows, n, len(value), True, True, n)
    builder.add_next_values(row.tolist(), column.tolist(), value.tolist(), group_start.tolist())
    labeling = models.StateLabeling(n)
    labeling.add_label("target")
    labeling.set_states("target", BitVector(n, np.flatnonzero(target).tolist()))
    model = models.SparseMdp[float](models.SparseModelComponents[float](
        transition_matrix=builder.build(), state_labeling=labeling))
    environment = stormpy.Environment()
    environment.solver().force_soundness = True
    settings = environment.solver().min_max()
    settings.method = environments.MinMaxMethod.OPTIMISTIC_VALUE_ITERATION
    settings.precision = stormpy.Rational(PRECISION)
    settings.relative_termination_criterion = False
    settings.maximal_number_of_iterations = MAX_ITERATIONS
    formula = stormpy.parse_properties('Pmax=? [F "target"]')[0]
    result = stormpy.model_checking(model, formula, environment=environment)
    if not (result.has_lower_bounds() and result.has_upper_bounds()):
        return None
    width = (np.asarray(result.get_upper_bound_vector())
             - np.asarray(result.get_lower_bound_vector()))
    return np.asarray(result.get_value_vector(), dtype=np.float64), float(width.max(initial=0.0))
