"""Linear solves that substitute one player's states out first give the values of the whole
system, whatever states are offered (only an independent set of them is substituted)."""

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.linalg import spsolve

from deepcsrl.exact.linear import solve_chain


def random_chain(rng, n: int, alternating: bool):
    """A substochastic chain with 1–3 successors per state (self-loops allowed unless
    ``alternating``, where even states lead to odd ones and back) and what each row leaves."""
    rows, cols, vals = [], [], []
    leave = np.empty(n)
    for i in range(n):
        k = rng.integers(1, 4)
        if alternating:
            targets = rng.choice(np.arange(1 - i % 2, n, 2), size=k)
        else:
            targets = rng.integers(0, n, size=k)
        weights = rng.dirichlet(np.ones(k + 1))
        rows += [i] * k
        cols += list(targets)
        vals += list(weights[:k])
        leave[i] = weights[k]
    return csr_matrix((vals, (rows, cols)), shape=(n, n)), leave


def test_substitution_gives_the_same_values_as_the_whole_system():
    rng = np.random.default_rng(5)
    for trial in range(60):
        n = int(rng.integers(2, 300))
        chain, leave = random_chain(rng, n, alternating=trial % 2 == 0)
        reward = rng.random(n) * leave
        expected = spsolve((csr_matrix(np.eye(n)) - chain).tocsc(), reward)
        offered = rng.random(n) < 0.5 if trial % 3 else np.arange(n) % 2 == 1
        assert np.allclose(solve_chain(chain, reward, substitute=offered), expected,
                           rtol=1e-11, atol=1e-14)
        # and in the accurate mode
        assert np.allclose(solve_chain(chain, reward, leave=leave, substitute=offered), expected,
                           rtol=1e-11, atol=1e-14)


def test_substituting_the_slow_cycle_keeps_the_accurate_mode_accurate():
    """A cycle of 60 states alternating between two players, leaving w.p. 1e-12 per step, a
    share 0.3 of it to the target: every value is 0.3; substitution halves the cycle."""
    n, leak = 60, 1e-12
    chain = csr_matrix((np.full(n, 1 - leak), (np.arange(n), (np.arange(n) + 1) % n)),
                       shape=(n, n))
    values = solve_chain(chain, np.full(n, 0.3 * leak), leave=np.full(n, leak),
                         substitute=np.arange(n) % 2 == 0)
    assert np.abs(values - 0.3).max() < 1e-14
