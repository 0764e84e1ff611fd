"""The batched torch environment: sampling frequencies, rewards, truncation, seeds, errors."""

import numpy as np
import pytest
import torch

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.games import load_map, robust_game
from deepcsrl.logic import translate
from deepcsrl.product import build_product


@pytest.fixture(scope="module")
def product():
    game = robust_game(load_map("robust")).game
    return build_product(game, translate("(GF b & FG d) | (GF c & FG e)"))  # k = 2


def test_successors_follow_the_probabilities(product):
    # an environment state of the robust game, action Both: 0.8 / 0.1 / 0.1
    p = int(np.flatnonzero((product.owner == 1) & ~product.is_dummy
                           & (product.probabilities[:, 1] > 0).sum(1).astype(bool)
                           & ((product.probabilities[:, 1] > 0).sum(1) == 3))[0])
    n = 200_000
    env = BatchedProductEnv(product, n, seed=1)
    env.reset()
    env.state = torch.full((n,), p)
    step = env.step(torch.ones(n, dtype=torch.int64))
    counts = np.bincount(step.next_state.numpy(), minlength=product.num_states)
    for target, probability in zip(product.successors[p, 1], product.probabilities[p, 1]):
        sigma = np.sqrt(n * probability * (1 - probability))
        assert abs(counts[target] - n * probability) < 5 * sigma + 1


def test_rewards_discounts_and_epsilon_moves(product):
    env = BatchedProductEnv(product, 64, seed=2)
    state = torch.as_tensor(np.flatnonzero(product.in_b & (product.owner == 0))[:1].repeat(64))
    env.reset()
    env.state = state.clone()
    game_action = torch.as_tensor(product.action_mask[state.numpy()].argmax(1))
    step = env.step(game_action)
    assert torch.allclose(step.reward, torch.full((64,), 1 - product.discounts.gamma_b,
                                                  dtype=torch.float64))
    assert torch.all(step.discount == product.discounts.gamma_b)
    env.state = state.clone()
    epsilon = torch.full((64,), product.num_game_actions + 1)
    step = env.step(epsilon)
    assert torch.all(step.reward == 0) and torch.all(step.discount == 1)
    assert torch.all(torch.as_tensor(product.is_dummy)[step.next_state])


def test_truncation_resets_but_keeps_the_true_successor(product):
    env = BatchedProductEnv(product, 8, max_steps=3, random_start=False, seed=3)
    env.reset()
    for _ in range(3):
        mask = env.action_mask[env.state].float()
        before = env.state.clone()
        step = env.step(torch.multinomial(mask, 1, generator=env.generator).squeeze(1))
    assert step.truncated.all() and torch.all(env.elapsed == 0)
    assert torch.all(step.state == product.start)  # continues from a fresh start
    # the reported successor is a real successor of the state before the step
    for b, n in zip(before.tolist(), step.next_state.tolist()):
        assert n in product.successors[b][product.probabilities[b] > 0]
    step = env.step(torch.multinomial(env.action_mask[env.state].float(), 1,
                                      generator=env.generator).squeeze(1))
    assert not step.truncated.any()


def test_same_seed_same_plays(product):
    def run(seed):
        env = BatchedProductEnv(product, 16, seed=seed)
        states = [env.reset().clone()]
        for _ in range(20):
            mask = env.action_mask[env.state].float()
            states.append(env.step(torch.multinomial(mask, 1, generator=env.generator)
                                   .squeeze(1)).state.clone())
        return torch.stack(states)

    assert torch.equal(run(5), run(5)) and not torch.equal(run(5), run(6))


def test_starts_and_bad_actions(product):
    env = BatchedProductEnv(product, 1000, random_start=True, seed=4)
    starts = env.reset().numpy()
    assert not product.is_dummy[starts].any() and len(np.unique(starts)) > 50
    fixed = BatchedProductEnv(product, 10, random_start=False)
    assert (fixed.reset().numpy() == product.start).all()
    dummy = int(np.flatnonzero(product.is_dummy)[0])  # its only action is 0 (ε')
    fixed.state = torch.full((10,), dummy)
    with pytest.raises(ValueError, match=f"action 1 is not available in product state {dummy}"):
        fixed.step(torch.ones(10, dtype=torch.int64))


