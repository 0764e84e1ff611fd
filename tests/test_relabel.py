"""Counterfactual relabeling: every relabeled transition is a real transition of the product."""

import numpy as np
import pytest
import torch

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.games import load_map, robust_game
from deepcsrl.learn.relabel import Relabeler
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product

TWO_PAIRS = "(GF b & FG d) | (GF c & FG e)"  # 1 DRA state, 2 pairs: copies and ε-switches
FOUR_STATES = "GF b & GF c & (FG d | FG e)"  # 4 DRA states, 1 pair


def robust_product(formula=TWO_PAIRS):
    grid = robust_game(load_map("robust"))
    return build_product(grid.game, translate(formula), Discounts(0.99, 0.9999, 0.999999))


def random_steps(env, steps=5):
    """(state, action, next_state) of random play, ``[steps * N]`` each."""
    env.reset()
    out = []
    for _ in range(steps):
        state = env.state
        mask = env.action_mask[state].double()
        action = torch.multinomial(mask, 1, generator=env.generator)[:, 0]
        out.append((state, action, env.step(action).next_state))
    return [torch.cat(x) for x in zip(*out)]


@pytest.mark.parametrize("formula", [TWO_PAIRS, FOUR_STATES])
def test_relabeled_transitions_have_positive_probability_and_cover_every_dra_state_and_copy(
        formula):
    product = robust_product(formula)
    env = BatchedProductEnv(product, 2048, seed=0)
    state, action, next_state = random_steps(env)
    relabeled = Relabeler(env).expand(state, action, next_state)
    Q, k = product.automaton.num_states, product.num_pairs
    assert relabeled.state.shape == (len(state), 1 + Q * k)
    # column 0 is the original transition
    assert torch.equal(relabeled.state[:, 0], state) and torch.equal(relabeled.next_state[:, 0],
                                                                    next_state)
    s, a, n = (x[relabeled.valid].numpy() for x in (relabeled.state, relabeled.action,
                                                     relabeled.next_state))
    possible = ((product.successors[s, a] == n[:, None]) & (product.probabilities[s, a] > 0))
    assert possible.any(axis=1).all()
    # the same game step from other DRA states / copies: same game states, same action
    assert (product.game_state[s] == np.repeat(product.game_state[state.numpy()],
                                               relabeled.valid.sum(1).numpy())).all()
    game_step = ~product.is_dummy[state.numpy()] & (action.numpy() < product.num_game_actions)
    siblings = relabeled.valid[:, 1:].sum(1).numpy()
    assert (siblings[~game_step] == 0).all()  # ε-switches and ε' are not relabeled
    kept = (product.encode(product.game_state[state.numpy()][:, None, None],
                           np.arange(Q)[None, :, None], np.arange(k)[None, None, :]) >= 0)
    assert (siblings[game_step] == kept.reshape(len(state), -1)[game_step].sum(1) - 1).all()
    assert siblings.max() >= 1


def test_no_sibling_repeats_its_original():
    product = robust_product()
    env = BatchedProductEnv(product, 512, seed=1)
    state, action, next_state = random_steps(env, steps=2)
    relabeled = Relabeler(env).expand(state, action, next_state)
    repeat = relabeled.valid[:, 1:] & (relabeled.state[:, 1:] == state[:, None])
    assert not repeat.any()
