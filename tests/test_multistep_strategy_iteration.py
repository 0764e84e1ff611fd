"""Strategy iteration whose improvement steps look several Bellman steps ahead
(``solve_discounted(lookahead=h)``) solves the same discounted game as Hoffman–Karp's one-step
switches (``lookahead=1``): the same values at every state, strategies that are optimal for both
players, on random games with two-pair formulas (ε-switches, dummies) and on both case studies —
in fewer linear solves where improvements must travel across the product."""

import numpy as np
import pytest
from case_studies import case_study_product
from fixed_points import assert_same_solution
from random_games import random_game

from deepcsrl.exact import solve_discounted
from deepcsrl.exact.discounted import LOOKAHEAD
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product

FORMULAS = ["GF p & FG !q", "(GF p & FG q) | (FG p & GF q)", "F G p | G F q"]


@pytest.mark.parametrize("seed", range(12))
def test_lookahead_gives_hoffman_karps_values_on_random_games(seed):
    rng = np.random.default_rng(seed)
    game = random_game(rng)
    formula = FORMULAS[seed % len(FORMULAS)]
    product = build_product(game, translate(formula), Discounts(0.9, 0.99, 0.999))
    one_step = solve_discounted(product, lookahead=1)
    for lookahead in (2, LOOKAHEAD, 50):
        ahead = solve_discounted(product, lookahead=lookahead)
        assert_same_solution(product, ahead, one_step)


@pytest.mark.parametrize("case", ["robust", "adversary"])
def test_lookahead_solves_the_case_studies_in_fewer_linear_solves(case):
    product = case_study_product(case)  # the paper's discounts
    one_step = solve_discounted(product, lookahead=1)
    ahead = solve_discounted(product)
    assert_same_solution(product, ahead, one_step)
    assert ahead.iterations <= one_step.iterations
    if case == "adversary":  # 28 → 20 when this was written (N = 10: 55 → 18)
        assert ahead.iterations < one_step.iterations


def test_a_lookahead_below_one_is_refused():
    with pytest.raises(ValueError, match="lookahead must be at least 1"):
        solve_discounted(case_study_product("robust"), lookahead=0)
