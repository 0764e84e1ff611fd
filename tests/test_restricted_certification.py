"""Certifying only the sub-game reachable from some states gives exactly the full certification
there (the probability at a state depends only on what the strategy can reach from it)."""

import numpy as np
import pytest
from case_studies import case_study_product
from random_games import random_game, random_strategy

from deepcsrl.exact import certified_probability, solve_discounted
from deepcsrl.exact.mdp import MDP, restrict
from deepcsrl.logic import translate
from deepcsrl.product import build_product


def check(product, strategy, sources):
    full = certified_probability(product, strategy)
    restricted = certified_probability(product, strategy, sources)
    solved = ~np.isnan(restricted)
    assert solved[sources].all()
    # the same linear systems, solved in another order: equal up to round-off
    np.testing.assert_allclose(restricted[solved], full[solved], rtol=0, atol=1e-12)
    return solved


@pytest.mark.filterwarnings("ignore:no state of the game carries")
def test_random_games_restricted_equals_full():
    rng = np.random.default_rng(7)
    smaller = 0
    for formula in ["GF p", "FG q", "GF p & FG !q", "G(p -> F q)", "F G p | G F q", "p U q"] * 4:
        product = build_product(random_game(rng), translate(formula))
        strategy = random_strategy(rng, product)
        sources = rng.choice(product.num_states, size=int(rng.integers(1, 3)), replace=False)
        smaller += check(product, strategy, sources).sum() < product.num_states
    assert smaller > 5  # the restriction did leave states out


@pytest.mark.parametrize("case", ["robust", "adversary"])
def test_case_studies_restricted_equals_full(case):
    product = case_study_product(case)
    strategy = solve_discounted(product).strategy
    solved = check(product, strategy, [product.start])
    assert solved.sum() < product.num_states


def test_mixed_strategies_are_restricted_too():
    product = case_study_product("robust")
    rng = np.random.default_rng(0)
    weights = rng.random(product.action_mask.shape) * product.action_mask
    weights[:, product.num_game_actions:] = 0  # ε-switches stay pure (none here: one pair)
    distribution = weights / weights.sum(axis=1, keepdims=True)
    check(product, distribution, [product.start])


def test_restrict_refuses_a_set_that_is_not_closed():
    mdp = MDP(np.array([[[1]], [[0]]]), np.array([[[1.0]], [[1.0]]]), np.ones((2, 1), bool))
    with pytest.raises(ValueError, match="not closed"):
        restrict(mdp, np.array([True, False]))
    sub = restrict(mdp, np.array([True, True]))
    np.testing.assert_array_equal(sub.successors, mdp.successors)
