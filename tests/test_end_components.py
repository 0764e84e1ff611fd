"""Maximal end components: the incremental decomposition against the textbook fixpoint."""

import numpy as np
from random_games import random_mdp
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from deepcsrl.exact.mdp import end_components


def textbook_end_components(mdp, allowed):
    """de Alfaro's fixpoint, every round on the whole graph: strongly connected components of
    the actions that stay inside their component, until nothing changes. Returns the partition
    (a set of frozensets of states) and the staying actions."""
    n, A, K = mdp.successors.shape

    def staying(actions, label):
        same = (label[mdp.successors] == label[:, None, None]) | (mdp.probabilities <= 0)
        return actions & same.all(axis=2) & (label >= 0)[:, None]

    actions = staying(mdp.mask & allowed[:, None], np.where(allowed, 0, -1))
    while True:
        edges = [(s, mdp.successors[s, a, k]) for s in range(n) for a in range(A)
                 for k in range(K) if actions[s, a] and mdp.probabilities[s, a, k] > 0]
        rows, cols = zip(*edges) if edges else ((), ())
        graph = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
        _, scc = connected_components(graph, directed=True, connection="strong")
        label = np.where(actions.any(axis=1), scc, -1)
        kept = staying(actions, label)
        if np.array_equal(kept, actions):
            return _partition(label), kept
        actions = kept


def _partition(label):
    return {frozenset(np.flatnonzero(label == c).tolist()) for c in np.unique(label[label >= 0])}


def test_the_incremental_decomposition_finds_the_textbook_components_on_random_mdps():
    rng = np.random.default_rng(11)
    components = larger = 0
    for _ in range(300):
        n = int(rng.integers(3, 25))
        mdp = random_mdp(rng, n=n, zero_share=float(rng.uniform(0.2, 0.6)))
        allowed = rng.random(n) < rng.uniform(0.5, 1.0)
        label, actions = end_components(mdp, allowed)
        expected, expected_actions = textbook_end_components(mdp, allowed)
        assert _partition(label) == expected
        assert (label[~allowed] == -1).all()
        np.testing.assert_array_equal(actions, expected_actions)
        components += len(expected)
        larger += sum(len(c) > 1 for c in expected)
    assert components > 150 and larger > 50  # end components are common, larger ones too


def test_a_starting_action_set_is_respected_and_not_modified():
    """A state whose only loop needs an action left out of ``actions`` is in no component."""
    rng = np.random.default_rng(3)
    mdp = random_mdp(rng, n=12)
    start = mdp.mask.copy()
    start[0] = False
    start[0, np.flatnonzero(mdp.mask[0])[0]] = True
    given = start.copy()
    label, actions = end_components(mdp, np.ones(12, dtype=bool), given)
    np.testing.assert_array_equal(given, start)
    assert not (actions & ~start).any()
    expected, _ = textbook_end_components(
        type(mdp)(mdp.successors, np.where(start[:, :, None], mdp.probabilities, 0.0), start),
        np.ones(12, dtype=bool))
    assert _partition(label) == expected
