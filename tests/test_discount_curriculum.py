"""The discount curriculum: horizons shortened at the start of learning and grown back to the
product's own discounts (which every run is judged by); the env reports rewards and discounts
under those in force; impossible shortenings are refused naming the option; a learner that
follows the curriculum still learns the product's exact values, and resumes bit for bit."""

import numpy as np
import pytest
import torch
from test_tabular_minimax_q import gamble

from deepcsrl.configs import compose
from deepcsrl.envs import BatchedProductEnv
from deepcsrl.exact import certified_probability, solve_discounted
from deepcsrl.experiment import ConfigError, build_setup
from deepcsrl.learn.deep import DeepConfig, DeepLearner, train_deep
from deepcsrl.learn.networks import one_hot_game_features, product_features
from deepcsrl.learn.rollout import (
    HORIZON_STAGES,
    DiscountCurriculum,
    follow_curriculum,
    learning_discounts,
)
from deepcsrl.learn.tabular import TabularConfig, TabularLearner, train_tabular
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, ProductError, build_product
from deepcsrl.run.config import build_run


def test_shortening_multiplies_every_one_minus_gamma_and_keeps_the_order():
    d = Discounts(0.99, 0.999, 0.99999)
    assert d.shortened(1.0) is d
    short = d.shortened(10.0)
    assert short.as_tuple() == pytest.approx((0.9, 0.99, 0.9999), abs=1e-12)
    assert 0 < short.gamma_c < short.gamma_b < short.gamma < 1
    with pytest.raises(ProductError, match="gamma_c.*below 100"):
        d.shortened(100.0)
    with pytest.raises(ProductError, match=">= 1"):
        d.shortened(0.5)


def test_a_product_under_other_discounts_is_the_product_built_with_them():
    game, automaton = gamble(), translate("GF b")
    product = build_product(game, automaton, Discounts(0.5, 0.9, 0.95))
    other = Discounts(0.3, 0.6, 0.8)
    moved, built = product.with_discounts(other), build_product(game, automaton, other)
    assert moved.discounts == other and product.discounts == Discounts(0.5, 0.9, 0.95)
    np.testing.assert_array_equal(moved.reward, built.reward)
    np.testing.assert_array_equal(moved.discount, built.discount)
    np.testing.assert_allclose(solve_discounted(moved).values, solve_discounted(built).values,
                               atol=1e-12)


def test_the_env_reports_rewards_under_the_discounts_in_force():
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 8, seed=0)
    states = torch.arange(product.num_states)
    actions = torch.zeros_like(states)
    before = env.reward_discount(states, actions)
    other = Discounts(0.3, 0.6, 0.8)
    env.set_discounts(other)
    assert env.discounts == other and env.product_discounts == product.discounts
    reward, discount = env.reward_discount(states, actions)
    expected = product.with_discounts(other).reward_discount(states.numpy(), actions.numpy())
    np.testing.assert_array_equal(reward.numpy(), expected[0])
    np.testing.assert_array_equal(discount.numpy(), expected[1])
    started = env.reset().clone()
    step = env.step(torch.zeros(8, dtype=torch.int64))
    np.testing.assert_array_equal(step.reward.numpy(), expected[0][started.numpy()])
    np.testing.assert_array_equal(step.discount.numpy(), expected[1][started.numpy()])
    env.set_discounts(product.discounts)
    assert all(torch.equal(a, b) for a, b in zip(env.reward_discount(states, actions), before))


def test_the_schedule_grows_horizons_back_in_stages_and_ends_at_the_product_discounts():
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 1)
    assert learning_discounts(env, 1.0, 0.0) == product.discounts  # no curriculum
    assert learning_discounts(env, 1.5, 0.0) == product.discounts.shortened(1.5)
    for fraction in (1.0, 1.7):
        assert learning_discounts(env, 1.5, fraction) == product.discounts  # exactly
    fractions = np.linspace(0, 1, 1001)
    gamma_b = [learning_discounts(env, 1.5, f).gamma_b for f in fractions]
    assert (np.diff(gamma_b) >= 0).all()  # horizons only grow
    assert len(set(gamma_b)) == HORIZON_STAGES + 1  # piecewise constant: one value per stage
    config = DiscountCurriculum(horizon_shortening=1.5, horizon_fraction=0.5)
    assert follow_curriculum(env, config, 0, 100) == pytest.approx(1.5)
    assert env.discounts == product.discounts.shortened(1.5)
    assert follow_curriculum(env, config, 50, 100) == 1.0 and env.discounts == product.discounts


