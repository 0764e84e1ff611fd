"""Small random games and strategies, shared by the tests of the exact module."""

import numpy as np

from deepcsrl.games import CONTROLLER, game_from_transitions


def random_game(rng, aps=("p", "q")):
    """A small random game whose last three states are absorbing with labels {p}, {q}, {}, so
    that probabilities strictly between 0 and 1 are common."""
    n = int(rng.integers(5, 9))
    transitions = {}
    for s in range(n - 3):
        for a in range(int(rng.integers(1, 4))):
            targets = rng.choice(n, size=int(rng.integers(2, 4)), replace=False)
            weights = rng.integers(1, 4, size=len(targets)).astype(float)
            transitions[(s, a)] = dict(zip(targets.tolist(), (weights / weights.sum()).tolist()))
    for s in range(n - 3, n):
        transitions[(s, 0)] = {s: 1.0}
    labels = [[ap for ap in aps if rng.random() < 0.5] for _ in range(n - 3)] + [["p"], ["q"], []]
    owner = (rng.random(n) < 0.4).astype(int).tolist()
    return game_from_transitions(aps, owner, transitions, labels)


def random_strategy(rng, product, switch_probability=0.3):
    strategy = np.zeros(product.num_states, dtype=np.int64)
    for p in range(product.num_states):
        allowed = np.flatnonzero(product.action_mask[p])
        game_actions = allowed[allowed < product.num_game_actions]
        if product.owner[p] == CONTROLLER and len(allowed) > len(game_actions) \
                and rng.random() < switch_probability:
            strategy[p] = rng.choice(allowed[allowed >= product.num_game_actions])
        else:
            strategy[p] = rng.choice(game_actions if len(game_actions) else allowed)
    return strategy


def random_mdp(rng, n=10, actions=3, successors=3, zero_share=0.3):
    """A random MDP (``deepcsrl.exact.mdp.MDP``) with some probabilities 0, so that closed loops
    and end components are common; at least one available action per state."""
    from deepcsrl.exact.mdp import MDP

    succ = rng.integers(0, n, size=(n, actions, successors))
    prob = rng.dirichlet(np.ones(successors), size=(n, actions))
    prob = np.where(rng.random(prob.shape) < zero_share, 0.0, prob)
    prob[..., 0] += 1.0 - prob.sum(axis=2)
    mask = rng.random((n, actions)) < 0.8
    mask[np.arange(n), rng.integers(0, actions, n)] = True
    return MDP(succ, np.where(mask[:, :, None], prob, 0.0), mask)
