"""Balanced replay (``balanced_replay``): the state-action table keeps each pair's newest
transitions, samples uniformly over the pairs seen, and travels in checkpoints bit for bit."""

import collections
import copy

import pytest
import torch
from test_deep_minimax_q import certified_after_learning_the_tiny_game
from test_replay_buffer import transitions
from test_tabular_minimax_q import gamble

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.learn.deep import DeepConfig, DeepLearner, train_deep
from deepcsrl.learn.networks import one_hot_game_features, product_features
from deepcsrl.learn.replay import StateActionReplay, concatenate
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product

CPU = torch.device("cpu")


def pair_transitions(states, actions, rewards):
    n = len(states)
    fields = transitions(0, n, num_actions=2)
    fields.update(state=torch.tensor(states), action=torch.tensor(actions),
                  reward=torch.tensor(rewards, dtype=torch.float32))
    return fields


def test_each_pair_keeps_its_newest_transitions_across_and_within_adds():
    table = StateActionReplay(num_states=3, num_actions=2, slots=2, device=CPU)
    # pair (0, 1) three times in one add: the first is dropped; pair (1, 0) once
    table.add(**pair_transitions([0, 0, 0, 1], [1, 1, 1, 0], [1.0, 2.0, 3.0, 4.0]))
    rewards = table.storage["reward"].view(6, 2)
    assert sorted(rewards[0 * 2 + 1].tolist()) == [2.0, 3.0] and rewards[1 * 2 + 0, 0] == 4.0
    table.add(**pair_transitions([0, 2], [1, 1], [5.0, 6.0]))  # (0, 1) again: 2 goes
    assert sorted(rewards[0 * 2 + 1].tolist()) == [3.0, 5.0]
    assert table.size == 3 and table.visited[:3].tolist() == [1, 2, 5]  # in order of first visit


def test_samples_are_uniform_over_pairs_not_over_visits():
    table = StateActionReplay(num_states=3, num_actions=2, slots=4, device=CPU)
    table.add(**pair_transitions([0] * 999 + [2], [0] * 999 + [1], [1.0] * 999 + [2.0]))
    batch = table.sample(20000, torch.Generator().manual_seed(0))
    seen = collections.Counter((batch.state * 2 + batch.action).tolist())
    assert set(seen) == {0, 5} and abs(seen[0] - seen[5]) < 600  # 10,000 each ± 4σ
    # a pair with one transition is sampled from that one slot only
    assert (batch.reward[batch.state == 2] == 2.0).all()
    both = concatenate(batch, table.sample(5, torch.Generator().manual_seed(1)))
    assert both.state.shape == (20005,) and both.next_mask.shape == (20005, 2)
    with pytest.raises(ValueError, match="empty"):
        StateActionReplay(3, 2, 4, CPU).sample(1, torch.Generator())


def learner(iterations: int, balanced: float, seed: int = 0):
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 16, max_steps=20, seed=seed)
    config = DeepConfig(total_steps=16 * 4 * iterations, num_envs=16, n_step=4, hidden=8,
                        buffer_size=1000, batch_size=32, learning_starts=0, gradient_steps=2,
                        balanced_replay=balanced, balanced_slots=3)
    deep = DeepLearner(env, config, product_features(env, one_hot_game_features(4)), seed)
    env.reset()
    return env, config, deep


def test_a_checkpoint_carries_the_table_and_continues_bit_for_bit():
    env, config, first = learner(6, balanced=0.5)
    half = copy.deepcopy(config)
    half.total_steps //= 2
    train_deep(env, half, first)
    assert first.table.size > 0
    saved = copy.deepcopy(first.state_dict())
    env_state = (env.state.clone(), env.elapsed.clone(), env.generator.get_state())
    train_deep(env, config, first)

    env2, _, resumed = learner(6, balanced=0.5, seed=5)
    resumed.load_state_dict(saved)
    env2.state, env2.elapsed = env_state[0], env_state[1]
    env2.generator.set_state(env_state[2])
    train_deep(env2, config, resumed)
    for a, b in zip(first.network.parameters(), resumed.network.parameters()):
        assert torch.equal(a, b)
    _, _, plain = learner(1, balanced=0.0)
    with pytest.raises(ValueError, match="no state-action replay table"):
        resumed.load_state_dict(plain.state_dict())


def test_the_option_is_checked():
    with pytest.raises(ValueError, match="balanced_replay"):
        DeepConfig(balanced_replay=1.5)
    with pytest.raises(ValueError, match="balanced_slots"):
        DeepConfig(balanced_slots=0)


@pytest.mark.slow  # ~8 s; CI runs it (.ci/run)
def test_the_deep_learner_learns_a_tiny_game_to_its_optimum_with_balanced_replay():
    assert certified_after_learning_the_tiny_game(balanced_replay=0.5) == pytest.approx(0.6)
