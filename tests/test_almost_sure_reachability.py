"""States that reach a target almost surely, found by graph ("Prob1E"), and why maximal
reachability needs them: a certification at N = 10 on which policy iteration cycled."""

from pathlib import Path

import numpy as np

from deepcsrl.exact import certified_probability
from deepcsrl.exact.mdp import (
    MDP,
    almost_surely_reach,
    can_reach,
    evaluate_reachability,
    max_reachability,
)
from deepcsrl.product import build_product

DATA = Path(__file__).parent / "data"


def test_a_loop_that_can_be_left_towards_the_target_reaches_it_almost_surely():
    # 0 -a-> {0: 0.9, 1: 0.1}; 1 is the target; 2 -a-> {1: 0.5, 3: 0.5}, 3 a sink;
    # 4 -a-> 0 or -b-> 3: some strategy (a) reaches 1 surely, another (b) never;
    # 5 -a-> {1: 0.5, 3: 0.5} (one step from 1, but a gamble) or -b-> 0 (two steps, sure)
    successors = np.array([[[0, 1], [0, 0]], [[1, 0], [0, 0]], [[1, 3], [0, 0]],
                           [[3, 0], [0, 0]], [[0, 0], [3, 0]], [[1, 3], [0, 0]]])
    probabilities = np.array([[[.9, .1], [0, 0]], [[1, 0], [0, 0]], [[.5, .5], [0, 0]],
                              [[1, 0], [0, 0]], [[1, 0], [1, 0]], [[.5, .5], [1, 0]]])
    mdp = MDP(successors, probabilities, probabilities.sum(axis=2) > 0)
    target = np.array([False, True, False, False, False, False])
    assert almost_surely_reach(mdp, target).tolist() == [True, True, False, False, True, True]
    values, strategy = max_reachability(mdp, target)
    assert values.tolist() == [1.0, 1.0, 0.5, 0.0, 1.0, 1.0]
    assert strategy[4] == 0 and strategy[5] == 1  # the returned strategy attains the values


def random_mdp(rng, n=8, actions=2, successors=2):
    """A random MDP whose probabilities are at least 0.1, a random mask and target."""
    succ = rng.integers(0, n, size=(n, actions, successors))
    prob = rng.dirichlet(np.ones(successors), size=(n, actions)) * 0.8 + 0.2 / successors
    mask = rng.random((n, actions)) < 0.8
    mask[np.arange(n), rng.integers(0, actions, n)] = True
    return MDP(succ, np.where(mask[:, :, None], prob, 0.0), mask), rng.random(n) < 0.2


def test_the_graph_finds_exactly_the_states_worth_one_on_random_mdps():
    """Against value iteration from 0, which converges to the maximal reachability from below
    (to a change below 1e-13: probabilities >= 0.1 leave a state worth less than 1 far below it)."""
    rng = np.random.default_rng(5)
    worth_one = 0
    for _ in range(200):
        mdp, target = random_mdp(rng)
        values, change = target.astype(float), 1.0
        while change > 1e-13:
            q = (mdp.probabilities * values[mdp.successors]).sum(axis=2)
            new = np.where(target, 1.0, np.where(mdp.mask, q, 0.0).max(axis=1))
            values, change = new, np.abs(new - values).max()
        sure = almost_surely_reach(mdp, target)
        assert sure.tolist() == (values > 1 - 1e-6).tolist()
        worth_one += int((sure & ~target).sum())
        maximum, strategy = max_reachability(mdp, target)
        np.testing.assert_allclose(maximum, values, atol=1e-6)
        attained = evaluate_reachability(mdp, strategy, target, ~can_reach(mdp, target))
        np.testing.assert_allclose(attained, values, atol=1e-6)  # the strategy returned
    assert worth_one > 50  # the check saw states worth 1 that are not targets


def test_a_certification_on_which_policy_iteration_cycled_returns_storms_values(monkeypatch):
    """Session 23: a deep learner's strategy at N = 10 (81M env steps, its wrong states with
    relative gap >= 0.1 corrected; tests/data) certified from the grid's cells. The
    environment's maximal reachability had a 14,725-state region worth exactly 1; without the
    graph step the strict policy iteration cycled with period 15 until its 1,000-iteration limit
    (even with LU solves) and the coarse one stopped 0.35 below the maximum."""
    from deepcsrl.configs import compose
    from deepcsrl.exact import storm
    from deepcsrl.experiment import build_setup, evaluated_states

    setup = build_setup(compose(["+exp=adversary10"]))
    product = build_product(setup.game, setup.automaton, setup.discounts)
    strategy = np.load(DATA / "adversary10_cycling_strategy.npz")["strategy"].astype(np.int64)
    sources = evaluated_states(setup.grid, product)
    native = certified_probability(product, strategy, sources=sources, backend="native")
    assert np.isfinite(native[sources]).all()
    if storm.available():
        monkeypatch.setattr(storm, "MIN_SECONDS", 600)  # ~4 s alone; no limit for the check
        exact = certified_probability(product, strategy, sources=sources, backend="storm")
        np.testing.assert_allclose(native[sources], exact[sources], atol=1e-9)
