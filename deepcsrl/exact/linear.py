"""Sparse linear solves ``x = r + M x`` for the exact module.

``M`` is substochastic: a fixed strategy pair's transition matrix scaled by the discounts, or an
absorbing chain's transient part, so ``I - M`` is a non-singular M-matrix. Direct LU of the whole
matrix suffers heavy fill-in on the product games' 4-D grid structure (4 s for 37k states), so we
split the chain into strongly connected components and solve them from the bottom of the
condensation up, round by round: states in singleton components in closed form, the larger
components of a round together in one block-diagonal sparse solve.
"""

from __future__ import annotations

import logging

import numpy as np
from scipy.linalg import solve_triangular
from scipy.sparse import csr_matrix, identity
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import bicgstab, splu, spsolve

from deepcsrl.errors import SolverError

log = logging.getLogger(__name__)

RESIDUAL = 2e-15
"""Required max-norm residual of an iterative solve relative to ``max(1, |rhs|_inf)``."""

RELAXED_RESIDUAL = 1e-13
"""Accepted for systems too large for LU (values then carry errors of about 1e-13 / (1 - γ))."""

ITERATIVE_FROM = 2_000
"""Systems at least this large try BiCGSTAB before LU."""

DIRECT_UP_TO = 50_000
"""Largest system LU is tried on after BiCGSTAB missed the strict residual."""

RESTARTS = 3
RESTARTS_LARGE = 10

LAST_RESORT_RESIDUAL = 1e-10
"""Accepted, with a warning, on systems too large for LU when nothing better is reached."""

SLOW_EXIT_STEPS = 1e4
"""Expected steps to leave a component above which :func:`solve_chain`'s accurate mode solves it
by :func:`solve_absorbing`: LU's values there carry errors of about ``steps × 1e-16`` (9e-9 seen
on a 1,984-state component at N = 20 whose plays stay up to 2·10^8 steps)."""

ELIMINATION_UP_TO = 4_000
"""Largest component :func:`solve_absorbing` is used on (dense: ``m² × 8`` bytes, ``m³/3``
flops; ~2 s at 2,000 states)."""

PANEL = 64
"""Columns :func:`solve_absorbing` eliminates before one matrix product updates the rest."""


def solve_block(matrix: csr_matrix, rhs: np.ndarray, guess: np.ndarray | None = None,
                max_iterations: int = 5_000) -> np.ndarray:
    """Solve ``matrix @ x = rhs`` (``matrix`` an M-matrix).

    Systems of at least :data:`ITERATIVE_FROM` unknowns try BiCGSTAB from ``guess`` first (LU
    fill-in grows fast with size), restarted from its own result when it stalls; LU is used when
    that misses the residual, and for everything small. Above :data:`DIRECT_UP_TO` unknowns LU
    would take hours and gigabytes, so BiCGSTAB keeps restarting and a looser residual is
    accepted (:data:`RELAXED_RESIDUAL`, or with a warning :data:`LAST_RESORT_RESIDUAL`).

    Raises:
        SolverError: a system too large for LU on which BiCGSTAB does not converge.
    """
    n = matrix.shape[0]
    if n < ITERATIVE_FROM:
        return spsolve(matrix.tocsc(), rhs)
    large = n > DIRECT_UP_TO
    scale = max(1.0, float(np.abs(rhs).max(initial=0.0)))
    x, best, best_residual = guess, None, np.inf
    for _ in range(RESTARTS_LARGE if large else RESTARTS):
        # BiCGSTAB may stop on a breakdown after it has converged: judge by the residual
        with np.errstate(over="ignore", invalid="ignore"):  # a diverging try is discarded
            x, _ = bicgstab(matrix, rhs, x0=x, rtol=RESIDUAL / 10, atol=0.0,
                            maxiter=max_iterations)
        if not np.isfinite(x).all():
            x = best if best is not None else guess
            continue
        residual = np.abs(matrix @ x - rhs).max() / scale
        if residual < best_residual:
            best, best_residual = x, residual
        if residual <= RESIDUAL or (large and residual <= RELAXED_RESIDUAL):
            return x
    if not large:
        return spsolve(matrix.tocsc(), rhs)
    if best_residual <= LAST_RESORT_RESIDUAL:
        log.warning("sparse solve of %d unknowns: relative residual %.1e only", n, best_residual)
        return best
    raise SolverError(f"sparse solve of {n} unknowns did not converge (relative residual "
                       f"{best_residual:.1e}); too large for a direct solve")


