"""Averaged learners (``average_horizon``, ``average_from``): deep minimax-Q's exponential moving
average of the online weights or their uniform mean over the end of the run, and tabular
minimax-Q's exponential average of the Q-table, which the run's values and strategy read, kept
in checkpoints."""

import copy

import pytest
import torch
from test_tabular_minimax_q import gamble

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.exact import solve_discounted
from deepcsrl.learn.deep import DeepConfig, DeepLearner, train_deep
from deepcsrl.learn.networks import one_hot_game_features, product_features
from deepcsrl.learn.tabular import TabularConfig, TabularLearner, train_tabular
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product

PLAYS, STEPS = 16, 4  # one iteration = 64 env steps


def learner_after(iterations: int, average_horizon: int, seed: int = 0,
                  average_from: float | None = None):
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, PLAYS, max_steps=20, seed=seed)
    config = DeepConfig(total_steps=PLAYS * STEPS * iterations, num_envs=PLAYS, n_step=STEPS,
                        hidden=8, buffer_size=1000, batch_size=32, learning_starts=0,
                        gradient_steps=2, average_horizon=average_horizon,
                        average_from=average_from)
    learner = DeepLearner(env, config, product_features(env, one_hot_game_features(4)), seed)
    env.reset()
    return env, config, learner


def weights(network):
    return [p.detach().clone() for p in network.parameters()]


def test_the_average_follows_the_online_weights_with_its_horizon():
    # horizon = 2 iterations: each iteration moves the average half way to the online weights
    env, config, learner = learner_after(1, average_horizon=2 * PLAYS * STEPS)
    initial = weights(learner.network)
    assert all(torch.equal(a, b) for a, b in zip(weights(learner.averaged), initial))
    train_deep(env, config, learner)
    online = weights(learner.network)
    assert not all(torch.equal(a, b) for a, b in zip(online, initial))  # it did learn
    for average, start, now in zip(weights(learner.averaged), initial, online):
        torch.testing.assert_close(average, 0.5 * (start + now))


def test_values_and_strategy_are_read_from_the_average():
    env, config, learner = learner_after(20, average_horizon=10 * PLAYS * STEPS)
    train_deep(env, config, learner)
    states = torch.arange(env.num_states)
    with torch.no_grad():
        averaged = learner.averaged(states).double() / learner.reward_scale
        online = learner.network(states).double() / learner.reward_scale
    assert not torch.allclose(averaged, online)
    torch.testing.assert_close(learner.q_values(states), averaged)


def test_without_a_horizon_the_online_network_is_reported():
    env, config, learner = learner_after(3, average_horizon=0)
    train_deep(env, config, learner)
    assert learner.averaged is None and learner.reported is learner.network
    assert "averaged" not in learner.state_dict()


@pytest.mark.parametrize("average", [
    dict(average_horizon=4 * PLAYS * STEPS),  # exponential
    dict(average_horizon=0, average_from=0.25),  # uniform: the stop falls inside the window
])
def test_a_checkpoint_carries_the_average_and_continues_bit_for_bit(average):
    env, config, learner = learner_after(8, **average)
    half = copy.deepcopy(config)
    half.total_steps //= 2  # stops after 4 iterations (its window, like every schedule, is a
    # fraction of its own total_steps: from iteration 2)
    train_deep(env, half, learner)
    saved = copy.deepcopy(learner.state_dict())
    env_state = (env.state.clone(), env.elapsed.clone(), env.generator.get_state())
    train_deep(env, config, learner)

    env2, _, resumed = learner_after(8, seed=5, **average)
    resumed.load_state_dict(saved)
    env2.state, env2.elapsed = env_state[0], env_state[1]
    env2.generator.set_state(env_state[2])
    train_deep(env2, config, resumed)
    for a, b in zip(weights(learner.averaged), weights(resumed.averaged)):
        assert torch.equal(a, b)


