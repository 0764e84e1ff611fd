"""Tabular minimax-Q (the paper's Algorithm 1), vectorized over a batch of plays.

Read top to bottom: each iteration, every play takes ``rollout_length`` steps (1 in the paper);
at each step it picks an ε-greedy action for whichever player owns
its state (argmax of Q at controller states, argmin at environment states, among available
actions), the batched environment samples successors, and the entries taken move toward

    target = R(s, a) + Γ(s, a) · (max_a' Q(s', a') if s' is the controller's else min_a' Q(s', a'))

with learning rate α (with ``lam > 0``, a λ-return that runs on through greedy actions replaces
the one-step bootstrap; with ``consistent``, a controller step learns from the pair of it and the
environment's greedy answer, and a pair that returns to its start bootstraps from the action it
took there). Reward and discount are the product's (``1-γ_B`` and ``γ_B`` on B, ``γ_C``
on C, ``γ`` elsewhere; ε-switches 0 and 1). When several plays update the same entry in one
iteration, the entry moves by α times the *mean* of their TD errors (one averaged update, the same
as one play would make with the averaged target), so the effective step size does not depend on
how many plays collide. ε and α fall linearly from their start to their end value over
``total_steps`` environment steps (the paper: 0.5 → 0.05). With ``horizon_shortening`` > 1 the
first ``horizon_fraction`` of the run learns under shortened horizons that grow back to the
product's discounts (:func:`~deepcsrl.learn.rollout.learning_discounts`). With ``average_horizon``
the run's values and strategy are read from an exponential moving average of the table.

The learner never reads transition probabilities: only the environment's samples and the known
automaton-derived reward and discount.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from deepcsrl.envs.batched import BatchedProductEnv
from deepcsrl.games.game import CONTROLLER
from deepcsrl.learn.config import TabularConfig
from deepcsrl.learn.relabel import Relabeler
from deepcsrl.learn.rollout import (
    epsilon_greedy_rollout,
    follow_curriculum,
    greedy_strategy,
    linear_schedule,
    state_values,
    tolerance_strategy,
)


@dataclass
class TabularLearner:
    """The Q-table and the counters of a run (everything a checkpoint needs)."""

    q: torch.Tensor  # [P, A*] float64
    env_steps: int = 0
    config: TabularConfig | None = None  # what learn() runs with
    averaged: torch.Tensor | None = None  # [P, A*] float64: the reported average of q, if any
    pending: dict[str, torch.Tensor] | None = None  # consistent: the last step, fields [N]

    @classmethod
    def fresh(cls, env: BatchedProductEnv, config: TabularConfig) -> TabularLearner:
        q = torch.full((env.num_states, env.num_actions), float(config.q_init),
                       dtype=torch.float64, device=env.device)
        q[env.dead] = 0.0  # the known value of dead states (never learned where plays restart)
        averaged = q.clone() if config.average_horizon > 0 else None
        return cls(q, config=config, averaged=averaged)

    def learn(self, env: BatchedProductEnv, on_iteration=None, log_every: int = 100,
              stop=None) -> None:
        """Run :func:`train_tabular` on this Q-table until ``config.total_steps``."""
        if self.config is None:
            raise ValueError("this TabularLearner has no config: make it with "
                             "TabularLearner.fresh(env, config)")
        train_tabular(env, self.config, self, on_iteration, log_every, stop)

    def q_values(self, states: torch.Tensor) -> torch.Tensor:
        """Q-values ``[len(states), A*]`` (float64) of the reported table: the average, if any."""
        return (self.q if self.averaged is None else self.averaged)[states]

    def strategy(self, env: BatchedProductEnv, tolerance: float = 0.0) -> np.ndarray:
        """The greedy strategy of both players, ``int64 [P]``; with ``tolerance`` > 0 the
        controller's tolerance-mixed strategy ``float64 [P, A*]`` (see
        :func:`~deepcsrl.learn.rollout.tolerance_strategy`)."""
        if tolerance > 0:
            return tolerance_strategy(self.q_values, env, tolerance)
        return greedy_strategy(self.q_values, env)

    def state_dict(self) -> dict:
        saved = {"q": self.q.cpu(), "env_steps": self.env_steps}
        if self.averaged is not None:
            saved["averaged"] = self.averaged.cpu()
        if self.pending is not None:
            saved["pending"] = {name: value.cpu() for name, value in self.pending.items()}
        return saved

    def load_state_dict(self, saved: dict) -> None:
        if self.averaged is not None and "averaged" not in saved:
            raise ValueError("the checkpoint has no averaged Q-table "
                             "(it was saved with agent.average_horizon=0)")
        self.q.copy_(saved["q"])
        self.env_steps = int(saved["env_steps"])
        if self.averaged is not None:
            self.averaged.copy_(saved["averaged"])
        pending = saved.get("pending")
        self.pending = None if pending is None else {
            name: value.to(self.q.device) for name, value in pending.items()}


def train_tabular(
    env: BatchedProductEnv,
    config: TabularConfig,
    learner: TabularLearner | None = None,
    on_iteration: Callable[[TabularLearner, dict], bool] | None = None,
    log_every: int = 100,
    stop: Callable[[], bool] | None = None,
) -> TabularLearner:
    """Run minimax-Q until ``config.total_steps`` environment steps.

    Args:
        learner: continue this run (from a checkpoint); a fresh Q-table otherwise.
        on_iteration: called every ``log_every`` iterations with the learner and the latest
            statistics (``epsilon``, ``alpha``, ``td_loss``); returning False stops the run.
        stop: checked after every iteration; True ends the run there.
    """
    device = env.device
    A = env.num_actions
    if learner is None:
        learner = TabularLearner.fresh(env, config)
        env.reset()
    q = learner.q
    N, T = env.num_envs, config.rollout_length
    relabeler = Relabeler(env) if config.relabel else None
    if config.average_horizon > 0 and learner.averaged is None:
        learner.averaged = q.clone()
    # the average costs O(P·A*) per update, an iteration O(N·T): update it once every so many
    # iterations that it costs at most what the iterations between do (N = 20: every 1,100)
    average_every = -(-q.numel() // (N * T))
    while learner.env_steps < config.total_steps:
        fraction = learner.env_steps / config.total_steps
        epsilon = linear_schedule(config.epsilon_start, config.epsilon_end, fraction)
        alpha = linear_schedule(config.alpha_start, config.alpha_end, fraction)
        # the env reports rewards and discounts under these
        shortening = follow_curriculum(env, config, learner.env_steps, config.total_steps)

        # --- act: T steps of ε-greedy play for whichever player owns each play's state
        played = epsilon_greedy_rollout(env, lambda states: q[states], epsilon, T, torch.float64)
        state, action, successor = played.state, played.action, played.next_state  # [T, N]
        weight = torch.ones(T, N, dtype=torch.float64, device=device)  # [T, N]
        if config.lam > 0:
            targets = _lambda_returns(q, env, config.lam, played.reward, played.discount,
                                      successor, played.greedy, played.ended)
        elif config.consistent:  # the previous rollout's last step first: [T + 1, N]
            state, action, targets, weight, learner.pending = _consistent_targets(
                q, env, played, learner.pending)
        else:  # one-step targets, for every DRA state and copy where relabeling
            if relabeler is not None:
                relabeled = relabeler.expand(state.view(-1), action.view(-1), successor.view(-1))
                state, action, successor = (relabeled.state, relabeled.action,
                                            relabeled.next_state)
                weight = relabeled.valid.to(torch.float64)
            reward, discount = env.reward_discount(state, action)
            targets = reward + discount * _bootstrap(q, env, successor)
            if config.action_gap > 0:  # advantage learning: V(s) - Q(s, a) is >= 0 at max states
                gap = state_values(q[state], env.action_mask[state], env.owner[state]) \
                    - q[state, action]
                targets = targets - config.action_gap * gap

        # --- update: colliding entries move by α times their mean TD error
        entry = (state * A + action).view(-1)
        weight = weight.view(-1)
        td_error = (targets.view(-1) - q.view(-1)[entry]) * weight
        # count collisions within the batch (a count vector over all P·A entries would cost
        # O(P) per iteration: 56% of an iteration at N = 20)
        unique, inverse = torch.unique(entry, return_inverse=True)
        count = torch.zeros(len(unique), dtype=torch.float64, device=device).index_add_(
            0, inverse, weight)
        q.view(-1).index_add_(0, entry, alpha * td_error / count[inverse].clamp(min=1.0))

        learner.env_steps += N * T
        iteration = learner.env_steps // (N * T)  # counts across resumed runs too
        if config.average_horizon > 0 and iteration % average_every == 0:
            learner.averaged.lerp_(q, min(1.0, average_every * N * T / config.average_horizon))
        if on_iteration is not None and iteration % log_every == 0:
            stats = {"epsilon": epsilon, "alpha": alpha, "horizon_shortening": shortening,
                     "td_loss": float((td_error ** 2).sum() / weight.sum())}
            if on_iteration(learner, stats) is False:
                break
        if stop is not None and stop():  # e.g. Ctrl-C: end at this iteration's boundary
            break
    return learner


def _bootstrap(q: torch.Tensor, env: BatchedProductEnv, successor: torch.Tensor) -> torch.Tensor:
    """``V(s')`` of the table (same shape as ``successor``); exactly 0 at dead states, whose
    value the automaton tells (their entries are never learned where plays restart there)."""
    values = state_values(q[successor], env.action_mask[successor], env.owner[successor])
    return torch.where(env.dead[successor], 0.0, values)


def _consistent_targets(q: torch.Tensor, env: BatchedProductEnv, played, pending):
    """Targets of the consistent operator (see ``TabularConfig.consistent``) for one rollout.

    The steps are the previous rollout's last one (``pending``, fields ``[N]``; none on a fresh
    run) followed by ``played``'s ``T``: ``L = T + 1`` (or ``T``) rows of ``N``. Each controller
    step of rows ``0 … L−2`` is paired with the row after it (so the last row's wait for the next
    rollout); each environment step of this rollout's ``T`` rows gets a one-step target.
    Returns ``state``, ``action``, ``targets`` and ``weight`` (1 where the entry teaches, 0
    elsewhere), each ``[L − 1 + T, N]``, and the new ``pending``.
    """
    names = ("state", "action", "reward", "discount", "next_state", "greedy", "ended")
    steps = {name: getattr(played, name) for name in names}  # [T, N] each
    if pending is not None:
        steps = {name: torch.cat([pending[name][None], steps[name]]) for name in names}
    state, action, reward, discount, successor, greedy, ended = (steps[name] for name in names)
    T = played.state.shape[0]
    value = _bootstrap(q, env, successor)  # [L, N]: V of each step's successor
    controller = env.owner[state] == CONTROLLER  # [L, N]

    # environment steps of this rollout: r + d · V(y)
    answer_target = reward[-T:] + discount[-T:] * value[-T:]  # [T, N]
    answer_teaches = ~controller[-T:]

    # controller steps x --a--> y, then the row after: the environment's answer y --b--> z
    x, a, y = state[:-1], action[:-1], successor[:-1]  # [L-1, N]
    own = q[x, a]  # Q(x, a): bootstrapped where the play is back at x
    direct = env.owner[y] == CONTROLLER  # no environment step between
    answered = ~ended[:-1] & (state[1:] == y) & ~direct & greedy[1:]  # greedily, same play
    returned = torch.where(successor[1:] == x, own, value[1:])
    two_step = reward[:-1] + discount[:-1] * (reward[1:] + discount[1:] * returned)
    one_step = reward[:-1] + discount[:-1] * torch.where(y == x, own, value[:-1])
    # a dead successor is worth exactly 0 whatever follows: its one-step target is exact
    dead = env.dead[y]
    move_target = torch.where(dead, reward[:-1], torch.where(direct, one_step, two_step))
    move_teaches = controller[:-1] & (direct | dead | answered)

    rows = torch.cat([state[:-1], state[-T:]]), torch.cat([action[:-1], action[-T:]])
    targets = torch.cat([move_target, answer_target])
    weight = torch.cat([move_teaches, answer_teaches]).to(torch.float64)
    new_pending = {name: steps[name][-1].clone() for name in names}
    return *rows, targets, weight, new_pending


def _lambda_returns(q, env, lam, rewards, discounts, successor, greedy_taken, cut):
    """Watkins λ-returns over one rollout: ``[T, N]``. A return runs on past step t only while
    both players act greedily at t+1 and the episode was not cut there."""
    T = successor.shape[0]
    bootstrap = _bootstrap(q, env, successor)
    targets = torch.empty_like(bootstrap)
    following = bootstrap[-1]
    for t in reversed(range(T)):
        ahead = bootstrap[t]
        if t < T - 1:
            run_on = greedy_taken[t + 1] & ~cut[t]
            ahead = torch.where(run_on, (1 - lam) * bootstrap[t] + lam * following, ahead)
        targets[t] = rewards[t] + discounts[t] * ahead
        following = targets[t]
    return targets
