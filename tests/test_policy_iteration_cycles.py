"""Policy iteration for maximal reachability that round-off sends round in a cycle ends at once:
a strict improvement never comes back to a strategy, so a strategy met again means the gains
were round-off; the iteration then switches only on gains above the coarse tolerance (and its
values still have to pass the upper-bound proof), and where it cycles even so it raises at once
(``max_reachability_values``' ``auto`` then asks the other backend) instead of after
``max_iterations`` evaluations."""

import numpy as np
import pytest

from deepcsrl.errors import SolverError
from deepcsrl.exact import mdp as exact_mdp
from deepcsrl.exact.mdp import COARSE_TOLERANCE, MDP, max_reachability

TARGET, SINK = 3, 4


def two_equal_routes() -> tuple[MDP, np.ndarray]:
    """State 0 chooses route a (to state 1) or route b (to state 2); each route then reaches the
    target (3) or a sink (4) w.p. 1/2. Both actions are worth exactly 1/2."""
    successors = np.zeros((5, 2, 2), dtype=np.int64)
    probabilities = np.zeros((5, 2, 2))
    successors[0, 0, 0], successors[0, 1, 0] = 1, 2
    probabilities[0, :, 0] = 1.0
    for route in (1, 2):
        successors[route, 0] = [TARGET, SINK]
        probabilities[route, 0] = [0.5, 0.5]
    for absorbing in (TARGET, SINK):
        successors[absorbing, 0, 0], probabilities[absorbing, 0, 0] = absorbing, 1.0
    target = np.zeros(5, dtype=bool)
    target[TARGET] = True
    return MDP(successors, probabilities, probabilities.sum(axis=2) > 0), target


def with_round_off(monkeypatch, error: float) -> list[int]:
    """Make every evaluation come out ``error`` too low on the route the strategy takes (what
    round-off of a large sparse solve can do), so the other route always looks better by
    ``error``. Returns the list the evaluated strategies' choices at state 0 are appended to."""
    exact = exact_mdp.evaluate_reachability
    chosen: list[int] = []

    def evaluate(mdp, strategy, target, zero, guess=None, accurate=False):
        values = exact(mdp, strategy, target, zero, guess=guess, accurate=accurate).copy()
        route = 1 + int(strategy[0])
        values[route] -= error
        values[0] = values[route]
        chosen.append(int(strategy[0]))
        return values

    monkeypatch.setattr(exact_mdp, "evaluate_reachability", evaluate)
    return chosen


def test_a_cycle_on_round_off_ends_at_proven_values(monkeypatch, caplog):
    mdp, target = two_equal_routes()
    chosen = with_round_off(monkeypatch, error=1e-11)  # above the strict tolerance 1e-12
    with caplog.at_level("WARNING"):
        values, strategy = max_reachability(mdp, target)
    # a, b, a: the strategy met again; with gains above 1e-9 only, no more switches
    assert chosen == [chosen[0], 1 - chosen[0], chosen[0]]
    assert "came back to a strategy" in caplog.text
    assert values[0] == pytest.approx(0.5, abs=1e-9) and values[0] <= 0.5
    assert strategy[0] == chosen[-1]


def test_a_cycle_on_gains_above_the_coarse_tolerance_raises_at_once(monkeypatch):
    mdp, target = two_equal_routes()
    chosen = with_round_off(monkeypatch, error=10 * COARSE_TOLERANCE)
    with pytest.raises(SolverError, match="cycles through strategies even on gains above 1e-09"):
        max_reachability(mdp, target)
    assert len(chosen) <= 4  # not max_iterations (1,000) evaluations


def test_without_round_off_the_equal_routes_need_one_evaluation(monkeypatch):
    mdp, target = two_equal_routes()
    chosen = with_round_off(monkeypatch, error=0.0)
    values, _ = max_reachability(mdp, target)
    assert len(chosen) == 1 and values[0] == 0.5