@pytest.mark.parametrize("average_horizon", [0, 2 * PLAYS * STEPS])
def test_the_window_average_is_the_uniform_mean_of_its_iterates(average_horizon):
    # 10 iterations, the window from 0.6 of the run: the mean of the online weights at the ends
    # of iterations 7-10, whatever came before it (an exponential average or none)
    env, config, learner = learner_after(10, average_horizon, average_from=0.6)
    iterates = []
    train_deep(env, config, learner, on_iteration=lambda learner, stats: iterates.append(
        weights(learner.network)), log_every=1)
    assert len(iterates) == 10
    window = iterates[6:]
    for average, *ends in zip(weights(learner.averaged), *window):
        torch.testing.assert_close(average, torch.stack(ends).mean(0))
    # a mean, not the last iterate
    assert not torch.allclose(weights(learner.averaged)[0], iterates[-1][0])


def test_a_window_that_starts_at_the_end_is_refused():
    with pytest.raises(ValueError, match="average_from"):
        DeepConfig(average_from=1.0)


def test_a_checkpoint_without_an_average_is_refused_by_an_averaging_learner():
    _, _, plain = learner_after(1, average_horizon=0)
    _, _, averaging = learner_after(1, average_horizon=1000)
    with pytest.raises(ValueError, match="no averaged network"):
        averaging.load_state_dict(plain.state_dict())


def tabular_run(iterations: int, average_horizon: int, alpha: float = 0.5, seed: int = 0):
    """The gamble's product (8 table entries: averaged every iteration of 64 env steps) and a
    tabular config with a constant step size ``alpha`` (a schedule that never ends at 0)."""
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 64, max_steps=20, seed=seed)
    config = TabularConfig(total_steps=64 * iterations, num_envs=64, alpha_start=alpha,
                           alpha_end=alpha, epsilon_start=0.5, epsilon_end=0.5,
                           average_horizon=average_horizon)
    return product, env, config


def test_the_tabular_average_follows_the_table_with_its_horizon():
    # horizon = 2 iterations: one iteration moves the average half way to the table
    _, env, config = tabular_run(1, average_horizon=2 * 64, alpha=1.0)
    learner = TabularLearner.fresh(env, config)
    env.reset()
    initial = learner.averaged.clone()
    train_tabular(env, config, learner)
    assert not torch.equal(learner.q, initial)  # it did learn
    torch.testing.assert_close(learner.averaged, 0.5 * (initial + learner.q))
    states = torch.arange(env.num_states)
    torch.testing.assert_close(learner.q_values(states), learner.averaged)


def test_the_tabular_average_settles_where_the_table_keeps_moving():
    # α stays 0.5: the table's entry with a random successor (s0, safe: 0.6 / 0.4) jumps with
    # every sample, the average over 500 iterations sits on the exact value
    product, env, config = tabular_run(6000, average_horizon=500 * 64)
    learner = train_tabular(env, config)
    exact = solve_discounted(product).q_values[product.start, 0]
    table_errors = []
    for _ in range(20):
        config.total_steps += 64 * 10
        train_tabular(env, config, learner)
        table_errors.append(abs(learner.q[product.start, 0].item() - exact))
        assert abs(learner.averaged[product.start, 0].item() - exact) < 0.05
    assert max(table_errors) > 0.1  # seeds 0-2: table 0.15-0.22, average 0.005-0.03 off


def test_a_tabular_checkpoint_carries_the_average_and_a_plain_one_is_refused():
    _, env, config = tabular_run(50, average_horizon=64 * 10)
    learner = train_tabular(env, config)
    saved = copy.deepcopy(learner.state_dict())
    resumed = TabularLearner.fresh(env, config)
    resumed.load_state_dict(saved)
    assert torch.equal(resumed.averaged, learner.averaged)
    _, env, plain = tabular_run(1, average_horizon=0)
    assert "averaged" not in train_tabular(env, plain).state_dict()
    with pytest.raises(ValueError, match="no averaged Q-table"):
        TabularLearner.fresh(env, config).load_state_dict(train_tabular(env, plain).state_dict())
