"""Certification of randomized controller strategies: pure strategies as one-hot distributions
give the same values, mixing breaks a stall the environment could hold, bad input is refused."""

import numpy as np
import pytest
from case_studies import case_study_product

from deepcsrl.errors import DeepCSRLError
from deepcsrl.exact import certified_probability, solve_discounted
from deepcsrl.games import CONTROLLER, game_from_transitions, load_map, robust_game
from deepcsrl.logic import translate
from deepcsrl.product import build_product


def one_hot(product, strategy):
    distribution = np.zeros(product.action_mask.shape)
    distribution[np.arange(product.num_states), strategy] = 1.0
    return distribution


@pytest.mark.parametrize("case", ["robust", "adversary"])
def test_one_hot_distributions_certify_like_pure_strategies(case):
    product = case_study_product(case)
    strategy = solve_discounted(product).strategy
    np.testing.assert_array_equal(certified_probability(product, one_hot(product, strategy)),
                                  certified_probability(product, strategy))


def stall_game():
    """Controller state 0: action 0 stays (the environment's state 1 sends it back), action 1
    goes to the goal 2 (label g, absorbing) with probability 1/2, else to the trap 3."""
    transitions = {(0, 0): {1: 1.0}, (0, 1): {2: 0.5, 3: 0.5}, (1, 0): {0: 1.0},
                   (2, 0): {2: 1.0}, (3, 0): {3: 1.0}}
    return game_from_transitions(("g",), [CONTROLLER, 1, 0, 0], transitions,
                                 [[], [], ["g"], []])


def test_mixing_a_stall_with_progress_reaches_the_goal():
    product = build_product(stall_game(), translate("F g"))
    start = product.start
    stall = np.zeros(product.num_states, dtype=np.int64)
    progress = np.where(product.game_state == 0, 1, 0)
    assert certified_probability(product, stall)[start] == 0.0
    assert certified_probability(product, progress)[start] == pytest.approx(0.5)
    mixed = one_hot(product, progress)
    choice = np.flatnonzero(product.game_state == 0)
    mixed[choice] = 0.0
    mixed[choice, 0] = mixed[choice, 1] = 0.5  # stall or progress, each half the time
    assert certified_probability(product, mixed)[start] == pytest.approx(0.5, abs=1e-12)


def test_bad_distributions_are_refused_naming_the_state():
    product = build_product(stall_game(), translate("F g"))
    good = one_hot(product, np.zeros(product.num_states, dtype=np.int64))
    p = int(np.flatnonzero(product.game_state == 0)[0])
    with pytest.raises(DeepCSRLError, match="shape"):
        certified_probability(product, good[:, :1])
    for bad_row, message in (([0.7, 0.7], "sum to 1"), ([1.5, -0.5], "negative"),
                             ([np.nan, 1.0], "non-finite")):
        bad = good.copy()
        bad[p, :2] = bad_row
        with pytest.raises(DeepCSRLError, match=message) as error:
            certified_probability(product, bad)
        assert f"state {p}" in str(error.value)


def test_epsilon_switches_may_not_be_mixed():
    game = robust_game(load_map("robust")).game
    product = build_product(game, translate("GF b | FG d"))  # two pairs: ε-switches exist
    assert product.num_pairs > 1
    strategy = solve_discounted(product).strategy
    distribution = one_hot(product, strategy)
    p = int(np.flatnonzero((product.owner == CONTROLLER) & ~product.is_dummy)[0])
    game_action = int(np.flatnonzero(product.action_mask[p, :product.num_game_actions])[0])
    distribution[p] = 0.0
    distribution[p, game_action] = distribution[p, product.num_game_actions] = 0.5
    with pytest.raises(DeepCSRLError, match="ε-switch mixed"):
        certified_probability(product, distribution)
