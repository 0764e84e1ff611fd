"""``uncorrected_returns``: n-step transitions run on through the exploratory moves of the players
named, not only through greedy ones (DQN's and Rainbow's n-step returns; Peng's Q(λ) with
λ = 1)."""

import pytest
import torch
from test_deep_minimax_q import certified_after_learning_the_tiny_game
from test_repeat_bounds import one_play
from test_tabular_minimax_q import gamble

import deepcsrl.learn.deep
from deepcsrl.envs import BatchedProductEnv
from deepcsrl.learn.deep import DeepConfig, DeepLearner, rollout_transitions, train_deep
from deepcsrl.learn.networks import one_hot_game_features, product_features
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product


def rows(**options) -> dict[str, torch.Tensor]:
    """The replay rows of :func:`one_play` (explorations at steps 0, 2, 3 and 5)."""
    played, owner = one_play()
    config = DeepConfig(exploration_repeat_mu=2.0, consistent=False, relabel=False, **options)
    return rollout_transitions(played, owner, config)


def test_every_transition_runs_on_to_the_rollout_s_end_through_both_players_exploration():
    uncorrected = rows(uncorrected_returns="both")
    assert uncorrected["next_state"].tolist() == [6] * 6
    # step t's return is the discounted sum of the rewards 2^t ... 32, each step discounting 0.5
    expected = [sum(2.0 ** u * 0.5 ** (u - t) for u in range(t, 6)) for t in range(6)]
    assert uncorrected["reward"].tolist() == pytest.approx(expected)
    assert uncorrected["discount"].tolist() == pytest.approx([0.5 ** (6 - t) for t in range(6)])
    # Watkins' returns (the default) stop before every exploratory move that no repeat covers
    assert rows()["next_state"].tolist() == [3, 2, 3, 6, 5, 6]


def test_returns_run_on_through_the_named_player_s_explorations_only():
    # the controller explores at step 0 (repeating at 2), the environment at 3 (repeating at 5);
    # a transition from step 0 itself always starts, whoever explored there
    assert rows(uncorrected_returns="environment")["next_state"].tolist() == [6, 2, 6, 6, 6, 6]
    assert rows(uncorrected_returns="controller")["next_state"].tolist() == [3, 3, 3, 6, 5, 6]


def test_uncorrected_returns_stop_at_a_restart():
    played, owner = one_play()
    played.truncated[2, 0] = True  # the play restarts after step 2
    config = DeepConfig(consistent=False, relabel=False, uncorrected_returns="both")
    ends = rollout_transitions(played, owner, config)["next_state"]
    assert ends.tolist() == [3, 3, 3, 6, 6, 6]


def test_bad_uncorrected_returns_are_refused():
    with pytest.raises(ValueError, match="uncorrected_returns other than none needs"):
        DeepConfig(uncorrected_returns="both", repeat_returns="bounds", exploration_repeat_mu=2.0)
    with pytest.raises(ValueError, match="uncorrected_returns='all' is not one of"):
        DeepConfig(uncorrected_returns="all")


@pytest.mark.slow  # ~10 s; CI runs it (.ci/run)
def test_the_deep_learner_learns_a_tiny_game_to_its_optimum_with_uncorrected_returns():
    assert certified_after_learning_the_tiny_game(uncorrected_returns="both") == pytest.approx(0.6)


def test_rollouts_after_uncorrected_until_are_stored_with_watkins_returns(monkeypatch):
    stored = []  # (the learner's env steps when stored, the env steps the rows were told)

    def recording(played, owner, config, env_steps=0):
        stored.append((learner.env_steps, env_steps))
        return rollout_transitions(played, owner, config, env_steps)

    monkeypatch.setattr(deepcsrl.learn.deep, "rollout_transitions", recording)
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 16, max_steps=20, seed=0)
    config = DeepConfig(total_steps=16 * 4 * 10, num_envs=16, n_step=4, hidden=8,
                        buffer_size=1000, batch_size=32, learning_starts=0, gradient_steps=1,
                        uncorrected_returns="both", uncorrected_until=0.35)
    learner = DeepLearner(env, config, product_features(env, one_hot_game_features(4)), seed=0)
    env.reset()
    train_deep(env, config, learner)
    # 10 iterations of 64 env steps, each stored with the steps played before it
    assert stored == [(64 * i, 64 * i) for i in range(10)]
    # uncorrected while fewer than 0.35 · 640 = 224 were played, Watkins' after (one_play
    # explores at steps 0, 2, 3 and 5)
    played, owner = one_play()
    phased = DeepConfig(exploration_repeat_mu=2.0, consistent=False, relabel=False,
                        uncorrected_returns="both", uncorrected_until=0.35, total_steps=640)
    assert rollout_transitions(played, owner, phased, 223)["next_state"].tolist() == [6] * 6
    watkins = rollout_transitions(played, owner, phased, 224)
    assert watkins["next_state"].tolist() == rows()["next_state"].tolist() == [3, 2, 3, 6, 5, 6]
