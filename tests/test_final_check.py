"""The final strategy checked by simulation (``deepcsrl.learn.final_check``): accepting shares
of simulated plays agree with the exact certification on a game where a near-tied stall loses,
the greedy strategy is kept where it plays as its values say, a mixed one replaces it only where
it plays clearly better, and the train command records the check and certifies what it chose."""

import json

import numpy as np
import pytest
import torch
from test_train_command import TINY as TEN_SECONDS

from deepcsrl import training
from deepcsrl.configs import compose
from deepcsrl.envs import BatchedProductEnv
from deepcsrl.exact import certified_probability
from deepcsrl.games import CONTROLLER, ENVIRONMENT, game_from_transitions
from deepcsrl.learn.final_check import FinalCheck, accepting_shares, check_final_strategy
from deepcsrl.learn.rollout import greedy_strategy, tolerance_strategy
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product

STAY, GO = 0, 1
TINY = [*TEN_SECONDS, "agent.total_steps=60000"]  # one evaluation at 51,200 steps, the final


def stall_game():
    """The controller at ``home`` (start) may ``stay`` (a self-loop) or ``go`` to ``goal``
    (label p), from which the environment sends it home: under ``GF p`` staying forever
    satisfies nothing, going every time satisfies it surely."""
    home, goal = 0, 1
    transitions = {(home, STAY): {home: 1.0}, (home, GO): {goal: 1.0}, (goal, 0): {home: 1.0}}
    game = game_from_transitions(["p"], [CONTROLLER, ENVIRONMENT], transitions, [[], ["p"]],
                                 start=home)
    return build_product(game, translate("GF p"), Discounts(0.9, 0.99, 0.9999))


class FixedQ:
    """A learner whose Q-values are a fixed table ``q [P, A*]`` (unavailable actions ignored)."""

    def __init__(self, q: np.ndarray) -> None:
        self.q = torch.as_tensor(q, dtype=torch.float64)

    def q_values(self, states: torch.Tensor) -> torch.Tensor:
        return self.q.index_select(0, states)

    def strategy(self, env, tolerance: float = 0.0):
        if tolerance > 0:
            return tolerance_strategy(self.q_values, env, tolerance)
        return greedy_strategy(self.q_values, env)


def learner_preferring(product, stay: float, go: float) -> FixedQ:
    """Q = ``stay`` / ``go`` for the two actions at home, 0.9 elsewhere."""
    q = np.full(product.action_mask.shape, 0.9)
    home = product.start
    q[home, STAY], q[home, GO] = stay, go
    return FixedQ(q)


def test_simulated_shares_agree_with_the_certified_probabilities():
    product = stall_game()
    P, A = product.action_mask.shape
    stay = np.zeros((P, A))
    stay[:, 0] = 1.0  # every state's first action: home stays, the goal goes home
    go = stay.copy()
    go[product.start] = np.eye(A)[GO]
    mixed = stay.copy()
    mixed[product.start, [STAY, GO]] = 0.5
    strategies = np.stack([stay, go, mixed])
    shares = accepting_shares(product, torch.tensor(strategies), plays=256, burn_in=50,
                              window=50)
    certified = [certified_probability(product, s)[product.start] for s in strategies]
    assert certified == pytest.approx([0.0, 1.0, 1.0])
    assert shares == pytest.approx([0.0, 1.0, 1.0])  # 2^-50: no mixed play waits 50 steps


def test_a_play_satisfying_another_copys_pair_accepts_though_it_earns_no_reward():
    """Two pairs, ``(GF a & GF b) | (GF c & FG !a)``: from home the controller goes to a, b or
    c, and the environment sends it back. Going to c every time satisfies the second pair; in
    the start's copy (the first pair's) it earns no reward, yet it satisfies the formula."""
    to_a, to_b, to_c = 0, 1, 2
    transitions = {(0, to_a): {1: 1.0}, (0, to_b): {2: 1.0}, (0, to_c): {3: 1.0},
                   (1, 0): {0: 1.0}, (2, 0): {0: 1.0}, (3, 0): {0: 1.0}}
    game = game_from_transitions(["a", "b", "c"], [CONTROLLER, *[ENVIRONMENT] * 3], transitions,
                                 [[], ["a"], ["b"], ["c"]], start=0)
    product = build_product(game, translate("(GF a & GF b) | (GF c & FG !a)"),
                            Discounts(0.9, 0.99, 0.9999))
    assert product.fin.shape[1] == 2
    P, A = product.action_mask.shape
    strategies = np.zeros((2, P, A))
    strategies[:, :, 0] = 1.0  # environment states and dummies: their only action
    home = (product.game_state == 0) & ~product.is_dummy
    strategies[0, home] = np.eye(A)[to_c]  # never switching copies
    strategies[1, home] = np.eye(A)[to_a]  # GF a alone satisfies neither pair
    certified = [certified_probability(product, s)[product.start] for s in strategies]
    assert certified == pytest.approx([1.0, 0.0])
    visited = np.flatnonzero((product.copy == product.copy[product.start]) & ~product.is_dummy)
    assert not product.in_b[visited[product.game_state[visited] == 3]].any()  # c earns nothing
    shares = accepting_shares(product, torch.tensor(strategies), plays=64, burn_in=20, window=20)
    assert shares == pytest.approx([1.0, 0.0])


