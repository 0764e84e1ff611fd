"""Acting ahead (the next rollout starts before the gradient steps) and the process actor that
plays it on another core: the same weights and environment bit for bit as acting ahead in this
process, across a resume too; a learner that still certifies; refused and failing setups."""

import pytest
import torch
from test_tabular_minimax_q import gamble

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.exact import certified_probability
from deepcsrl.learn.actor import ProcessActor, use_process_actor
from deepcsrl.learn.deep import DeepConfig, DeepLearner, train_deep
from deepcsrl.learn.networks import one_hot_game_features, product_features
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product

ITERATION = 64 * 8  # env steps: 64 plays × 8 steps


def gamble_learner(iterations: int, num_envs: int = 64, n_step: int = 8, **options):
    """The tiny gamble game (optimum 0.6 at the start) with small sizes and εz-greedy, acting
    ahead in this process unless ``actor_process=True``."""
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, num_envs, max_steps=20, seed=0)
    config = DeepConfig(**{**dict(total_steps=num_envs * n_step * iterations,
                                  num_envs=num_envs, n_step=n_step,
                                  hidden=32, buffer_size=20000, batch_size=256,
                                  learning_starts=1000, learning_rate=3e-3, gradient_steps=4,
                                  epsilon_start=0.5, epsilon_end=0.3, act_ahead=True,
                                  actor_process=False, exploration_repeat_mu=2.0), **options})
    learner = DeepLearner(env, config, product_features(env, one_hot_game_features(4)), seed=0)
    env.reset()
    return product, env, config, learner


def outcome(env, learner) -> dict:
    return {"weights": [p.detach().clone() for p in learner.network.parameters()],
            "state": env.state.clone(), "elapsed": env.elapsed.clone(),
            "generator": env.generator.get_state(), "gradient_steps": learner.gradient_steps,
            "env_steps": learner.env_steps}


def assert_same(a: dict, b: dict) -> None:
    assert a["env_steps"] == b["env_steps"] and a["gradient_steps"] == b["gradient_steps"]
    assert all(torch.equal(x, y) for x, y in zip(a["weights"], b["weights"]))
    for key in ("state", "elapsed", "generator"):
        assert torch.equal(a[key], b[key]), key


@pytest.mark.parametrize("num_envs, n_step, iterations", [
    (64, 8, 30),  # 4 product states <= 64 × 8: acting reads a table of every state's Q
    (1, 2, 60),  # 4 > 1 × 2: acting runs the network on each step's states
])
def test_the_process_actor_learns_what_acting_ahead_here_learns_bit_for_bit(num_envs, n_step,
                                                                            iterations):
    sizes = dict(num_envs=num_envs, n_step=n_step, learning_starts=16)
    _, env, config, learner = gamble_learner(iterations, **sizes)
    train_deep(env, config, learner)
    here = outcome(env, learner)
    assert learner.gradient_steps > 0
    _, env, config, learner = gamble_learner(iterations, **sizes, actor_process=True)
    train_deep(env, config, learner)
    assert_same(outcome(env, learner), here)


@pytest.mark.slow  # ~11 s; CI runs it (.ci/run)
def test_the_process_actor_hands_back_the_environment_at_every_callback_and_on_resume():
    _, env, config, learner = gamble_learner(30)
    train_deep(env, config, learner)
    whole = outcome(env, learner)
    # the same run in two parts: the second starts a new actor from the env the first left
    _, env, config, learner = gamble_learner(30, actor_process=True)
    seen = []

    def callback(current, stats):
        seen.append(env.generator.get_state())  # what a checkpoint would read now
        return current.env_steps < ITERATION * 12

    train_deep(env, config, learner, on_iteration=callback, log_every=4)
    assert learner.env_steps == ITERATION * 12 and len(seen) == 3
    _, reference_env, reference_config, reference = gamble_learner(12)
    train_deep(reference_env, reference_config, reference)
    assert torch.equal(seen[-1], reference_env.generator.get_state())
    train_deep(env, config, learner)
    assert_same(outcome(env, learner), whole)


@pytest.mark.slow  # ~10-20 s; CI runs it (.ci/run)
def test_acting_ahead_still_learns_the_tiny_game_to_its_optimum():
    product, env, config, learner = gamble_learner(150, gradient_steps=8)  # untrained: 0
    train_deep(env, config, learner)
    assert certified_probability(product, learner.strategy(env))[product.start] == \
        pytest.approx(0.6)


def test_a_process_actor_needs_acting_ahead_and_the_cpu():
    with pytest.raises(ValueError, match="actor_process=true needs act_ahead=true"):
        DeepConfig(actor_process=True)
    _, env, _, learner = gamble_learner(1)
    env.device = torch.device("meta")  # any device that is not the CPU
    with pytest.raises(ValueError, match="plays in another CPU process"):
        ProcessActor(env, learner.network)


@pytest.mark.parametrize("act_ahead, device, cores, chosen", [
    (True, "cpu", 2, True),  # acting ahead on two cores: the child process plays
    (True, "cpu", 1, False),  # one core: nothing to overlap with
    (False, "cpu", 16, False),  # play-then-learn never overlaps
    (True, "meta", 16, False),  # not the CPU: the child process could not play there
])
def test_by_default_the_machine_decides_where_rollouts_are_played(act_ahead, device, cores,
                                                                  chosen):
    assert DeepConfig().actor_process is None
    assert use_process_actor(None, act_ahead, torch.device(device), cores) is chosen
    assert use_process_actor(True, True, torch.device("cpu"), 1) is True  # asked for: kept
    assert use_process_actor(False, True, torch.device("cpu"), 16) is False


def test_a_dead_actor_process_is_reported_not_waited_for():
    _, env, config, learner = gamble_learner(1)
    actor = ProcessActor(env, learner.network)
    try:
        actor.process.terminate()
        actor.process.join()
        with pytest.raises(RuntimeError, match="the actor process died"):
            actor.start(learner.network, 0.1, 8, 2.0)
            actor.finish()
    finally:
        actor.close()
