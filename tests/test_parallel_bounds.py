"""Large products bound the optimum with two processes: each setting's lower bound certified in a
forked child beside the next setting's solve (and the last one's best response). The bounds are
those of one thing at a time, and a certification the child cannot finish falls back to the
trivial bound, as in one process."""

import multiprocessing
import time

import numpy as np
import pytest
from case_studies import case_study
from random_games import random_game

import deepcsrl.exact.certify as certify_module
from deepcsrl.errors import SolverError
from deepcsrl.exact import optimum_bounds
from deepcsrl.exact.certify import TIGHTER_DISCOUNTS
from deepcsrl.logic import translate

SCHEDULE = ((0.9, 0.99, 0.999),) + TIGHTER_DISCOUNTS  # three settings: the middle one matters


def bounds(monkeypatch, game, formula, parallel: bool):
    monkeypatch.setattr(certify_module, "PARALLEL_FROM", 0 if parallel else 10**12)
    return optimum_bounds(game, translate(formula), SCHEDULE)


def same(a, b):
    assert [x.discounts for x in a.attempts] == [x.discounts for x in b.attempts]
    assert [x.upper_by for x in a.attempts] == [x.upper_by for x in b.attempts]
    assert a.certified_by == b.certified_by
    np.testing.assert_allclose(a.lower, b.lower, atol=1e-12)
    np.testing.assert_allclose(a.upper, b.upper, atol=1e-12)
    for x, y in zip(a.attempts, b.attempts):
        np.testing.assert_allclose(x.lower, y.lower, atol=1e-12)


@pytest.mark.parametrize("case", ["robust", "adversary"])
def test_the_case_studies_get_the_same_bounds_with_two_processes(monkeypatch, case):
    game, formula = case_study(case)
    same(bounds(monkeypatch, game, formula, True), bounds(monkeypatch, game, formula, False))


@pytest.mark.filterwarnings("ignore:no state of the game carries")
def test_random_games_get_the_same_bounds_with_two_processes(monkeypatch):
    rng = np.random.default_rng(5)
    formulas = ["GF p & FG !q", "(GF p & FG q) | (GF q & FG !p)", "FG q"]
    settled_early = 0
    for case in range(6):
        game = random_game(rng)
        one = bounds(monkeypatch, game, formulas[case % 3], False)
        two = bounds(monkeypatch, game, formulas[case % 3], True)
        same(one, two)
        settled_early += len(one.attempts) < len(SCHEDULE)
    assert settled_early  # some speculative work was dropped, with the same bounds


def test_a_certification_the_child_cannot_compute_gives_the_trivial_bound(monkeypatch):
    game, formula = case_study("robust")

    def fails(*args, **kwargs):
        raise SolverError("the solve did not converge")

    monkeypatch.setattr(certify_module, "certified_probability", fails)
    result = bounds(monkeypatch, game, formula, True)
    real = ~result.product.is_dummy
    assert (result.lower[real] == 0).all()  # sound: nothing was certified
    assert len(result.attempts) == len(SCHEDULE)


def test_an_interrupted_solve_leaves_no_child_certifying(monkeypatch):
    game, formula = case_study("robust")
    solves = []
    real_solve = certify_module.solve_discounted

    def second_fails(*args, **kwargs):
        solves.append(1)
        if len(solves) == 2:
            raise KeyboardInterrupt  # the user stops the solve during the second setting
        return real_solve(*args, **kwargs)

    def slow_certification(*args, **kwargs):
        time.sleep(60)

    monkeypatch.setattr(certify_module, "solve_discounted", second_fails)
    monkeypatch.setattr(certify_module, "certified_probability", slow_certification)
    started = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        bounds(monkeypatch, game, formula, True)
    assert not multiprocessing.active_children()  # the child was killed, not waited for
    assert time.perf_counter() - started < 30