def test_an_impossible_shortening_is_refused_before_any_solving(tmp_path):
    # robust learns with gamma_c = 0.9: a 20-fold shortening would make it -1
    cfg = compose(["+exp=robust", "agent.horizon_shortening=20"])
    with pytest.raises(ConfigError, match=r"agent\.horizon_shortening=20: .*gamma_c"):
        build_run(cfg, tmp_path)
    assert build_setup(cfg).discounts.gamma_c == 0.9


def deep_learner_and_env(product, config):
    """A fresh deep learner (one-hot encoding, seed 0) and its 64-play env, reset."""
    env = BatchedProductEnv(product, 64, max_steps=20, seed=0)
    features = product_features(env, one_hot_game_features(product.game.num_states))
    learner = DeepLearner(env, config, features, seed=0)
    env.reset()
    return learner, env


@pytest.mark.slow  # 9-17 s; CI runs it (.ci/run)
def test_a_learner_on_a_curriculum_learns_the_product_values():
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    config = DeepConfig(total_steps=64 * 1000, num_envs=64, n_step=1, relabel=False,
                        hidden=32, buffer_size=20000, batch_size=256, learning_starts=1000,
                        learning_rate=3e-3, gradient_steps=8, epsilon_start=0.5,
                        epsilon_end=0.3, horizon_shortening=1.9, horizon_fraction=0.5)

    seen = []
    learner, env = deep_learner_and_env(product, config)
    train_deep(env, config, learner, lambda _, stats: seen.append(stats["horizon_shortening"]),
               log_every=100)
    # logged at iteration 100, whose discounts were set from the 99 · 64 env steps before it
    assert seen[0] == 1.9 ** (1 - int(99 * 64 / 32000 * HORIZON_STAGES) / HORIZON_STAGES)
    assert seen[-1] == 1.0
    assert env.discounts == product.discounts  # the last half learns the product's discounts
    exact = solve_discounted(product)
    states = torch.arange(product.num_states)
    learned = learner.q_values(states).numpy()
    best = exact.q_values == exact.values[:, None]
    assert np.abs(learned - exact.q_values)[best & product.action_mask].max() < 0.05
    assert certified_probability(product, learner.strategy(env))[product.start] == \
        pytest.approx(0.6)


def test_a_learner_stopped_in_the_curriculum_resumes_bit_for_bit():
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    config = DeepConfig(total_steps=64 * 100, num_envs=64, n_step=2, hidden=8,
                        buffer_size=5000, batch_size=64, learning_starts=500, gradient_steps=2,
                        horizon_shortening=1.9, horizon_fraction=0.8)

    learner, env = deep_learner_and_env(product, config)
    train_deep(env, config, learner)
    stopped, env = deep_learner_and_env(product, config)
    train_deep(env, config, stopped, stop=lambda: stopped.env_steps >= 64 * 2 * 30)
    state = {"learner": stopped.state_dict(), "env": env.state.clone(),
             "elapsed": env.elapsed.clone(), "generator": env.generator.get_state()}
    resumed, env = deep_learner_and_env(product, config)
    assert env.discounts == product.discounts  # a fresh env: the curriculum puts them back
    resumed.load_state_dict(state["learner"])
    env.state, env.elapsed = state["env"], state["elapsed"]
    env.generator.set_state(state["generator"])
    train_deep(env, config, resumed)
    assert all(torch.equal(a, b) for a, b in zip(resumed.network.state_dict().values(),
                                                  learner.network.state_dict().values()))


def test_tabular_on_a_curriculum_learns_the_product_values():
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 64, max_steps=20, seed=0)
    config = TabularConfig(total_steps=64 * 4000, num_envs=64, alpha_start=0.5, alpha_end=0.0,
                           epsilon_start=0.5, epsilon_end=0.5, horizon_shortening=1.9,
                           horizon_fraction=0.5)
    seen = []
    learner = TabularLearner.fresh(env, config)
    env.reset()
    train_tabular(env, config, learner, lambda _, stats: seen.append(stats["horizon_shortening"]))
    assert seen[0] > 1.8 and seen[-1] == 1.0 and env.discounts == product.discounts
    exact = solve_discounted(product)
    learned = np.where(product.action_mask, learner.q.numpy(), np.nan)
    assert np.nanmax(np.abs(learned - exact.q_values)) < 0.02
    assert certified_probability(product, learner.strategy(env))[product.start] == \
        pytest.approx(0.6)
