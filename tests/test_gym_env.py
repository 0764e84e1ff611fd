"""The Gymnasium view: registration, the env checker, observations, truncation."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from deepcsrl.envs import ENV_ID, ProductGameEnv
from deepcsrl.games import adversary_game, load_map
from deepcsrl.logic import translate
from deepcsrl.product import build_product

PHI2 = "(GF b & GF c & (FG d | FG e)) & G !a"


@pytest.fixture(scope="module")
def product():
    return build_product(adversary_game(load_map("adversary")).game, translate(PHI2))


def test_passes_the_gymnasium_checker(product):
    check_env(ProductGameEnv(product=product), skip_render_check=True)


def test_registered_and_made_from_game_and_formula():
    env = gym.make(ENV_ID, game=adversary_game(load_map("adversary")).game, formula=PHI2,
                   max_steps=5)
    observation, info = env.reset(seed=0)
    game_state, dra_state, copy, turn = observation["state"]
    assert (game_state, copy, turn) == (env.unwrapped.product.game.start, 0, 0)
    assert observation["action_mask"].tolist() == [1, 1, 1, 1]
    for t in range(5):
        observation, reward, terminated, truncated, info = env.step(0)
        assert not terminated and truncated == (t == 4)
        assert 0 < info["discount"] <= 1 and reward >= 0


def test_invalid_actions_are_flagged(product):
    env = ProductGameEnv(product=product)
    env.reset(seed=1)
    _, _, _, _, info = env.step(99)
    assert info["invalid_action"]


def test_random_starts_and_reproducibility(product):
    env = ProductGameEnv(product=product, random_start=True)
    first = [env.reset(seed=3)[1]["product_state"] for _ in range(1)]
    again = [env.reset(seed=3)[1]["product_state"] for _ in range(1)]
    assert first == again
    seen = {env.reset()[1]["product_state"] for _ in range(50)}
    assert len(seen) > 10 and not product.is_dummy[list(seen)].any()
    assert np.all(env.reset(seed=3, options={"random_start": False})[0]["state"][3] == 0)


def test_terminates_where_the_automaton_can_never_accept_again(product):
    env = ProductGameEnv(product=product, terminate_dead=True, max_steps=1_000)
    check_env(env, skip_render_check=True)
    ends = 0
    for episode in range(20):
        env.reset(seed=episode)
        terminated = truncated = False
        while not (terminated or truncated):
            mask = env.action_masks()
            _, _, terminated, truncated, info = env.step(int(np.flatnonzero(mask)[0]))
        assert terminated == bool(product.is_dead[info["product_state"]])
        ends += terminated
    assert ends > 0  # the adversary catches the robot that always plays its first action
