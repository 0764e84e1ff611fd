"""The self-loop-consistent Bellman operator that deep minimax-Q's ``consistent`` targets
follow, validated model-based: its fixed point's greedy controller strategy is certified optimal
on both case studies and on random games, and it widens the stall gaps that the standard operator
leaves at ``1 − γ²``.

The operator here is the two-step version the learner samples most: a controller action whose
environment successor (playing its own greedy action) returns the play to the same product state
bootstraps from ``Q(x, a)`` instead of ``V(x)``.
"""

import numpy as np
import pytest
from case_studies import case_study_product
from fixed_points import consistent_fixed_point, greedy_controller
from random_games import random_game

from deepcsrl.exact import certified_probability, q_values, solve_discounted
from deepcsrl.games import load_map, robust_game
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product


@pytest.mark.parametrize("case", ["robust", "adversary"])
def test_case_studies_greedy_strategy_of_the_fixed_point_is_optimal(case):
    discounts = Discounts(0.9, 0.99, 0.9999) if case == "robust" else Discounts(0.99, 0.999,
                                                                                 0.99999)
    product = case_study_product(case, discounts)
    optimum = certified_probability(product, solve_discounted(product).strategy)
    q = consistent_fixed_point(product, iterations=3000)
    certified = certified_probability(product, greedy_controller(product, q))
    real = ~product.is_dummy
    np.testing.assert_allclose(certified[real], optimum[real], atol=1e-9)
    if case == "robust":  # the stall at (0, 1), pushing north: the environment holds it there
        stall = product.encode(robust_game(load_map("robust")).state((0, 1)),
                               product.automaton.initial, 0)
        best = np.nanmax(q[stall])
        standard = q_values(product, solve_discounted(product).values)[stall]
        assert np.nanmax(standard) - standard[0] < 1e-3 * best  # 1 − γ² of the value
        # the loop's value decays by γ² a sweep: after 3000 sweeps the gap is ~45% of the value
        assert best - q[stall, 0] > 0.3 * best


@pytest.mark.filterwarnings("ignore:no state of the game carries")
def test_random_games_greedy_strategy_of_the_fixed_point_is_optimal():
    rng = np.random.default_rng(3)
    checked = 0
    for formula in ["GF p", "FG q", "GF p & FG !q", "G(p -> F q)", "F G p | G F q", "p U q"] * 3:
        product = build_product(random_game(rng), translate(formula),
                                Discounts(0.999, 0.999999, 0.999999999))
        optimum = certified_probability(product, solve_discounted(product).strategy)
        q = consistent_fixed_point(product, iterations=4000)
        certified = certified_probability(product, greedy_controller(product, q))
        real = ~product.is_dummy
        np.testing.assert_allclose(certified[real], optimum[real], atol=1e-9, err_msg=formula)
        checked += real.sum()
    assert checked > 100
