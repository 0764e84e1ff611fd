"""Deep minimax-Q: DQN-style learning of the k-copy product game's Q-values with a network.

Read top to bottom (:func:`train_deep`): each iteration every play takes ``n_step`` ε-greedy steps
(argmax of the online network at controller states, argmin at environment states, among available
actions); each step becomes a transition that runs on through the following steps as long as both
players acted greedily there and the episode was not cut (n-step returns multiply the per-step
discounts; an exploring player would bias them; with ``exploration_repeat_mu``, εz-greedy, a
player's transitions also run on through its own repeated exploratory action), and, with
``relabel``, every sampled game step
also yields its counterfactual siblings for all DRA states and copies (one-step). Transitions go
to a replay buffer on the device with their own reward, discount, next owner and next action mask.
Then ``gradient_steps`` minibatches regress

    Q(s, a)  →  R + Γ · Q_target(s', a*),   a* = argmax_a' Q(s', a') at controller states,
                                                argmin_a' Q(s', a') at environment states

(double Q-learning: the online network picks a*, the target network values it; without
``double_q`` the target network does both; a transition whose greedy run came back to its own
start state bootstraps ``Q_target(s, a)`` instead, ``consistent``; the bootstrapped value is
clipped into the value range, ``clamp_targets``; with ``action_gap`` β > 0 the target also
subtracts ``β · (V_target(s) − Q_target(s, a))``, advantage learning), with the squared or Huber
loss, gradient clipping and Adam (step size annealed linearly, by default to 0); the target
network follows the online one by Polyak averaging (``target_tau`` < 1) or hard copies every
``target_update_every`` gradient steps (``target_tau`` = 1).

With ``horizon_shortening`` > 1 the first ``horizon_fraction`` of the run learns under shortened
horizons that grow back to the product's discounts (a discount curriculum,
:func:`~deepcsrl.learn.rollout.learning_discounts`): the env reports rewards and discounts under
those in force.

Rewards are multiplied by one global ``reward_scale`` (default ``1 / max reward`` = ``1/(1-γ_B)``,
so a B visit is worth 1 and values lie in [0, 1/(1-γ_B)]); this leaves every strategy unchanged,
and :meth:`DeepLearner.q_values` divides it back out. Rewards are never clipped.

The learner never reads transition probabilities: only sampled successors, the known
automaton-derived rewards and discounts, and the categorical features of states.
"""

from __future__ import annotations

import copy as copying
import math
from collections.abc import Callable

import numpy as np
import torch
from torch import nn

from deepcsrl.envs.batched import BatchedProductEnv
from deepcsrl.games.game import CONTROLLER, ENVIRONMENT
from deepcsrl.learn.actor import InlineActor, ProcessActor, use_process_actor
from deepcsrl.learn.config import REPEAT_RETURNS, UNCORRECTED_RETURNS, DeepConfig
from deepcsrl.learn.networks import QNetwork
from deepcsrl.learn.relabel import Relabeler
from deepcsrl.learn.replay import Batch, ReplayBuffer, StateActionReplay, concatenate
from deepcsrl.learn.rollout import (
    Rollout,
    follow_curriculum,
    greedy_actions,
    greedy_strategy,
    linear_schedule,
    state_values,
    tolerance_strategy,
)
from deepcsrl.learn.timing import PhaseTimer, untimed


