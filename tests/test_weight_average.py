"""Deep minimax-Q's averaged network (``average_horizon``): an exponential moving average of the
online weights, which the run's values and strategy read, kept in checkpoints."""

import copy

import pytest
import torch
from test_tabular_minimax_q import gamble

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.learn.deep import DeepConfig, DeepLearner, train_deep
from deepcsrl.learn.networks import one_hot_game_features, product_features
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product

PLAYS, STEPS = 16, 4  # one iteration = 64 env steps


def learner_after(iterations: int, average_horizon: int, seed: int = 0):
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, PLAYS, max_steps=20, seed=seed)
    config = DeepConfig(total_steps=PLAYS * STEPS * iterations, num_envs=PLAYS, n_step=STEPS,
                        hidden=8, buffer_size=1000, batch_size=32, learning_starts=0,
                        gradient_steps=2, average_horizon=average_horizon)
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


def test_a_checkpoint_carries_the_average_and_continues_bit_for_bit():
    env, config, learner = learner_after(6, average_horizon=4 * PLAYS * STEPS)
    half = copy.deepcopy(config)
    half.total_steps //= 2
    train_deep(env, half, learner)
    saved = copy.deepcopy(learner.state_dict())
    env_state = (env.state.clone(), env.elapsed.clone(), env.generator.get_state())
    train_deep(env, config, learner)

    env2, _, resumed = learner_after(6, average_horizon=4 * PLAYS * STEPS, seed=5)
    resumed.load_state_dict(saved)
    env2.state, env2.elapsed = env_state[0], env_state[1]
    env2.generator.set_state(env_state[2])
    train_deep(env2, config, resumed)
    for a, b in zip(weights(learner.averaged), weights(resumed.averaged)):
        assert torch.equal(a, b)


def test_a_checkpoint_without_an_average_is_refused_by_an_averaging_learner():
    _, _, plain = learner_after(1, average_horizon=0)
    _, _, averaging = learner_after(1, average_horizon=1000)
    with pytest.raises(ValueError, match="no averaged network"):
        averaging.load_state_dict(plain.state_dict())
