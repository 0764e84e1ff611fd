"""Tabular minimax-Q: the target's max/min by owner, masks, and learning a tiny game exactly."""

import numpy as np
import pytest
import torch

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.envs.batched import tie_ranks
from deepcsrl.exact import certified_probability, solve_discounted
from deepcsrl.games import CONTROLLER, ENVIRONMENT, game_from_transitions
from deepcsrl.learn import TabularConfig, TabularLearner, train_tabular
from deepcsrl.learn.rollout import greedy_actions, linear_schedule, state_values
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product


def test_max_at_controller_min_at_environment_among_available_actions():
    q = torch.tensor([[0.1, 0.9, 0.5], [0.1, 0.9, 0.5], [0.1, 0.9, 0.5]], dtype=torch.float64)
    mask = torch.tensor([[True, True, True], [True, True, True], [True, False, True]])
    owner = torch.tensor([CONTROLLER, ENVIRONMENT, CONTROLLER])
    assert greedy_actions(q, mask, owner, tie_ranks(torch.arange(3), 3)).tolist() == [1, 0, 2]
    assert state_values(q, mask, owner).tolist() == [0.9, 0.1, 0.5]


def test_schedules_are_linear_and_clamped():
    assert linear_schedule(0.5, 0.05, 0.0) == 0.5
    assert linear_schedule(0.5, 0.05, 0.5) == pytest.approx(0.275)
    assert linear_schedule(0.5, 0.05, 2.0) == pytest.approx(0.05)


def gamble():
    C, E = CONTROLLER, ENVIRONMENT
    return game_from_transitions(
        ["b"], [C, E, C, C],
        {(0, 0): {2: 0.6, 3: 0.4}, (0, 1): {1: 1.0}, (1, 0): {2: 1.0}, (1, 1): {3: 1.0},
         (2, 0): {2: 1.0}, (3, 0): {3: 1.0}},
        [[], [], ["b"], []])


def test_learns_the_exact_discounted_values_of_a_tiny_game():
    # short discounts so that a few thousand updates converge; the optimum (0.6, 'safe') holds
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 64, max_steps=20, seed=0)
    config = TabularConfig(total_steps=64 * 4000, num_envs=64, alpha_start=0.5, alpha_end=0.0,
                           epsilon_start=0.5, epsilon_end=0.5)
    learner = train_tabular(env, config)
    exact = solve_discounted(product)
    learned = np.where(product.action_mask, learner.q.numpy(), np.nan)
    assert np.nanmax(np.abs(learned - exact.q_values)) < 0.02
    strategy = learner.strategy(env)
    assert certified_probability(product, strategy)[product.start] == pytest.approx(0.6)


def test_collisions_average_instead_of_adding():
    # every play starts in s0 and takes the action that wins the tie of the initial values
    # there (its tie rank): 500 plays hit one entry at once
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 500, random_start=False, seed=1)
    config = TabularConfig(total_steps=500, num_envs=500, alpha_start=1.0, alpha_end=1.0,
                           epsilon_start=0.0, epsilon_end=0.0, q_init=1.0)
    learner = train_tabular(env, config)
    # with every V(next) = 1 the target is 0 + γ · 1; one averaged update with α = 1 lands on it
    # (adding the 500 TD errors would give 1 + 500 · (0.95 - 1) = -24)
    start = product.start
    taken = int(torch.where(env.action_mask[start], env.tie_rank[start], -1).argmax())
    assert learner.q[start, taken].item() == pytest.approx(0.95)
    others = env.action_mask[start].clone()
    others[taken] = False
    assert torch.all(learner.q[start][others] == 1.0)  # nobody played them
    assert learner.env_steps == 500


def test_advantage_learning_keeps_values_and_best_actions_and_widens_gaps():
    # fixed point of the gap-increasing target: the best action keeps Q*, every other action
    # moves 1/(1-β) times as far from V* (down at controller states, up at environment states)
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 64, max_steps=20, seed=0)
    beta = 0.5
    config = TabularConfig(total_steps=64 * 6000, num_envs=64, alpha_start=0.5, alpha_end=0.0,
                           epsilon_start=0.5, epsilon_end=0.5, action_gap=beta)
    learner = train_tabular(env, config)
    exact = solve_discounted(product)
    v = exact.values[:, None]
    expected = v + (exact.q_values - v) / (1 - beta)
    learned = np.where(product.action_mask, learner.q.numpy(), np.nan)
    assert np.nanmax(np.abs(learned - expected)) < 0.03
    certified = certified_probability(product, learner.strategy(env))
    assert certified[product.start] == pytest.approx(0.6)
    with pytest.raises(ValueError, match="action_gap"):
        TabularConfig(action_gap=1.0)


@pytest.mark.filterwarnings("ignore:no state of the game carries")
def test_epsilon_switch_targets_earn_nothing_and_do_not_discount():
    # one controller state labelled a, b: copy 'good' (GF a & FG b) is in B, the other in C
    game = game_from_transitions(["a", "b", "c", "d"], [CONTROLLER], {(0, 0): {0: 1.0}},
                                 [["a", "b"]])
    discounts = Discounts(0.5, 0.9, 0.95)
    product = build_product(game, translate("(GF a & FG b) | (GF c & FG d)"), discounts)
    A = product.num_game_actions
    bad = next(p for p in range(product.num_states) if product.in_c[p] and not product.is_dummy[p])
    good = next(p for p in range(product.num_states) if product.in_b[p])
    switch = A + int(product.copy[good])
    dummy = int(product.successors[bad, switch, 0])
    q = torch.zeros(product.num_states, product.num_actions, dtype=torch.float64)
    q[bad, switch] = 1.0  # the greedy action at `bad` is the switch into the good copy
    q[dummy, 0] = 0.7
    q[good, 0] = 0.4
    env = BatchedProductEnv(product, 1, random_start=False, seed=0)
    env.reset()
    env.state[:] = bad
    config = TabularConfig(total_steps=2, num_envs=1, alpha_start=1.0, alpha_end=1.0,
                           epsilon_start=0.0, epsilon_end=0.0)
    learner = train_tabular(env, config, TabularLearner(q.clone()))
    # ε_j: reward 0, discount 1 → Q(bad, ε_j) = V(dummy) = 0.7; then ε' (a C* state):
    # its own reward 0 and discount γ_C: 0.5 · V(good) = 0.5 · 0.4
    assert learner.q[bad, switch].item() == pytest.approx(0.7)
    assert learner.q[dummy, 0].item() == pytest.approx(0.2)
    assert learner.env_steps == 2
