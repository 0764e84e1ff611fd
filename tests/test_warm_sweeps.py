"""The value-iteration sweeps that start the discounted strategy iteration
(``solve_discounted(warm_sweeps=W)``, default ``WARM_SWEEPS``) change where it starts, never
what it finds: the same values and strategies optimal for both players for any count of sweeps
— on random games with one- and two-pair formulas and on both case studies — and on the
adversary case study the default's start takes fewer linear solves than none."""

import numpy as np
import pytest
from case_studies import case_study_product
from fixed_points import assert_same_solution
from random_games import random_game

from deepcsrl.exact import solve_discounted
from deepcsrl.exact.discounted import WARM_SWEEPS
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product

FORMULAS = ["GF p & FG !q", "(GF p & FG q) | (FG p & GF q)", "F G p | G F q"]


@pytest.mark.parametrize("seed", range(9))
def test_any_count_of_warm_sweeps_gives_the_same_solution_on_random_games(seed):
    rng = np.random.default_rng(300 + seed)
    product = build_product(random_game(rng), translate(FORMULAS[seed % len(FORMULAS)]),
                            Discounts(0.9, 0.99, 0.999))
    cold = solve_discounted(product, warm_sweeps=0)
    for sweeps in (1, 7, WARM_SWEEPS, 1000):
        assert_same_solution(product, solve_discounted(product, warm_sweeps=sweeps), cold)


@pytest.mark.parametrize("case", ["robust", "adversary"])
def test_the_default_warm_start_solves_the_case_studies(case):
    product = case_study_product(case)  # the paper's discounts
    cold = solve_discounted(product, warm_sweeps=0)
    warm = solve_discounted(product)
    assert_same_solution(product, warm, cold)
    if case == "adversary":
        assert warm.iterations < cold.iterations
