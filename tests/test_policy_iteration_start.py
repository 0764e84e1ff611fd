"""Policy iteration for maximal reachability started from a given strategy (a hint): the same
values as from moves towards the target, whatever the hint — unavailable actions and loops that
never reach the target included."""

import numpy as np
from random_games import random_mdp

from deepcsrl.exact.mdp import _start_from, can_reach, evaluate_reachability, max_reachability


def test_any_hint_gives_the_maximum_on_random_mdps():
    rng = np.random.default_rng(7)
    kept = 0
    for _ in range(300):
        n = int(rng.integers(3, 20))
        mdp = random_mdp(rng, n=n, zero_share=float(rng.uniform(0.2, 0.6)))
        target = rng.random(n) < 0.2
        expected, _ = max_reachability(mdp, target)
        hint = rng.integers(-1, mdp.mask.shape[1] + 1, n)  # some out of range, some unavailable
        values, strategy = max_reachability(mdp, target, initial_strategy=hint)
        np.testing.assert_allclose(values, expected, atol=1e-9)
        zero = ~can_reach(mdp, target)
        np.testing.assert_allclose(evaluate_reachability(mdp, strategy, target, zero), values,
                                   atol=1e-12)
        kept += int((_start_from(mdp, target, hint, np.zeros(n, np.int64)) == hint).sum())
    assert kept > 300  # the hints were used, not all replaced


def test_the_start_keeps_the_hint_only_where_it_reaches_the_target():
    """Three states: 0 —a0→ 1 —a0→ 1 (a loop that never reaches), 1 —a1→ 2 (the target)."""
    from deepcsrl.exact.mdp import MDP

    successors = np.array([[[1], [2]], [[1], [2]], [[2], [2]]])
    probabilities = np.ones((3, 2, 1))
    mask = np.array([[True, False], [True, True], [True, True]])
    mdp = MDP(successors, np.where(mask[:, :, None], probabilities, 0.0), mask)
    target = np.array([False, False, True])
    closer = np.array([0, 1, 0])
    # state 0 plays a0 to 1, which loops under the hint: neither reaches the target, so both
    # take the closer moves; a hint of a1 at state 0 is unavailable there
    np.testing.assert_array_equal(_start_from(mdp, target, np.array([0, 0, 0]), closer), closer)
    np.testing.assert_array_equal(_start_from(mdp, target, np.array([1, 1, 0]), closer),
                                  [0, 1, 0])
    values, _ = max_reachability(mdp, target, initial_strategy=np.array([0, 0, 0]))
    np.testing.assert_allclose(values, [1.0, 1.0, 1.0])


def test_certification_and_best_response_started_from_a_discounted_solution_are_unchanged():
    """On random games: the certified probability of a strategy and the best response to the
    environment's, each solved natively from the discounted solution's other half, equal what
    the default start gives."""
    from random_games import random_game, random_strategy

    from deepcsrl.exact import certified_probability, solve_discounted
    from deepcsrl.exact.certify import best_response_probability
    from deepcsrl.logic import translate
    from deepcsrl.product import Discounts, build_product

    rng = np.random.default_rng(21)
    for formula in ("GF p & FG !q", "(GF p & FG q) | (FG p & GF q)", "F G p | G F q") * 3:
        product = build_product(random_game(rng), translate(formula),
                                Discounts(0.9, 0.99, 0.999))
        solution = solve_discounted(product)
        for strategy in (solution.strategy, random_strategy(rng, product)):
            np.testing.assert_allclose(
                certified_probability(product, strategy, backend="native",
                                      environment_strategy=solution.strategy),
                certified_probability(product, strategy, backend="native"), atol=1e-9)
        np.testing.assert_allclose(
            best_response_probability(product, strategy, controller_strategy=solution.strategy),
            best_response_probability(product, strategy), atol=1e-9)