def test_a_greedy_stall_its_values_contradict_is_replaced_by_the_mixed_strategy():
    product = stall_game()
    env = BatchedProductEnv(product, 8)
    learner = learner_preferring(product, stay=0.9002, go=0.9)  # a near-tie the wrong way
    check = check_final_strategy(learner, env, product, [0.001, 0.01], plays=256,
                                 burn_in=50, window=50)
    assert not check.greedy_consistent
    assert check.accepting == {0.0: 0.0, 0.001: 1.0, 0.01: 1.0}
    assert check.tolerance == 0.001  # the smallest that plays as well as the best
    assert check.summary().startswith("the greedy strategy accepted 0.000 of 256 simulated plays")
    assert "tolerance 0.01 1.000; the run ends with tolerance 0.001 (" in check.summary()
    assert certified_probability(product, learner.strategy(env))[product.start] == 0.0
    chosen = learner.strategy(env, check.tolerance)
    assert certified_probability(product, chosen)[product.start] == pytest.approx(1.0)


def test_a_greedy_strategy_that_plays_as_its_values_say_is_kept_unsimulated_mixed():
    product = stall_game()
    env = BatchedProductEnv(product, 8)
    check = check_final_strategy(learner_preferring(product, stay=0.9, go=0.9002), env, product,
                                 [0.001, 0.01], plays=256, burn_in=50, window=50)
    assert check.greedy_consistent and check.tolerance == 0.0
    assert check.accepting == {0.0: 1.0}


@pytest.mark.parametrize(("stay", "value"), [(0.9, 0.9), (0.001, 0.001)])
def test_no_switch_without_a_clearly_better_candidate(stay, value):
    """A wide gap (no tolerance mixes ``go`` in), or a value at the start too small for a zero
    share to contradict it: the greedy stall stays."""
    product = stall_game()
    env = BatchedProductEnv(product, 8)
    go = 0.5 if stay == 0.9 else 0.0
    learner = learner_preferring(product, stay=stay, go=go)
    learner.q[torch.arange(len(learner.q)) != product.start] = value  # the rest as home
    check = check_final_strategy(learner, env, product, [0.001, 0.01], plays=256, burn_in=50,
                                 window=50)
    assert check.tolerance == 0.0
    assert check.accepting[0.0] == 0.0
    assert check.greedy_consistent == (stay != 0.9)


def test_no_switch_to_a_candidate_that_also_plays_far_below_the_values():
    """From home, ``go`` reaches a p-loop w.p. 0.05 and a trap otherwise, ``stay`` loops: the
    mixed strategy accepts ~0.05, clearly more than the greedy stall's 0, but far below the
    value 0.9 the learner claims, so the greedy strategy stays."""
    home, good, trap = 0, 1, 2
    transitions = {(home, STAY): {home: 1.0}, (home, GO): {good: 0.05, trap: 0.95},
                   (good, 0): {good: 1.0}, (trap, 0): {trap: 1.0}}
    game = game_from_transitions(["p"], [CONTROLLER, ENVIRONMENT, ENVIRONMENT], transitions,
                                 [[], ["p"], []], start=home)
    product = build_product(game, translate("GF p"), Discounts(0.9, 0.99, 0.9999))
    env = BatchedProductEnv(product, 8)
    learner = learner_preferring(product, stay=0.9, go=0.8999)
    check = check_final_strategy(learner, env, product, [0.01], plays=1024, burn_in=50,
                                 window=50)
    assert not check.greedy_consistent and check.accepting[0.0] == 0.0
    assert 0.02 < check.accepting[0.01] < 0.1  # clearly better than 0, far below 0.45
    assert check.tolerance == 0.0


def test_the_train_command_records_the_check_and_ends_with_the_chosen_strategy(tmp_path,
                                                                              monkeypatch):
    chosen = {}

    def switching(cfg, learner, env, product, episode_length):
        check = FinalCheck(0.5, cfg.train.final_check_plays, episode_length, episode_length,
                           {0.0: 0.0, 0.05: 0.9}, greedy_consistent=False, tolerance=0.05)
        chosen["mixed"] = learner.strategy(env, 0.05)
        chosen["tolerances"] = list(cfg.train.final_check_tolerances)
        return check

    monkeypatch.setattr(training, "configured_final_check", switching)
    result = training.train(compose([*TINY, "train.final_check=true", "train.final_check_plays=64",
                                     "train.final_check_tolerances=[0.05]"]), tmp_path)
    saved = json.loads((tmp_path / "train_result.json").read_text())
    assert chosen["tolerances"] == [0.05]
    assert result["strategy"]["tolerance"] == saved["strategy"]["tolerance"] == 0.05
    check = saved["strategy"]["final_check"]
    assert check["plays"] == 64 and check["tolerance"] == 0.05
    assert check["accepting"] == {"0.0": 0.0, "0.05": 0.9}
    last = saved["history"][-1]
    assert last["tolerance"] == 0.05 and last["env_steps"] == saved["env_steps"]
    assert saved["history"][-2]["tolerance"] == 0.0  # the greedy one until the end
    assert saved["start"]["certified_probability"] == last["certified_probability"]


def test_off_or_with_a_tolerance_the_check_does_not_run(tmp_path, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("the final check ran")

    monkeypatch.setattr(training, "configured_final_check", refuse)
    result = training.train(compose([*TINY, "train.final_check=false"]), tmp_path / "off")
    assert result["strategy"]["final_check"] is None
    result = training.train(compose([*TINY, "train.final_check=true", "train.tolerance=0.01"]),
                            tmp_path / "mixed")
    assert result["strategy"]["final_check"] is None and result["strategy"]["tolerance"] == 0.01
