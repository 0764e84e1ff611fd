"""Maximal reachability is returned only with a proof that it is not too low: a super-fixed
point of the Bellman operator (optimistic value iteration's check) bounds the maximum from above,
so values that policy iteration stopped at below the maximum are refused, never certified."""

from pathlib import Path

import numpy as np
import pytest

from deepcsrl.errors import SolverError
from deepcsrl.exact import mdp as exact_mdp
from deepcsrl.exact.mdp import (
    MDP,
    VERIFY_MARGIN,
    can_reach,
    max_reachability,
    verify_upper_bound,
)

DATA = Path(__file__).parent / "data"


def loop_or_gamble():
    """State 0 may loop forever (a) or gamble (b): target 1 or sink 2, each w.p. 1/2. The
    maximum from 0 is 1/2, but every value in [0, 1] at 0 is a fixed point of the loop's
    backup alone, and the strategy that loops is worth 0."""
    successors = np.array([[[0, 0], [1, 2]], [[1, 0], [0, 0]], [[2, 0], [0, 0]]])
    probabilities = np.array([[[1, 0], [.5, .5]], [[1, 0], [0, 0]], [[1, 0], [0, 0]]])
    mdp = MDP(successors, probabilities, probabilities.sum(axis=2) > 0)
    target = np.array([False, True, False])
    return mdp, target, ~can_reach(mdp, target)


def test_the_maximum_is_proven_and_anything_lower_is_refused():
    mdp, target, zero = loop_or_gamble()
    upper = verify_upper_bound(mdp, target, zero, np.array([0.5, 1.0, 0.0]))
    assert upper is not None
    assert 0.5 <= upper[0] <= 0.5 + VERIFY_MARGIN
    assert verify_upper_bound(mdp, target, zero, np.array([0.5 - 1e-6, 1.0, 0.0])) is None
    # the looping strategy's values: a fixed point of that strategy, below the maximum
    assert verify_upper_bound(mdp, target, zero, np.array([0.0, 1.0, 0.0])) is None


def two_gambles(edge):
    """State 0 gambles on the target (1) against a sink (2): w.p. 1/2 by action a, 1/2 + edge
    by action b. Both are one step away, so policy iteration starts from a."""
    successors = np.array([[[1, 2], [1, 2]], [[1, 0], [0, 0]], [[2, 0], [0, 0]]])
    probabilities = np.array([[[.5, .5], [.5 + edge, .5 - edge]], [[1, 0], [0, 0]],
                              [[1, 0], [0, 0]]])
    return MDP(successors, probabilities, probabilities.sum(axis=2) > 0), \
        np.array([False, True, False])


def test_values_provable_only_within_a_wider_margin_come_back_as_that_upper_bound(caplog):
    """Policy iteration that ignores gains under its tolerance (accurate or not) stops 5e-8 below
    the maximum: 1e-9 cannot be proven, 1e-7 can, and the proven upper bound is returned — never
    below the maximum, so a certificate from it is never too high (logged)."""
    mdp, target = two_gambles(5e-8)
    with caplog.at_level("WARNING"):
        values, _ = max_reachability(mdp, target, tolerance=1e-7, accurate_tolerance=1e-7)
    assert 0.5 + 5e-8 <= values[0] <= 0.5 + 1e-7 + 1e-12
    assert "proven within 1e-07 instead" in caplog.text
    # beyond the widest margin it is still refused
    mdp, target = two_gambles(5e-6)
    with pytest.raises(SolverError, match="could not be proven"):
        max_reachability(mdp, target, tolerance=1e-5, accurate_tolerance=1e-5)
    # with the default accurate tolerance the second phase takes the gain: the maximum itself
    values, strategy = max_reachability(mdp, target, tolerance=1e-5)
    assert strategy[0] == 1 and abs(values[0] - (0.5 + 5e-6)) < 1e-15


def random_mdp(rng, n=10, actions=3, successors=3):
    succ = rng.integers(0, n, size=(n, actions, successors))
    prob = rng.dirichlet(np.ones(successors), size=(n, actions))
    prob = np.where(rng.random(prob.shape) < 0.3, 0.0, prob)  # some self-contained loops
    prob[..., 0] += 1.0 - prob.sum(axis=2)
    mask = rng.random((n, actions)) < 0.8
    mask[np.arange(n), rng.integers(0, actions, n)] = True
    return MDP(succ, np.where(mask[:, :, None], prob, 0.0), mask), rng.random(n) < 0.15


def test_on_random_mdps_policy_iteration_passes_and_lowered_values_never_do():
    """Policy iteration's values pass; lowering any undecided state's value by 1e-6 makes them
    fail (by Knaster–Tarski no super-fixed point lies below the least fixed point)."""
    rng = np.random.default_rng(11)
    lowered_checks = 0
    for _ in range(200):
        mdp, target = random_mdp(rng)
        zero = ~can_reach(mdp, target)
        values, _ = max_reachability(mdp, target)
        upper = verify_upper_bound(mdp, target, zero, values)
        assert upper is not None
        assert (upper >= values).all() and (upper <= values + VERIFY_MARGIN).all()
        positive = np.flatnonzero((values > 1e-6) & ~target)
        if positive.size:
            low = values.copy()
            low[rng.choice(positive)] -= 1e-6
            assert verify_upper_bound(mdp, target, zero, low) is None
            lowered_checks += 1
    assert lowered_checks > 100


def test_values_short_of_the_maximum_are_refused_not_certified(monkeypatch):
    """Session 23's N = 10 certification (tests/data) without the almost-sure step and with
    only coarse switches, as the back-off makes them: policy iteration stopped up to 0.35 below
    the maximum, which would have certified 0.35 too high. Now it raises."""
    from deepcsrl.configs import compose
    from deepcsrl.exact import certified_probability
    from deepcsrl.experiment import build_setup, evaluated_states
    from deepcsrl.product import build_product

    setup = build_setup(compose(["+exp=adversary10"]))
    product = build_product(setup.game, setup.automaton, setup.discounts)
    strategy = np.load(DATA / "adversary10_cycling_strategy.npz")["strategy"].astype(np.int64)
    sources = evaluated_states(setup.grid, product)
    strict = max_reachability
    monkeypatch.setattr(exact_mdp, "almost_surely_reach", lambda mdp, target: target.copy())
    monkeypatch.setattr(exact_mdp, "max_reachability",
                        lambda mdp, target, **options: strict(
                            mdp, target, tolerance=1e-9, accurate_tolerance=1e-9, **options))
    with pytest.raises(SolverError, match="could not be proven"):
        certified_probability(product, strategy, sources=sources, backend="native")
