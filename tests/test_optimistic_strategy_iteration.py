"""Strategy iteration whose first rounds answer the controller with an environment strategy
improved only a few times (``solve_discounted(optimistic_rounds=r)``) solves the same
discounted game as Hoffman–Karp's exact rounds (``optimistic_rounds=0``): the same values,
strategies optimal for both players — on random games with one- and two-pair formulas, from
value-iteration and from given starts, and on both case studies."""

import numpy as np
import pytest
from case_studies import case_study_product
from fixed_points import assert_same_solution
from random_games import random_game

from deepcsrl.exact import solve_discounted
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product

FORMULAS = ["GF p & FG !q", "(GF p & FG q) | (FG p & GF q)", "F G p | G F q"]


@pytest.mark.parametrize("seed", range(12))
def test_optimistic_rounds_give_hoffman_karps_values_on_random_games(seed):
    rng = np.random.default_rng(100 + seed)
    game = random_game(rng)
    product = build_product(game, translate(FORMULAS[seed % len(FORMULAS)]),
                            Discounts(0.9, 0.99, 0.999))
    exact = solve_discounted(product, optimistic_rounds=0)
    start = np.array([rng.choice(np.flatnonzero(m)) for m in product.action_mask])
    for rounds in (1, 8, 1000):
        for initial in (None, start):
            optimistic = solve_discounted(product, optimistic_rounds=rounds,
                                          initial_strategy=initial)
            assert_same_solution(product, optimistic, exact)


@pytest.mark.parametrize("case", ["robust", "adversary"])
def test_optimistic_rounds_solve_the_case_studies(case):
    product = case_study_product(case)  # the paper's discounts
    exact = solve_discounted(product, optimistic_rounds=0)
    optimistic = solve_discounted(product)
    assert_same_solution(product, optimistic, exact)