class DeepLearner:
    """Online and target networks, optimiser, replay buffer and counters of a run."""

    def __init__(self, env: BatchedProductEnv, config: DeepConfig, features: torch.Tensor,
                 seed: int = 0) -> None:
        """``features``: ``int64 [P, F]`` categorical features of every product state (see
        :mod:`deepcsrl.learn.networks`: :func:`product_features` of a game encoding, or
        :func:`product_state_features`)."""
        torch.manual_seed(seed)  # network initialisation
        self.config = config
        features = torch.as_tensor(features, dtype=torch.int64, device=env.device)
        self.network = QNetwork(features, env.num_actions, config.hidden, config.layers,
                                config.layer_norm).to(env.device)
        self.target = copying.deepcopy(self.network).requires_grad_(False)
        # the reported network: an average of the online weights (or the online network itself)
        averaging = config.average_horizon > 0 or config.average_from is not None
        self.averaged = (copying.deepcopy(self.network).requires_grad_(False)
                         if averaging else None)
        self.optimizer = adam(self.network.parameters(), config.learning_rate, config.fused_adam)
        bounds = config.repeat_returns == "bounds"  # rows keep their bounding transitions
        self.buffer = ReplayBuffer(config.buffer_size, env.num_actions, env.device, bounds)
        self.table = (StateActionReplay(env.num_states, env.num_actions, config.balanced_slots,
                                        env.device, bounds)
                      if config.balanced_replay > 0 else None)
        self.generator = torch.Generator(device=env.device)  # minibatch sampling
        self.generator.manual_seed(seed + 1)
        states = torch.arange(env.num_states, device=env.device)  # game action 0: the state's
        rewards, discounts = env.reward_discount(states, torch.zeros_like(states))  # game action 0
        max_reward = float(rewards.max())
        self.reward_scale = config.reward_scale or (1.0 / max_reward if max_reward > 0 else 1.0)
        # no value exceeds max_s R(s) / (1 − Γ(s)) (every reward is at most that times 1 − Γ):
        # 1 unscaled with the paper's rewards; scaled like the rewards
        self.value_bound = float((rewards / (1.0 - discounts)).max()) * self.reward_scale
        self.dead = env.dead  # [P]: worth exactly 0 (known from the automaton), never learned
        self.env_steps = 0
        self.gradient_steps = 0

    def learn(self, env: BatchedProductEnv, on_iteration=None, log_every: int = 100,
              stop=None, timer: PhaseTimer | None = None) -> None:
        """Run :func:`train_deep` with this learner until ``config.total_steps``."""
        train_deep(env, self.config, self, on_iteration, log_every, stop, timer)

    @property
    def reported(self) -> nn.Module:
        """The network whose values and strategy a run reports: the weight average, if any."""
        return self.averaged if self.averaged is not None else self.network

    @torch.no_grad()
    def q_values(self, states: torch.Tensor, chunk: int = 65536) -> torch.Tensor:
        """Unscaled Q-values ``[len(states), A*]`` (float64) of the reported network; exactly 0
        at dead states (their value is known, and the network never learns them)."""
        parts = [self.reported(states[i:i + chunk]).double() for i in range(0, len(states), chunk)]
        q = torch.cat(parts) / self.reward_scale
        return torch.where(self.dead[states, None], 0.0, q)

    def strategy(self, env: BatchedProductEnv, tolerance: float = 0.0) -> np.ndarray:
        """The greedy strategy of both players, ``int64 [P]``; with ``tolerance`` > 0 the
        controller's tolerance-mixed strategy ``float64 [P, A*]`` (see
        :func:`~deepcsrl.learn.rollout.tolerance_strategy`)."""
        if tolerance > 0:
            return tolerance_strategy(self.q_values, env, tolerance)
        return greedy_strategy(self.q_values, env)

    def state_dict(self) -> dict:
        saved = {"network": self.network.state_dict(), "target": self.target.state_dict(),
                 "optimizer": self.optimizer.state_dict(), "buffer": self.buffer.state_dict(),
                 "generator": self.generator.get_state(), "env_steps": self.env_steps,
                 "gradient_steps": self.gradient_steps}
        if self.averaged is not None:
            saved["averaged"] = self.averaged.state_dict()
        if self.table is not None:
            saved["table"] = self.table.state_dict()
        return saved

    def load_state_dict(self, saved: dict) -> None:
        self.network.load_state_dict(saved["network"])
        self.target.load_state_dict(saved["target"])
        if self.averaged is not None:
            if "averaged" not in saved:
                raise ValueError("the checkpoint has no averaged network "
                                 "(it was saved with agent.average_horizon=0)")
            self.averaged.load_state_dict(saved["averaged"])
        if self.table is not None:
            if "table" not in saved:
                raise ValueError("the checkpoint has no state-action replay table "
                                 "(it was saved with agent.balanced_replay=0)")
            self.table.load_state_dict(saved["table"])
        self.optimizer.load_state_dict(saved["optimizer"])
        self.buffer.load_state_dict(saved["buffer"])
        self.generator.set_state(saved["generator"])
        self.env_steps, self.gradient_steps = int(saved["env_steps"]), int(saved["gradient_steps"])