def solve_absorbing(stay: np.ndarray, rhs: np.ndarray, leave: np.ndarray) -> np.ndarray:
    """The solution of ``x = rhs + stay @ x`` by subtraction-free elimination (Grassmann, Taksar
    & Heyman 1985; O'Cinneide 1993), accurate however long plays stay.

    Plain LU computes the pivot ``1 - stay[k, k]`` after the updates as a difference, which
    loses what the chain leaks when it leaks little, so its error grows with the expected time
    to leave (the condition number). Here every pivot is the sum of what row ``k`` still has
    going elsewhere, ``leave[k] + Σ_{j>k} stay[k, j]``, and every other operation multiplies or
    adds non-negative numbers, so each computed value carries a relative error of a few
    ``n × 1e-16`` whatever the conditioning. Right-looking and blocked: the rank-one updates of a
    :data:`PANEL` of columns touch only that panel's rows and columns, and one matrix product
    updates the rest.

    Args:
        stay: ``float64 [m, m]``, dense, non-negative: the chain inside the component (its
            diagonal, self-loops, is ignored: a pivot already excludes it).
        rhs: ``float64 [m]``, non-negative.
        leave: ``float64 [m]``: each row's probability of leaving the component, summed from
            the probabilities that leave it (never ``1 - Σ stay``, which cancels). All positive
            after elimination, i.e. every state can leave (the chain is absorbing).

    Returns:
        ``float64 [m]``.
    """
    q = np.array(stay, dtype=np.float64, order="C")
    b = np.array(rhs, dtype=np.float64)
    out = np.array(leave, dtype=np.float64)
    m = b.size
    pivot = np.empty(m)
    for start in range(0, m, PANEL):
        end = min(start + PANEL, m)
        for k in range(start, end):
            pivot[k] = out[k] + q[k, k + 1:].sum()
            factor = q[k + 1:, k] / pivot[k]  # [m-k-1]: how much of row i goes through k
            q[k + 1:, k + 1:end] += np.outer(factor, q[k, k + 1:end])
            q[k + 1:end, end:] += np.outer(factor[:end - k - 1], q[k, end:])
            b[k + 1:] += factor * b[k]
            out[k + 1:] += factor * out[k]
            q[k + 1:, k] = factor
        q[end:, end:] += q[end:, start:end] @ q[start:end, end:]
    if not (pivot > 0).all():
        raise SolverError("solve_absorbing: a state of the component cannot leave it")
    upper = np.diag(pivot) - np.triu(q, 1)
    return solve_triangular(upper, b, check_finite=False)


def _sent_outside(rows: csr_matrix, component: np.ndarray, own: np.ndarray) -> np.ndarray:
    """``[m]``: what each of the chain's ``rows`` sends outside its own component, summed from
    those entries (never ``1 -`` the rest, which cancels).

    Args:
        rows: ``[m, n]``. component: ``int [n]``: every state's component. own: ``int [m]``:
            the component of each row's state.
    """
    row_of_entry = np.repeat(np.arange(rows.shape[0]), np.diff(rows.indptr))
    out = component[rows.indices] != own[row_of_entry]
    return np.bincount(row_of_entry[out], weights=rows.data[out], minlength=rows.shape[0])


def _solve_components_accurately(rows: csr_matrix, states: np.ndarray, sizes: np.ndarray,
                                 rhs: np.ndarray, leave: np.ndarray,
                                 component: np.ndarray) -> np.ndarray:
    """Components of :func:`solve_chain`'s accurate mode that are ready together (no edges
    between them): one LU of their block-diagonal system, and :func:`solve_absorbing` for each
    component where plays stay over :data:`SLOW_EXIT_STEPS` (told by the same factorization).
    One factorization for all, not one per component: at N = 25 a best response's accurate
    evaluations met ~1,300 small components each, and solving them one by one in Python took
    181 s of its 530.

    Args:
        rows: ``[m, n]``: the chain's rows of ``states``. states: ``int [m]``: the components'
            states, component by component. sizes: ``int [c]``: how many of ``states`` each
            component has. rhs: ``[m]``. leave: ``[m]``: each state's probability of leaving
            the chain. component: ``int [n]``: every state's component.

    Returns:
        ``float64 [m]``: the values of ``states``.
    """
    stay = rows[:, states]
    factors = splu((identity(states.size, format="csc") - stay).tocsc())
    steps = factors.solve(np.ones(states.size))  # expected steps to leave, >= 1
    values = factors.solve(rhs)
    first = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    with np.errstate(invalid="ignore"):  # NaN steps: LU failed there, and the test fails too
        fast = ((np.minimum.reduceat(steps, first) >= 1.0 - 1e-9)
                & (np.maximum.reduceat(steps, first) <= SLOW_EXIT_STEPS)
                & np.logical_and.reduceat(np.isfinite(steps), first))
    # long stays, or LU too inaccurate to tell; what a row sends outside the component goes to
    # solved components or out of the chain
    for start, size in zip(first[~fast], sizes[~fast]):
        own = slice(start, start + size)
        outside = _sent_outside(rows[own], component, component[states[own]])
        dense = stay[own, own].toarray()
        np.fill_diagonal(dense, 0.0)
        values[own] = solve_absorbing(dense, rhs[own], leave[own] + outside)
    return values


