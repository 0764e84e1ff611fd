"""Maximal reachability in an MDP by Storm's sparse engine (optional: ``pip install stormpy``).

Storm's topological solver splits the MDP into strongly connected components and solves them
from the bottom of the condensation up, each by value iteration from below, after its own graph
precomputation (the states that reach the target with probability 0 or 1 under the best strategy
are found exactly, without numbers). Value iteration from below never rises above the maximum,
but it may stop below it where plays stay long, so its values are accepted only with a proof that
the maximum is no higher (:func:`deepcsrl.exact.mdp.storm_max_reachability`, the same check the
native solver's values pass): a matter of speed, not of trust.

Measured at N = 20 (session 30, the two whole-product certifications of ``solve.py
+exp=adversary20``): 7.8 and 3.7 s where Storm's optimistic value iteration (Hartmanns &
Kaminski, CAV 2020, used until then; its own bounds within 1e-10) took 16.9 and 4.7 s, and the
native policy iteration 15.1 and 10.2 s; values within 2.3e-12 of native. Storm's sound
topological mode took 11.4 s (1.5e-13), its policy iteration 256 s. On the controller's
best-response MDPs every Storm method tried converges slowly (the topological one over 14 minutes
at N = 20, the optimistic one over 15), so the best response stays native
(:func:`deepcsrl.exact.certify.upper_bound_from_environment`).
"""

from __future__ import annotations

import functools
import importlib.metadata
import re

import numpy as np

from deepcsrl.errors import SolverError
from deepcsrl.timeouts import ChildFailed, call_with_timeout

PRECISION = 1e-14
"""Absolute change between sweeps at which Storm's value iteration stops, per component. At N = 20
1e-14 took 7.8 s and left values within 2.3e-12 of the native solver's, 1e-12 took 5.9 s and
2.3e-10 (the proof allows 1e-9)."""

SECONDS_PER_STATE = 1e-4
MIN_SECONDS = 2.0
"""Storm runs in a forked child that is killed after ``max(MIN_SECONDS, SECONDS_PER_STATE * n)``
seconds (50 s at N = 20), and then we raise: value iteration converges slowly on some MDPs, and
Storm's C++ cannot be interrupted from Python. Measured at N = 20 (500k states,
``scripts/bench_certify.py``, session 28, optimistic value iteration): without the limit Storm
ran for 5 minutes before its iteration limit on one untrained network's strategy (native 91 s),
and over 15 minutes on the optimum's upper bound."""

MAX_ITERATIONS = 1_000_000
"""Storm's own limit on sweeps; values where it stops short of converging fail the caller's
proof."""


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
    """Storm's maximal probability of reaching ``target`` (``bool [n]``) from every state of
    ``mdp`` (a :class:`deepcsrl.exact.mdp.MDP`), ``float64 [n]``, by topological value iteration
    from below: never above the maximum (up to round-off), not yet proven near it (the caller's
    job, :func:`deepcsrl.exact.mdp.storm_max_reachability`).

    Raises:
        SolverError: Storm took longer than its time limit (see :data:`SECONDS_PER_STATE`) or
            failed.
    """
    n = mdp.num_states
    limit = max(MIN_SECONDS, SECONDS_PER_STATE * n)
    try:
        finished, values = call_with_timeout(lambda: _values(mdp, target), limit)
    except ChildFailed as failure:
        raise SolverError(f"Storm on {n} states failed: {failure}") from None
    if not finished:
        raise SolverError(f"Storm's topological value iteration on {n} states took longer "
                          f"than {limit:.0f} s")
    return np.clip(values, 0.0, 1.0)


def _values(mdp, target: np.ndarray) -> np.ndarray:
    """Storm's values (its topological solver, value iteration inside each component)."""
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
    settings = environment.solver().min_max()
    settings.method = environments.MinMaxMethod.TOPOLOGICAL
    settings.precision = stormpy.Rational(PRECISION)
    settings.relative_termination_criterion = False
    settings.maximal_number_of_iterations = MAX_ITERATIONS
    formula = stormpy.parse_properties('Pmax=? [F "target"]')[0]
    result = stormpy.model_checking(model, formula, environment=environment)
    return np.asarray(result.get_value_vector(), dtype=np.float64)