def adam(parameters, learning_rate: float, fused: bool = False) -> torch.optim.Adam:
    """Adam; with ``fused``, one kernel per step where torch has it (CPU from torch 2.4, CUDA):
    the update of a dense embedding table is memory-bound, and as separate kernels it took 2.3x
    (2,840 rows) to 6x (37,268 rows) longer on one CPU core."""
    parameters = list(parameters)
    if fused:
        try:
            return torch.optim.Adam(parameters, lr=learning_rate, fused=True)
        except (RuntimeError, ValueError):  # older torch, or a device without the fused kernel
            pass
    return torch.optim.Adam(parameters, lr=learning_rate)


@torch.no_grad()
def follow(slow: nn.Module, fast: nn.Module, weight: float) -> None:
    """Move every parameter of ``slow`` the fraction ``weight`` towards ``fast``'s (Polyak
    averaging: the target network, and the weight average)."""
    for p_slow, p_fast in zip(slow.parameters(), fast.parameters()):
        p_slow.lerp_(p_fast, weight)


def average_weight(config: DeepConfig, env_steps: int, iteration_steps: int) -> float:
    """The weight with which the reported average moves to the online weights at the end of
    the iteration that brought the run to ``env_steps``: ``1/k`` for the ``k``-th iteration
    ending inside ``average_from``'s window (the first copies the online weights: a uniform
    mean of the window's iterates), else ``iteration_steps / average_horizon`` (exponential),
    or 1 with neither (the online network itself). Computed from ``env_steps`` alone, so a
    resumed run continues the same mean."""
    if config.average_from is not None:
        window_start = config.average_from * config.total_steps
        if env_steps > window_start:
            return 1.0 / math.ceil((env_steps - window_start) / iteration_steps)
    if config.average_horizon > 0:
        return min(1.0, iteration_steps / config.average_horizon)
    return 1.0