def test_a_share_of_starts_falls_on_the_focus_states(product):
    real = np.flatnonzero(~product.is_dummy)
    focus = real[[3, 17, 40]]
    n = 20_000
    starts = BatchedProductEnv(product, n, seed=7, focus_starts=focus,
                               focus_share=0.5).reset().numpy()
    focused = np.isin(starts, focus).mean()
    uniform_hits = len(focus) / len(real)  # the uniform half lands on them too, rarely
    assert abs(focused - (0.5 + 0.5 * uniform_hits)) < 0.02
    assert not product.is_dummy[starts].any()
    everything = BatchedProductEnv(product, 500, seed=7, focus_starts=focus, focus_share=1.0)
    assert np.isin(everything.reset().numpy(), focus).all()
    # a share of 0 draws the same plays as no focus at all (old runs stay bit for bit)
    plain = BatchedProductEnv(product, 64, seed=8).reset()
    assert torch.equal(BatchedProductEnv(product, 64, seed=8, focus_starts=focus,
                                         focus_share=0.0).reset(), plain)
    dummy = np.flatnonzero(product.is_dummy)[:1]
    with pytest.raises(ValueError, match="dummy"):
        BatchedProductEnv(product, 4, focus_starts=dummy, focus_share=0.5)
    with pytest.raises(ValueError, match="product states"):
        BatchedProductEnv(product, 4, focus_starts=[product.num_states], focus_share=0.5)
    with pytest.raises(ValueError, match="focus_share"):
        BatchedProductEnv(product, 4, focus_starts=focus, focus_share=1.5)
    with pytest.raises(ValueError, match="needs focus_starts"):
        BatchedProductEnv(product, 4, focus_share=0.5)


def test_round_off_mass_never_falls_on_a_padding_slot():
    """Probabilities summing to 1 - 1e-10 over fewer successors than the padding: a draw just
    below 1 must still land on a real successor."""
    from deepcsrl.games import game_from_transitions

    transitions = {(0, 0): {1: 0.5, 2: 0.5 - 1e-10}, (0, 1): {1: 0.2, 2: 0.3, 3: 0.5},
                   (1, 0): {1: 1.0}, (2, 0): {2: 1.0}, (3, 0): {3: 1.0}}
    game = game_from_transitions(("p",), [0, 0, 0, 0], transitions, [[], ["p"], [], []])
    product = build_product(game, translate("GF p"))
    env = BatchedProductEnv(product, 1, seed=0)
    u = torch.tensor([[1.0 - 1e-12]], dtype=torch.float64)
    for p in range(product.num_states):
        for a in np.flatnonzero(product.action_mask[p]):
            column = int((env._cumulative[p * product.num_actions + a] <= u).sum())
            assert product.probabilities[p, a, column] > 0, (p, a, column)


def _first_available(env):
    return env.action_mask[env.state].to(torch.int64).argmax(1)


@pytest.mark.parametrize("focus_share", [0.0, 0.5])
def test_a_step_with_its_numbers_drawn_ahead_is_the_step_that_draws_them(product, focus_share):
    """``draw(1)[0]`` consumes the generator as a plain step does: from the same seed the same
    plays, restarts and focus starts included, and the same generator state after them."""
    focus = np.flatnonzero(~product.is_dummy)[:3]
    envs = [BatchedProductEnv(product, 32, max_steps=4, seed=7, restart_dead=True,
                              focus_starts=focus, focus_share=focus_share) for _ in range(2)]
    for env in envs:
        env.reset()
    for _ in range(20):  # past several truncations (max_steps=4) and restarts
        plain = envs[0].step(_first_available(envs[0]))
        ahead = envs[1].step(_first_available(envs[1]), draws=envs[1].draw(1)[0])
        for name in ("next_state", "reward", "discount", "truncated", "terminated", "state"):
            assert torch.equal(getattr(plain, name), getattr(ahead, name)), name
    assert torch.equal(envs[0].generator.get_state(), envs[1].generator.get_state())


def test_draws_ahead_hold_fresh_starts_and_uniforms_for_every_step(product):
    env = BatchedProductEnv(product, 16, seed=3)
    draws = env.draw(5)
    assert draws.successor.shape == (5, 16, 1) and draws.successor.dtype == torch.float64
    assert ((draws.successor >= 0) & (draws.successor < 1)).all()
    assert draws.start.shape == (5, 16)
    assert not torch.as_tensor(product.is_dummy)[draws.start].any()  # starts are never dummies
    assert draws[2].start.shape == (16,) and torch.equal(draws[2].successor, draws.successor[2])
    fixed = BatchedProductEnv(product, 4, random_start=False, seed=3).draw(3)
    assert torch.all(fixed.start == product.start)
