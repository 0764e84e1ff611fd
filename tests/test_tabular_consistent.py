"""Tabular minimax-Q with self-loop-consistent targets (``agent.consistent``): it learns the
consistent operator's fixed point, keeps a stall the environment can hold at ~0 so the greedy
strategy stops flipping while α stays above 0, and carries its last step across a resume."""

import numpy as np
import pytest
import torch
from fixed_points import consistent_fixed_point

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.exact import certified_probability, q_values, solve_discounted
from deepcsrl.games import CONTROLLER, ENVIRONMENT, game_from_transitions
from deepcsrl.learn import TabularConfig, TabularLearner, train_tabular
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product

STALL, GO = 0, 1


def stall_or_gamble():
    """s0 (controller): STALL goes to s1, where the environment may send the play back to s0 (and
    does: it minimises) or on to the b-loop s3; GO goes to s2, which reaches the b-loop with
    probability 0.6 and a dead end otherwise. The optimum is GO (0.6); stalling forever is 0."""
    C, E = CONTROLLER, ENVIRONMENT
    return game_from_transitions(
        ["b"], [C, E, E, C, C],
        {(0, STALL): {1: 1.0}, (0, GO): {2: 1.0},
         (1, 0): {0: 1.0}, (1, 1): {3: 1.0},
         (2, 0): {3: 0.6, 4: 0.4},
         (3, 0): {3: 1.0}, (4, 0): {4: 1.0}},
        [[], [], [], ["b"], []])


def test_learns_the_consistent_operators_fixed_point_where_a_stall_is_worth_nothing():
    product = build_product(stall_or_gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 64, max_steps=20, seed=0)
    config = TabularConfig(total_steps=64 * 4000, num_envs=64, alpha_start=0.5, alpha_end=0.0,
                           epsilon_start=0.5, epsilon_end=0.5, consistent=True)
    learner = train_tabular(env, config)
    expected = consistent_fixed_point(product)
    learned = np.where(product.action_mask, learner.q.numpy(), np.nan)
    assert np.nanmax(np.abs(learned - expected)) < 0.02
    start = product.start
    standard = q_values(product, solve_discounted(product).values)
    assert standard[start, STALL] > 0.8 * standard[start, GO]  # γ² of the value
    assert expected[start, STALL] == pytest.approx(0.0, abs=1e-12)  # the loop earns nothing
    assert learner.q[start, STALL].item() < 0.02
    assert certified_probability(product, learner.strategy(env))[start] == pytest.approx(0.6)


def greedy_along_the_run(consistent: bool) -> tuple[list[int], float, np.ndarray]:
    """The greedy action at the start every 10 iterations of the second half of a run whose α
    stays 0.1 (STALL certifies 0, GO 0.6), the final strategy's certified probability and the
    final Q-values at the start ``[A*]``."""
    product = build_product(stall_or_gamble(), translate("GF b"),
                            Discounts(0.99, 0.999, 0.99999))
    env = BatchedProductEnv(product, 64, max_steps=50, seed=1)
    config = TabularConfig(total_steps=64 * 6000, num_envs=64, alpha_start=0.1, alpha_end=0.1,
                           epsilon_start=0.3, epsilon_end=0.3, consistent=consistent)
    played = []

    def look(learner, _stats):
        if learner.env_steps > config.total_steps // 2:
            played.append(int(learner.strategy(env)[product.start]))

    learner = train_tabular(env, config, on_iteration=look, log_every=10)
    final = certified_probability(product, learner.strategy(env))[product.start]
    return played, float(final), learner.q[product.start].numpy()


@pytest.mark.slow  # 11 s on idle cores (two learning runs); CI runs it (.ci/run)
def test_the_greedy_strategy_holds_the_optimum_while_alpha_stays_up():
    # at these discounts the standard operator's stall is worse than GO by (1 − γ²) · V ≈ 10⁻⁵,
    # far inside the noise of a step size of 0.1, so its greedy strategy keeps flipping
    product = build_product(stall_or_gamble(), translate("GF b"),
                            Discounts(0.99, 0.999, 0.99999))
    standard = q_values(product, solve_discounted(product).values)
    start = product.start
    assert 0 < standard[start, GO] - standard[start, STALL] < 2e-5
    played, final, q = greedy_along_the_run(consistent=True)
    assert len(played) >= 250
    assert set(played) == {GO}
    assert final == pytest.approx(0.6)
    played, _, _ = greedy_along_the_run(consistent=False)
    assert STALL in played  # the standard operator's near-tie: a stall played forever, 0


def run(product, config, until, learner=None, env_state=None):
    """Learn on ``config``'s schedule until ``until`` env steps; the plays' state at the end."""
    env = BatchedProductEnv(product, config.num_envs, max_steps=30, seed=2)
    if env_state is not None:
        env.reset()
        env.state, env.elapsed = env_state["state"].clone(), env_state["elapsed"].clone()
        env.generator.set_state(env_state["generator"])
    learner = train_tabular(env, config, learner, log_every=1,
                            on_iteration=lambda learner, _stats: learner.env_steps < until)
    return learner, {"state": env.state.clone(), "elapsed": env.elapsed.clone(),
                     "generator": env.generator.get_state()}


def test_a_resumed_run_carries_the_step_still_waiting_for_its_answer():
    product = build_product(stall_or_gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    config = TabularConfig(total_steps=16 * 400, num_envs=16, alpha_start=0.5, alpha_end=0.1,
                           epsilon_start=0.5, epsilon_end=0.2, consistent=True)
    straight, _ = run(product, config, 16 * 400)
    first, env_state = run(product, config, 16 * 200)
    assert first.env_steps == 16 * 200
    assert first.pending is not None and first.pending["state"].shape == (16,)
    resumed = TabularLearner(torch.zeros_like(first.q), config=config)
    resumed.load_state_dict(first.state_dict())
    assert torch.equal(resumed.pending["state"], first.pending["state"])
    resumed, _ = run(product, config, 16 * 400, resumed, env_state)
    assert torch.equal(resumed.q, straight.q)
    dropped = TabularLearner(torch.zeros_like(first.q), config=config)
    dropped.load_state_dict({**first.state_dict(), "pending": None})
    dropped, _ = run(product, config, 16 * 400, dropped, env_state)
    assert not torch.equal(dropped.q, straight.q)  # the carried step matters


def test_consistent_targets_need_one_step_targets_without_relabeling():
    with pytest.raises(ValueError, match="consistent=true needs one-step"):
        TabularConfig(consistent=True, lam=0.5)
    with pytest.raises(ValueError, match="relabel=false"):
        TabularConfig(consistent=True, relabel=True)