def n_step_transitions(rewards, discounts, states, next_states, greedy_taken, cut,
                       consistent: bool = False, repeated=None, owner=None,
                       loop_steps: int = 0, repeat_players=(CONTROLLER, ENVIRONMENT)):
    """Transitions that run on through greedy steps. All inputs ``[T, N]``; returns the return,
    the product of discounts, the state bootstrapped from and whether the transition closed a
    loop, each ``[T, N]``. From step t the transition takes steps t..u, where u is the last step
    before a non-greedy action or after a truncation (or the rollout's end) — or, with
    ``consistent``, the first step whose successor is ``states[t]`` again: such a transition
    bootstraps from ``Q(states[t], action[t])`` (the memoryless player repeats its action there,
    Bellemare et al.'s consistent Bellman operator), so a loop the other player can hold forever
    is worth what it earns, not ``V`` discounted once. With ``loop_steps`` L > 0 only returns
    within L steps count (u − t < L); 0: any.

    With ``repeated`` (εz-greedy's runs, :func:`~deepcsrl.learn.rollout.epsilon_greedy_rollout`)
    and ``owner`` (who moved at each step), a transition started by a player also runs on
    through that player's own repeated exploratory moves (an uncorrected return, as in Peng's
    Q(λ)): the return of repeating an action against the greedy opponent. For the controller it
    is a lower estimate of Q*, for the environment an upper one — harmless to the greedy choice
    where the repeated action is not the best, and exact where repeating it is (a wait). Only
    the players in ``repeat_players`` run on through their repeats; the others' transitions stop
    there as at any non-greedy move.

    Vectorized: the last step of every transition by a running minimum over steps, ``[T, N]``
    (``consistent`` adds one ``[T, T, N]`` comparison); no Python loop over steps.
    """
    T, N = rewards.shape
    steps = torch.arange(T, device=rewards.device)

    def last_steps(run_on):
        """``[T, N]``: the last step u of the transition from each step t — the step before the
        first v > t that does not run on (``run_on[v]`` False: v is not greedy, or the play
        restarted after v − 1), or the rollout's last step."""
        stop = ~run_on[1:] | cut[:-1]  # [T-1, N]: step v = 1..T-1 does not continue from v-1
        first_stop = torch.where(stop, steps[1:, None], T)  # [T-1, N]
        # reverse running minimum: the first stop at or after each v
        after = torch.flip(torch.cummin(torch.flip(first_stop, [0]), dim=0).values, [0])
        return torch.cat([after, torch.full((1, N), T, device=rewards.device)]) - 1

    if repeated is None:
        last = last_steps(greedy_taken)
    else:  # each player's transitions also run on through its own repeated moves
        plain = last_steps(greedy_taken)
        controller, environment = (last_steps(greedy_taken | (repeated & (owner == player)))
                                   if player in repeat_players else plain
                                   for player in (CONTROLLER, ENVIRONMENT))
        last = torch.where(owner == CONTROLLER, controller, environment)
    end = last
    loops = torch.zeros_like(greedy_taken)
    if consistent:
        u = steps[None, :, None]  # [1, T(u), 1]: step u of the transition from t runs on
        alive = (u >= steps[:, None, None]) & (u <= last[:, None, :])  # [T(t), T(u), N]
        back = alive & (next_states[None, :, :] == states[:, None, :])  # step u returns to s_t
        if loop_steps > 0:
            back &= (u - steps[:, None, None]) < loop_steps
        first = torch.where(back, u, T).amin(dim=1)  # [T, N]
        loops = first < T
        end = torch.where(loops, first, last)
    # prefix products and sums: D[v] = Π_{w<v} d_w, S[v] = Σ_{w<v} r_w D[w]
    ones = torch.ones(1, N, dtype=discounts.dtype, device=discounts.device)
    D = torch.cat([ones, torch.cumprod(discounts, dim=0)])  # [T+1, N]
    S = torch.cat([torch.zeros_like(ones), torch.cumsum(rewards * D[:-1], dim=0)])
    after = end + 1
    returns = (S.gather(0, after) - S[:-1]) / D[:-1]
    products = D.gather(0, after) / D[:-1]
    ends = next_states.gather(0, end)
    return returns, products, ends, loops


@torch.no_grad()
def minimax_targets(batch: Batch, online: nn.Module, target: nn.Module, double_q: bool,
                    tie_rank: torch.Tensor, action_gap: float = 0.0,
                    mask: torch.Tensor | None = None, owner: torch.Tensor | None = None,
                    value_bound: float | None = None) -> torch.Tensor:
    """``R + Γ · Q_target(s', a*)`` with a* the argmax (controller) or argmin (environment) of
    the online network (double Q) or of the target network, among available actions (exact
    ties broken by ``tie_rank [P, A*]``, :func:`greedy_actions`). ``[B]``.

    With ``action_gap`` β > 0 (advantage learning) ``β · (V_target(s) − Q_target(s, a))`` is
    subtracted; ``mask [P, A*]`` and ``owner [P]`` of all states are needed for ``V(s)``. With
    ``value_bound`` the bootstrapped value is clipped into ``[0, value_bound]``.
    """
    chooser = online if double_q else target
    best = greedy_actions(chooser(batch.next_state), batch.next_mask, batch.next_owner,
                          tie_rank.index_select(0, batch.next_state))  # [B]
    # a transition that closed a loop bootstraps from the action it took (consistent operator)
    best = torch.where(batch.loop, batch.action, best)
    next_value = target(batch.next_state).gather(1, best[:, None])[:, 0]
    if value_bound is not None:
        next_value = next_value.clamp(0.0, value_bound)
    y = batch.reward + batch.discount * next_value
    if action_gap > 0:
        q = target(batch.state)  # [B, A*]
        v = state_values(q, mask[batch.state], owner[batch.state])
        y = y - action_gap * (v - q.gather(1, batch.action[:, None])[:, 0])
    return y