def solve_chain(chain: csr_matrix, reward: np.ndarray, guess: np.ndarray | None = None,
                leave: np.ndarray | None = None,
                substitute: np.ndarray | None = None) -> np.ndarray:
    """The solution of ``x = reward + chain @ x`` for a substochastic ``chain [n, n]``.

    Components are solved once all components they lead to are solved; ``guess`` (e.g. the
    previous solution in strategy iteration) starts the iterative block solves.

    ``leave`` (``[n]``, each row's probability of leaving the chain, summed by the caller from
    the probabilities that leave it) asks for the accurate mode, for non-negative ``reward``:
    components of at most :data:`ELIMINATION_UP_TO` states where plays stay long are solved by
    :func:`solve_absorbing` instead of LU, and single states divide by what they send elsewhere
    instead of ``1 - chain[i, i]``. Larger components are solved as always.

    ``substitute`` (``bool [n]``) names states that may be substituted out first, e.g. one
    player's states of a game where the players alternate: those of them with no edge to one
    another (nor to themselves), ``I``, are worth ``x_I = reward_I + chain_IJ x_J``, which goes
    into their predecessors' rows, and only the other states ``J`` are solved, with
    ``chain_JJ + chain_JI chain_IJ``. In an alternating game that halves the system and squares
    the chain's contraction (N = 20, session 27: one discounted evaluation 0.56× the time from
    scratch and 0.63× warm-started, values within 2e-15; the whole strategy iteration 0.87×,
    ``scripts/bench_exact.py --compare-substitution``).
    Sums and products of non-negative numbers only, so the accurate mode keeps its accuracy.
    """
    chain = csr_matrix(chain)
    if substitute is None:
        return _solve_by_components(chain, reward, guess, leave)
    rows, cols = chain.nonzero()
    linked = np.zeros(chain.shape[0], dtype=bool)  # a candidate with an edge to a candidate
    linked[rows[substitute[rows] & substitute[cols]]] = True
    gone = substitute & ~linked
    kept = ~gone
    from_kept = chain[kept]
    into_kept, into_gone = from_kept[:, kept], from_kept[:, gone]
    from_gone = chain[gone][:, kept]
    reduced = csr_matrix(into_kept + into_gone @ from_gone)
    kept_values = _solve_by_components(
        reduced, reward[kept] + into_gone @ reward[gone],
        None if guess is None else guess[kept],
        None if leave is None else leave[kept] + into_gone @ leave[gone])
    x = np.empty(chain.shape[0])
    x[kept] = kept_values
    x[gone] = reward[gone] + from_gone @ kept_values
    return x


def _solve_by_components(chain: csr_matrix, reward: np.ndarray, guess: np.ndarray | None,
                         leave: np.ndarray | None) -> np.ndarray:
    """:func:`solve_chain` without substitution."""
    n = chain.shape[0]
    x = np.zeros(n)
    if n == 0:
        return x
    count, component = connected_components(chain, directed=True, connection="strong")
    size = np.bincount(component, minlength=count)
    rows, cols = chain.nonzero()
    across = component[rows] != component[cols]
    # condensation edges (component -> successor component), deduplicated as one int64 key
    # each (np.unique over axis=1 sorts row tuples: 0.4 s a solve at N = 20)
    key = np.unique(component[rows[across]].astype(np.int64) * count + component[cols[across]])
    edges = np.stack([key // count, key % count])
    pending = np.bincount(edges[0], minlength=count)  # unsolved successor components
    predecessors = csr_matrix((np.ones(edges.shape[1], dtype=np.int8), (edges[1], edges[0])),
                              shape=(count, count))
    diagonal = chain.diagonal()
    order = np.argsort(component, kind="stable")
    starts = np.concatenate([[0], np.cumsum(size)])
    ready = np.flatnonzero(pending == 0)
    solved = 0
    while ready.size:
        single = ready[size[ready] == 1]
        if single.size:
            states = order[starts[single]]
            rows_ = chain[states]
            inflow = rows_ @ x  # successors are solved; x of the states is still 0
            if leave is None:
                going = 1.0 - diagonal[states]
            else:  # what each state sends elsewhere, summed without cancelling
                going = leave[states] + _sent_outside(rows_, component, component[states])
            x[states] = (reward[states] + inflow) / going
        multi = ready[size[ready] > 1]
        if leave is not None:  # components elimination can take: one LU, elimination if slow
            small = multi[size[multi] <= ELIMINATION_UP_TO]
            multi = multi[size[multi] > ELIMINATION_UP_TO]
            if small.size:
                states = np.concatenate([order[starts[c]:starts[c + 1]] for c in small])
                rows_ = chain[states]
                x[states] = _solve_components_accurately(
                    rows_, states, size[small], reward[states] + rows_ @ x, leave[states],
                    component)
        if multi.size:
            # Components ready in the same round have no edges between them (each one's
            # successors are all solved), so their joint system is block diagonal: one solve.
            states = np.concatenate([order[starts[c]:starts[c + 1]] for c in multi])
            rows_ = chain[states]
            rhs = reward[states] + rows_ @ x
            block = identity(len(states), format="csr") - rows_[:, states]
            x[states] = solve_block(block, rhs, None if guess is None else guess[states])
        solved += ready.size
        # components all of whose successors are now solved
        touched = predecessors[ready].indices
        np.subtract.at(pending, touched, 1)
        ready = np.unique(touched[pending[touched] == 0])
    if solved != count:  # cannot happen for a DAG; guard the invariant
        raise AssertionError("condensation of the chain is not acyclic")
    return x
