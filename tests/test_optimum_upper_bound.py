"""The optimum's upper bound is solved only where needed: proven from the lower bound by a few
backups where the bounds meet, left to the last discount setting elsewhere, and always equal to
what solving every setting's best response gives."""

import numpy as np
import pytest
from random_games import random_game

import deepcsrl.exact.certify as certify_module
from deepcsrl.configs import compose
from deepcsrl.errors import SolverError
from deepcsrl.exact import (
    best_response_probability,
    optimum_bounds,
    solve_discounted,
    upper_bound_from_environment,
)
from deepcsrl.exact.certify import proven_best_response_bound
from deepcsrl.experiment import build_setup, discount_schedule
from deepcsrl.logic import translate
from deepcsrl.product import build_product


def every_best_response(bounds):
    """The upper bound as it was before: every attempt's best response solved, combined (the
    product's states and moves are the same at every discount setting)."""
    upper = None
    for attempt in bounds.attempts:
        mine = upper_bound_from_environment(bounds.product, attempt.solution.strategy)
        upper = mine if upper is None else np.fmin(upper, mine)
    return upper


@pytest.fixture
def solves(monkeypatch):
    """Counts the best responses actually solved (not just proven)."""
    solved = []
    real = certify_module.best_response_probability

    def counted(product, strategy, backend="native", controller_strategy=None):
        solved.append(product.discounts)
        return real(product, strategy, backend, controller_strategy)

    monkeypatch.setattr(certify_module, "best_response_probability", counted)
    return solved


def test_bounds_that_meet_are_proven_without_a_solve(solves):
    """robust: the first setting's lower bound is the optimum (1 at the start); a few backups
    prove it, and no best response is solved."""
    cfg = compose(["+exp=robust"])
    setup = build_setup(cfg)
    bounds = optimum_bounds(setup.game, setup.automaton, discount_schedule(cfg))
    assert bounds.exact and [a.upper_by for a in bounds.attempts] == ["proof"]
    assert solves == []
    assert bounds.at(bounds.product.start) == pytest.approx((1.0, 1.0), abs=1e-9)
    solved = every_best_response(bounds)
    real = ~bounds.product.is_dummy
    np.testing.assert_allclose(bounds.upper[real], solved[real], atol=1e-9)


def test_only_the_last_setting_solves_a_best_response_and_nothing_is_lost(solves):
    """adversary (N = 5): the experiment's discounts leave gaps (0.012 at most), so their upper
    bound is skipped, and the tighter setting alone gives the bound that solving both gives."""
    cfg = compose(["+exp=adversary"])
    setup = build_setup(cfg)
    bounds = optimum_bounds(setup.game, setup.automaton, discount_schedule(cfg))
    first, last = bounds.attempts
    assert first.upper_by == "skipped" and last.upper_by in ("proof", "best response")
    assert len(solves) == (last.upper_by == "best response")
    real = ~bounds.product.is_dummy
    assert (first.upper[real] == 1.0).all()  # sound, and says nothing
    assert bounds.exact and bounds.at(bounds.product.start) == pytest.approx((0.2, 0.2), abs=1e-9)
    solved = every_best_response(bounds)
    np.testing.assert_allclose(bounds.upper[real], solved[real], atol=1e-12)


def test_random_games_give_the_bounds_of_solving_every_setting():
    rng = np.random.default_rng(7)
    automaton = translate("GF p & FG !q")
    schedule = [(0.9, 0.99, 0.999), (0.99, 0.9999, 0.999999)]
    for _ in range(15):
        game = random_game(rng)
        bounds = optimum_bounds(game, automaton, schedule)
        real = ~bounds.product.is_dummy
        solved = every_best_response(bounds)
        np.testing.assert_allclose(bounds.upper[real], solved[real], atol=1e-9)
        assert (bounds.lower[real] <= bounds.upper[real] + 1e-9).all()


def test_a_guess_below_the_best_response_is_never_proven():
    """The proof is sound: the best response itself passes, the same lowered by 1e-6 at any
    one state where it is positive does not."""
    setup = build_setup(compose(["+exp=adversary"]))
    product = build_product(setup.game, setup.automaton, setup.discounts)
    strategy = solve_discounted(product).strategy
    exact = best_response_probability(product, strategy)
    proven = proven_best_response_bound(product, strategy, exact)
    real = ~product.is_dummy
    assert proven is not None and (proven[real] >= exact[real]).all()
    assert (proven[real] <= exact[real] + 1e-8).all()
    rng = np.random.default_rng(0)
    undecided = np.flatnonzero(real & (exact > 1e-3) & (exact < 1 - 1e-6))
    for state in rng.choice(undecided, size=10, replace=False):
        lowered = exact.copy()
        lowered[state] -= 1e-6
        assert proven_best_response_bound(product, strategy, lowered) is None


def test_a_failed_last_best_response_falls_back_to_a_skipped_one(monkeypatch):
    """Where the last setting's best response cannot be solved, an earlier skipped one is
    solved instead (N = 25 needed it), so the upper bound is not left at 1."""
    cfg = compose(["+exp=adversary"])
    setup = build_setup(cfg)
    real = certify_module.best_response_probability
    calls = []

    def first_fails(product, strategy, backend="native", controller_strategy=None):
        calls.append(product.discounts)
        if len(calls) == 1:
            raise SolverError("values could not be proven (simulated)")
        return real(product, strategy, backend, controller_strategy)

    monkeypatch.setattr(certify_module, "best_response_probability", first_fails)
    # the same discounts twice: neither lower bound is the optimum everywhere (gap 0.012)
    bounds = optimum_bounds(setup.game, setup.automaton, [setup.discounts] * 2)
    first, last = bounds.attempts
    assert (first.upper_by, last.upper_by) == ("best response", "failed") and len(calls) == 2
    real_states = ~bounds.product.is_dummy
    np.testing.assert_allclose(bounds.upper[real_states], first.upper[real_states])
    assert bounds.upper[bounds.product.start] == pytest.approx(0.2, abs=1e-9)
