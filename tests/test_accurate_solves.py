"""Accurate evaluations where plays stay long: subtraction-free elimination (GTH) against plain
LU, through :func:`solve_chain`'s components, and policy iteration that needs them."""

import numpy as np
import pytest
from scipy.sparse import csr_matrix, identity
from scipy.sparse.linalg import spsolve

from deepcsrl.errors import SolverError
from deepcsrl.exact.linear import solve_absorbing, solve_chain
from deepcsrl.exact.mdp import MDP, can_reach, evaluate_reachability, max_reachability


def slow_cycle(size: int, leak: float, share: float):
    """``size`` states in a cycle, each moving on w.p. ``1 - leak`` and leaving w.p. ``leak``:
    to the target w.p. ``share`` of it. Every state's probability of reaching the target is
    ``share`` exactly, but plays stay ``1 / leak`` steps (the condition number)."""
    stay = np.zeros((size, size))
    stay[np.arange(size), (np.arange(size) + 1) % size] = 1.0 - leak
    return stay, np.full(size, leak * share), np.full(size, leak)


def test_elimination_agrees_with_lu_on_well_conditioned_blocks():
    rng = np.random.default_rng(3)
    for size in (1, 2, 7, 64, 65, 200):
        stay = rng.random((size, size)) * (rng.random((size, size)) < 0.1)
        np.fill_diagonal(stay, 0.0)
        leave = rng.uniform(0.05, 0.5, size)
        stay *= ((1.0 - leave) / np.maximum(stay.sum(axis=1), 1e-300))[:, None]
        leave = 1.0 - stay.sum(axis=1)  # rows that had nothing to stay with leave entirely
        rhs = leave * rng.random(size)
        expected = spsolve(csr_matrix(np.eye(size) - stay).tocsc(), rhs)
        assert np.allclose(solve_absorbing(stay, rhs, leave), expected, rtol=1e-12, atol=1e-15)


def test_elimination_is_accurate_where_lu_is_not():
    """Plays stay 10^12 steps: LU's answer is off by more than 1e-10, elimination's by at most
    a few ulps."""
    stay, rhs, leave = slow_cycle(50, 1e-12, 0.3)
    assert np.abs(solve_absorbing(stay, rhs, leave) - 0.3).max() < 1e-14
    lu = spsolve(csr_matrix(np.eye(50) - stay).tocsc(), rhs)
    assert np.abs(lu - 0.3).max() > 1e-10


def test_a_state_that_cannot_leave_is_refused():
    stay = np.array([[0.0, 1.0], [1.0, 0.0]])
    with pytest.raises(SolverError, match="cannot leave"):
        solve_absorbing(stay, np.zeros(2), np.zeros(2))


def test_accurate_chain_solves_slow_components_and_what_leads_to_them():
    """A slow cycle (states 0–49) fed by a fast state (50) and a self-loop worth ``share`` too
    (51, leaving w.p. 1e-12): accurate mode gets every value right; plain mode does not."""
    stay, rhs, leave = slow_cycle(50, 1e-12, 0.3)
    chain = np.zeros((52, 52))
    chain[:50, :50] = stay
    chain[50, [0, 51]] = 0.5
    chain[51, 51] = 1.0 - 1e-12
    reward = np.concatenate([rhs, [0.0, 0.3e-12]])
    out = np.concatenate([leave, [0.0, 1e-12]])
    accurate = solve_chain(csr_matrix(chain), reward, leave=out)
    assert np.abs(accurate - 0.3).max() < 1e-14
    assert np.abs(solve_chain(csr_matrix(chain), reward) - 0.3).max() > 1e-10
    # well-conditioned chains: the same as plain mode
    fast = chain.copy()
    fast[:50, :50] *= 0.5 / (1.0 - 1e-12)
    fast[51, 51] = 0.5
    leave_fast = 1.0 - fast.sum(axis=1)
    plain = spsolve((identity(52, format="csc") - csr_matrix(fast)).tocsc(), reward)
    assert np.allclose(solve_chain(csr_matrix(fast), reward, leave=leave_fast), plain,
                       rtol=1e-13)