def rollout_transitions(played: Rollout, owner: torch.Tensor, config: DeepConfig,
                        env_steps: int = 0) -> dict[str, torch.Tensor]:
    """A rollout's n-step transitions as replay rows, one per step: ``state``, ``action``,
    ``reward`` (the return, unscaled), ``discount`` (the product of discounts), ``next_state``
    (bootstrapped from) and ``loop``, each ``[T · N]``; ``played`` has fields ``[T, N]``,
    ``owner [P]`` is every product state's. With ``repeat_returns=bounds`` the same four with a
    ``bound_`` prefix hold the transition through both players' repeats (see
    :func:`tightened_targets`). ``env_steps``, played before this rollout, says which phases
    of the run are over: from ``uncorrected_until · total_steps`` on, Watkins' returns whatever
    ``config.uncorrected_returns`` says; from ``repeat_returns_until · total_steps`` on, returns
    stop at repeats whatever ``config.repeat_returns`` says (as ``none``)."""
    state = played.state
    repeating = (config.exploration_repeat_mu > 0
                 and env_steps < config.repeat_returns_until * config.total_steps)
    uncorrected = env_steps < config.uncorrected_until * config.total_steps
    # a transition runs on through greedy moves (Watkins) and the uncorrected players' others
    runs_on = played.greedy
    for player in UNCORRECTED_RETURNS[config.uncorrected_returns] if uncorrected else ():
        runs_on = runs_on | (owner[state] == player)

    def transitions(players) -> dict[str, torch.Tensor]:
        """The returns running on through ``players``' own repeats."""
        repeats = ({"repeated": played.repeated, "owner": owner[state],
                    "repeat_players": players} if repeating else {})
        returns, products, ends, loops = n_step_transitions(
            played.reward, played.discount, state, played.next_state, runs_on, played.ended,
            config.consistent, **repeats, loop_steps=config.loop_steps)
        return {"reward": returns.view(-1), "discount": products.view(-1),
                "next_state": ends.view(-1), "loop": loops.view(-1)}

    rows = {"state": state.view(-1), "action": played.action.view(-1),
            **transitions(REPEAT_RETURNS[config.repeat_returns])}
    if config.repeat_returns == "bounds":  # without repeats the bound is the row's own
        through = transitions((CONTROLLER, ENVIRONMENT)) if repeating else rows
        rows.update({f"bound_{name}": through[name] for name in BOUND_FIELDS})
    return rows


@torch.no_grad()
def answered_siblings(sibling: dict[str, torch.Tensor], answer: torch.Tensor,
                      answer_next: torch.Tensor, answered: torch.Tensor, q_values: nn.Module,
                      env: BatchedProductEnv, loop_steps: int = 0) -> dict[str, torch.Tensor]:
    """Relabeled one-step siblings made samples of the consistent operator.

    A sibling ``x --a--> y`` of a controller step that the environment answered with ``b`` (to
    ``z``, :meth:`~deepcsrl.learn.relabel.Relabeler.answers`) becomes the pair ``x --a--> y
    --b--> z`` where ``b`` is the environment's greedy action at ``y`` under ``q_values`` (the
    pair then runs on through a greedy step, like an n-step transition), and closes a loop where
    ``z == x``: it bootstraps from ``Q(x, a)``, as the play's own transitions do, instead of
    ``γ·V(x)``. Other siblings stay one-step (a loop where ``y == x``).

    Args:
        sibling: replay fields ``[B]`` (``state``, ``action``, ``reward``, ``discount``,
            ``next_state``, ``loop``), rewards unscaled.
        answer, answer_next, answered: the environment's answer ``[B]``, its successor and
            where there is one.
        loop_steps: the run's ``loop_steps`` (1: only one-step returns are loops).
    Returns:
        The same fields ``[B]``.
    """
    state, y = sibling["state"], sibling["next_state"]
    # every row's greedy answer, answered or not: no host sync to pick the answered ones
    greedy = greedy_actions(q_values(y), env.action_mask[y], env.owner[y], env.tie_rank[y])
    pair = answered & (greedy == answer)
    r2, d2 = env.reward_discount(y, answer.clamp(max=env.num_game_actions - 1))
    two_step_loops = loop_steps == 0 or loop_steps >= 2
    return {**sibling,
            "reward": torch.where(pair, sibling["reward"] + sibling["discount"] * r2,
                                  sibling["reward"]),
            "discount": torch.where(pair, sibling["discount"] * d2, sibling["discount"]),
            "next_state": torch.where(pair, answer_next, y),
            "loop": torch.where(pair, (answer_next == state) & two_step_loops, y == state)}


