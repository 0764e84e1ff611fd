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
from scipy.sparse import csr_matrix, identity
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import bicgstab, spsolve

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


def solve_chain(chain: csr_matrix, reward: np.ndarray,
                guess: np.ndarray | None = None) -> np.ndarray:
    """The solution of ``x = reward + chain @ x`` for a substochastic ``chain [n, n]``.

    Components are solved once all components they lead to are solved; ``guess`` (e.g. the
    previous solution in strategy iteration) starts the iterative block solves.
    """
    chain = csr_matrix(chain)
    n = chain.shape[0]
    x = np.zeros(n)
    if n == 0:
        return x
    count, component = connected_components(chain, directed=True, connection="strong")
    size = np.bincount(component, minlength=count)
    rows, cols = chain.nonzero()
    across = component[rows] != component[cols]
    # condensation edges (component -> successor component), deduplicated
    edges = np.unique(np.stack([component[rows[across]], component[cols[across]]]), axis=1)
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
            inflow = chain[states] @ x  # successors are solved; x of the states is still 0
            x[states] = (reward[states] + inflow) / (1.0 - diagonal[states])
        multi = ready[size[ready] > 1]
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