def test_components_ready_together_are_each_solved_as_they_need():
    """Slow and fast cycles of several sizes side by side (ready in the same round, solved by
    one factorization): every slow one by elimination, to the ulp; the fast ones by LU."""
    rng = np.random.default_rng(8)
    blocks, rewards, leaves, expected = [], [], [], []
    for size, leak in [(2, 1e-12), (5, 0.3), (3, 1e-11), (40, 0.5), (7, 1e-13), (1, 0.2)]:
        share = float(rng.uniform(0.1, 0.9))
        stay, rhs, leave = slow_cycle(size, leak, share)
        if size == 1:
            stay[0, 0] = 1.0 - leak  # a self-loop, left w.p. ``leak``
        blocks.append(stay)
        rewards.append(rhs)
        leaves.append(leave)
        expected.append(np.full(size, share))
    n = sum(len(r) for r in rewards)
    chain = np.zeros((n, n))
    at = 0
    for stay in blocks:
        chain[at:at + len(stay), at:at + len(stay)] = stay
        at += len(stay)
    reward, leave, expected = map(np.concatenate, (rewards, leaves, expected))
    accurate = solve_chain(csr_matrix(chain), reward, leave=leave)
    assert np.abs(accurate - expected).max() < 1e-14
    assert np.abs(solve_chain(csr_matrix(chain), reward) - expected).max() > 1e-10


def slow_trap(leak: float):
    """State 0 stays w.p. ``1 - leak`` whatever it plays and leaves to the target (1) or a sink
    (2): w.p. 1/2 each by action a, 0.6 / 0.4 by action b. The maximum is 0.6; b's gain over a
    is ``0.1 × leak`` per step, which adds up over ``1 / leak`` steps."""
    successors = np.array([[[0, 1, 2], [0, 1, 2]], [[1, 0, 0], [0, 0, 0]],
                           [[2, 0, 0], [0, 0, 0]]])
    probabilities = np.array([[[1 - leak, leak / 2, leak / 2], [1 - leak, 0.6 * leak, 0.4 * leak]],
                              [[1, 0, 0], [0, 0, 0]], [[1, 0, 0], [0, 0, 0]]])
    mdp = MDP(successors, probabilities, probabilities.sum(axis=2) > 0)
    return mdp, np.array([False, True, False])


def test_gains_under_the_tolerance_in_a_slow_region_are_taken_once_evaluations_are_accurate(
        caplog):
    """b gains 5e-13 per step, under the strict tolerance (1e-12): policy iteration stops at a
    (0.5), which is not provable; evaluated accurately and switching on gains above 1e-13, it
    reaches b and the proven maximum. Without that second phase it is refused."""
    mdp, target = slow_trap(5e-12)
    with caplog.at_level("INFO"):
        values, strategy = max_reachability(mdp, target)
    assert "evaluating again" in caplog.text
    assert strategy[0] == 1 and abs(values[0] - 0.6) < 1e-13
    with pytest.raises(SolverError, match="could not be proven"):
        max_reachability(mdp, target, accurate_tolerance=1e-12)


def test_accurate_evaluation_of_a_slow_strategy():
    mdp, target = slow_trap(5e-12)
    zero = ~can_reach(mdp, target)
    accurate = evaluate_reachability(mdp, np.array([1, 0, 0]), target, zero, accurate=True)
    assert abs(accurate[0] - 0.6) < 1e-14


@pytest.mark.slow
def test_the_n20_strategy_that_session_26_could_not_certify_is_certified():
    """The N = 20 strategy (tests/data) whose certification failed: strict policy iteration
    stopped where gains under 1e-12 were left in a region plays leave only after ~10^8 steps.
    Now the values returned are a strategy's (evaluated accurately again here) and proven within
    1e-9 of the maximum (the check run again here)."""
    from pathlib import Path

    from deepcsrl.configs import compose
    from deepcsrl.exact.certify import environment_objective
    from deepcsrl.exact.mdp import VERIFY_MARGIN, almost_surely_reach, verify_upper_bound
    from deepcsrl.experiment import build_setup, evaluated_states
    from deepcsrl.product import build_product

    setup = build_setup(compose(["+exp=adversary20"]))
    product = build_product(setup.game, setup.automaton, setup.discounts)
    data = Path(__file__).parent / "data" / "adversary20_unprovable_strategy.npz"
    strategy = np.load(data)["strategy"].astype(np.int64)
    mdp, target, _ = environment_objective(product, strategy,
                                           evaluated_states(setup.grid, product))
    values, response = max_reachability(mdp, target)
    sure = almost_surely_reach(mdp, target)
    zero = ~can_reach(mdp, sure)
    attained = evaluate_reachability(mdp, response, sure, zero, accurate=True)
    assert np.abs(attained - values).max() < 1e-12
    upper = verify_upper_bound(mdp, sure, zero, values)
    assert upper is not None and (upper <= values + VERIFY_MARGIN).all()