BOUND_FIELDS = ("reward", "discount", "next_state", "loop")
"""The fields of a row's bounding transition (``bound_`` + each; ``repeat_returns=bounds``)."""


def tightened_targets(y: torch.Tensor, bound: torch.Tensor, owner: torch.Tensor) -> torch.Tensor:
    """The larger of each row's target ``y`` and its bound's at controller states, the smaller at
    the environment's: a return through repeats is one way to play the action, so it bounds the
    controller's Q from below and the environment's from above. All ``[B]``; ``owner`` is that of
    each row's state."""
    return torch.where(owner == CONTROLLER, torch.maximum(y, bound), torch.minimum(y, bound))


def train_deep(
    env: BatchedProductEnv,
    config: DeepConfig,
    learner: DeepLearner,
    on_iteration: Callable[[DeepLearner, dict], bool] | None = None,
    log_every: int = 100,
    stop: Callable[[], bool] | None = None,
    timer: PhaseTimer | None = None,
) -> DeepLearner:
    """Run deep minimax-Q until ``config.total_steps`` environment steps (``env`` already reset,
    or restored with the learner from a checkpoint).

    Args:
        on_iteration: called every ``log_every`` iterations with the learner and the latest
            statistics (``epsilon``, ``td_loss``, ``gradient_steps``); returning False stops.
        stop: checked after every iteration; True ends the run there.
        timer: adds each phase's wall time to ``timer.seconds`` (see ``scripts/bench_deep.py``).
    """
    phase = timer or untimed
    network, target, buffer = learner.network, learner.target, learner.buffer
    relabeler = Relabeler(env) if config.relabel else None
    scale = learner.reward_scale
    N, T = env.num_envs, config.n_step
    loss_fn = (nn.HuberLoss(delta=config.huber_delta) if config.loss == "huber"
               else nn.MSELoss())
    loss = torch.tensor(float("nan"))
    balanced = round(config.balanced_replay * config.batch_size)  # of each minibatch
    bounds = config.repeat_returns == "bounds"

    def remember(played) -> None:
        """Store a rollout's n-step transitions (and relabeled siblings) in the replay."""
        state, action, successor = played.state, played.action, played.next_state  # [T, N]
        with phase("n_step"):
            new = rollout_transitions(played, env.owner, config, learner.env_steps)
        if relabeler is not None:  # one-step siblings of every game step (column 0 is original)
            with phase("relabel"):
                relabeled = relabeler.expand(state.view(-1), action.view(-1), successor.view(-1))
                keep = relabeled.valid[:, 1:]
                s, a = relabeled.state[:, 1:][keep], relabeled.action[:, 1:][keep]
                r, d = env.reward_discount(s, a)
                sibling = {"state": s, "action": a, "reward": r, "discount": d,
                           "next_state": relabeled.next_state[:, 1:][keep],
                           "loop": torch.zeros_like(s, dtype=torch.bool)}
                if config.consistent:  # stalls stay stalls in every DRA state and copy
                    answers = relabeler.answers(relabeled, state, action, successor,
                                                played.ended)
                    sibling = answered_siblings(
                        sibling, answers.action[:, 1:][keep], answers.next_state[:, 1:][keep],
                        answers.valid[:, 1:][keep], network, env, config.loop_steps)
                if bounds:  # one step, no repeats: the bound is the sibling's own
                    sibling.update({f"bound_{name}": sibling[name] for name in BOUND_FIELDS})
                new = {name: torch.cat([new[name], sibling[name]]) for name in new}
        with phase("store"):
            for prefix in ("", "bound_") if bounds else ("",):
                new[f"{prefix}reward"] = new[f"{prefix}reward"] * scale
                # a dead successor is worth exactly 0: no bootstrap from the network's guess
                new[f"{prefix}discount"] = torch.where(env.dead[new[f"{prefix}next_state"]], 0.0,
                                                       new[f"{prefix}discount"])
            new["next_owner"] = env.owner[new["next_state"]]
            new["next_mask"] = env.action_mask[new["next_state"]]
            buffer.add(**new)
            if learner.table is not None:
                learner.table.add(**new)

    actor = (ProcessActor(env, network)
             if use_process_actor(config.actor_process, config.act_ahead, env.device)
             else InlineActor(env))
    try:
        while learner.env_steps < config.total_steps:
            fraction = learner.env_steps / (config.exploration_fraction * config.total_steps)
            epsilon = linear_schedule(config.epsilon_start, config.epsilon_end, fraction)
            decay_start = 1.0 - config.learning_rate_decay  # fraction of the run held constant
            learning_rate = linear_schedule(
                config.learning_rate, config.learning_rate_end,
                (learner.env_steps / config.total_steps - decay_start) / config.learning_rate_decay)
            for group in learner.optimizer.param_groups:
                group["lr"] = learning_rate
            action_gap = (config.action_gap if config.action_gap_end is None else
                          linear_schedule(config.action_gap, config.action_gap_end,
                                          learner.env_steps / config.total_steps))
            # the env reports rewards and discounts under these
            shortening = follow_curriculum(env, config, learner.env_steps, config.total_steps)

            # --- act: T steps of ε-greedy play for whichever player owns each play's state
            # (with act_ahead collected after the gradient steps, which learn from the rollouts
            # before it)
            with phase("act"):  # an InlineActor plays here; a process actor starts playing
                actor.start(network, epsilon, T, config.exploration_repeat_mu)
            if not config.act_ahead:
                remember(actor.finish())

            # --- learn: regress Q(s, a) on the minimax double-Q target
            if buffer.size >= config.learning_starts:
                for _ in range(config.gradient_steps):
                    with phase("sample"):
                        batch = buffer.sample(config.batch_size - balanced, learner.generator)
                        if balanced > 0:  # a share spread evenly over the state-action pairs
                            batch = concatenate(batch, learner.table.sample(balanced,
                                                                            learner.generator))
                    with phase("targets"):
                        target_options = dict(
                            online=network, target=target, double_q=config.double_q,
                            tie_rank=env.tie_rank, action_gap=action_gap,
                            mask=env.action_mask, owner=env.owner,
                            value_bound=learner.value_bound if config.clamp_targets else None)
                        y = minimax_targets(batch, **target_options)
                        if bounds:  # the returns through repeats bound the targets
                            y = tightened_targets(
                                y, minimax_targets(batch.bounds(env.owner, env.action_mask),
                                                   **target_options), env.owner[batch.state])
                    with phase("update"):
                        q = network(batch.state).gather(1, batch.action[:, None])[:, 0]
                        loss = loss_fn(q, y)
                        learner.optimizer.zero_grad(set_to_none=True)
                        loss.backward()
                        nn.utils.clip_grad_norm_(network.parameters(), config.max_grad_norm)
                        learner.optimizer.step()
                        learner.gradient_steps += 1
                        if learner.gradient_steps % config.target_update_every == 0:
                            follow(target, network, config.target_tau)
            if config.act_ahead:
                with phase("act_wait"):  # what acting costs beyond the gradient steps
                    played = actor.finish()
                remember(played)
            learner.env_steps += N * T

            if learner.averaged is not None:  # the reported network follows the online one
                follow(learner.averaged, network, average_weight(config, learner.env_steps, N * T))

            iteration = learner.env_steps // (N * T)
            if on_iteration is not None and iteration % log_every == 0:
                actor.sync()  # the env as the actor left it: what a checkpoint reads
                stats = {"epsilon": epsilon, "learning_rate": learning_rate,
                         "action_gap": action_gap, "horizon_shortening": shortening,
                         "td_loss": float(loss.detach()),  # the one host sync
                         "gradient_steps": learner.gradient_steps}
                if on_iteration(learner, stats) is False:
                    break
            if stop is not None and stop():  # e.g. Ctrl-C: end at this iteration's boundary
                break
        actor.sync()
    finally:
        actor.close()
    return learner
