"""The PettingZoo AEC view: the API checker on both case studies, and what each agent sees."""

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
from case_studies import case_study_product  # noqa: E402
from pettingzoo.test import api_test  # noqa: E402

from deepcsrl.envs.pettingzoo_env import ProductGameAEC  # noqa: E402


def aec(case: str, **kwargs) -> ProductGameAEC:
    return ProductGameAEC(case_study_product(case), **kwargs)


@pytest.mark.parametrize("case", ["robust", "adversary"])
def test_pettingzoo_api_test_passes(case):
    api_test(aec(case, max_steps=60), num_cycles=300)


def test_the_owner_moves_and_the_other_agent_sees_no_actions():
    env = aec("adversary", max_steps=40)
    env.reset(seed=1)
    product, rng = env.product, np.random.default_rng(0)
    for agent in env.agent_iter():
        observation, _, _, truncated, _ = env.last()
        if truncated:
            env.step(None)
            continue
        state = env.infos[agent]["product_state"]
        assert agent == ("controller" if product.owner[state] == 0 else "environment")
        np.testing.assert_array_equal(observation["action_mask"], product.action_mask[state])
        other = "environment" if agent == "controller" else "controller"
        assert not env.observe(other)["action_mask"].any()
        env.step(int(rng.choice(np.flatnonzero(observation["action_mask"]))))


def test_rewards_are_zero_sum_and_carry_the_products_reward_and_discount():
    env = aec("robust", max_steps=500)
    env.reset(seed=0)
    product, rng, seen_reward = env.product, np.random.default_rng(0), False
    for _ in range(500):
        agent = env.agent_selection
        if env.truncations[agent]:
            break
        state = env.infos[agent]["product_state"]
        action = int(rng.choice(np.flatnonzero(product.action_mask[state])))
        reward, discount = product.reward_discount(state, action)
        env.step(action)
        assert env.rewards["controller"] == pytest.approx(reward)
        assert env.rewards["environment"] == pytest.approx(-reward)
        assert env.infos["controller"]["discount"] == pytest.approx(discount)
        seen_reward |= reward > 0
    assert seen_reward, "500 random moves on robust should visit a B state"


def test_an_unavailable_action_is_refused_by_name():
    env = aec("robust")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not available to the controller"):
        env.step(env.product.num_actions)  # past the last action of A*


def test_the_same_seed_replays_the_same_play():
    def play(seed):
        env = aec("adversary", max_steps=100)
        env.reset(seed=seed)
        states = []
        for agent in env.agent_iter():
            _, _, _, truncated, _ = env.last()
            if truncated:
                env.step(None)
                continue
            mask = env.observe(agent)["action_mask"]
            env.step(int(np.flatnonzero(mask)[-1]))
            states.append(env.infos[agent]["product_state"])
        return states

    assert play(3) == play(3)
    assert play(3) != play(4)
