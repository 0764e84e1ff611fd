"""What both learners share: ε-greedy play of both players in a batched environment, greedy
action choice by owner, linear schedules and the discount curriculum."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from deepcsrl.envs.batched import BatchedProductEnv
from deepcsrl.games.game import CONTROLLER
from deepcsrl.learn.config import DiscountCurriculum
from deepcsrl.product import Discounts


def greedy_actions(q: torch.Tensor, mask: torch.Tensor, owner: torch.Tensor,
                   tie_rank: torch.Tensor) -> torch.Tensor:
    """Argmax over available actions where ``owner`` is the controller, argmin elsewhere; among
    exactly tied best actions the one whose ``tie_rank`` is highest (rows of
    :func:`~deepcsrl.envs.batched.tie_rank_table`; ``env.tie_rank`` has every state's).

    Shapes: ``q, mask, tie_rank [..., A]``, ``owner [...]`` → ``[...]``.
    """
    # the environment's argmin is the argmax of -Q (negation is exact): one max for both players
    signed = torch.where(mask, torch.where((owner == CONTROLLER)[..., None], q, -q), -torch.inf)
    best = signed.amax(dim=-1, keepdim=True)
    return torch.where(signed == best, tie_rank, -1).argmax(dim=-1)


def state_values(q: torch.Tensor, mask: torch.Tensor, owner: torch.Tensor) -> torch.Tensor:
    """``V(s) = max_a Q(s, a)`` at controller states, ``min_a`` elsewhere (available actions)."""
    v_max = torch.where(mask, q, -torch.inf).amax(dim=-1)
    v_min = torch.where(mask, q, torch.inf).amin(dim=-1)
    return torch.where(owner == CONTROLLER, v_max, v_min)


def state_value(q_values: Callable[[torch.Tensor], torch.Tensor], env: BatchedProductEnv,
                state: int) -> float:
    """:func:`state_values` of one product state (e.g. the start), as a float in
    ``q_values``' units."""
    index = torch.tensor([state], device=env.device)
    return float(state_values(q_values(index), env.action_mask[index], env.owner[index])[0])


def greedy_strategy(q_values: Callable[[torch.Tensor], torch.Tensor],
                    env: BatchedProductEnv) -> np.ndarray:
    """The greedy strategy of both players on every product state: ``int64 [P]``."""
    states = torch.arange(env.num_states, device=env.device)
    return greedy_actions(q_values(states), env.action_mask, env.owner,
                          env.tie_rank).cpu().numpy()


def tolerance_strategy(q_values: Callable[[torch.Tensor], torch.Tensor], env: BatchedProductEnv,
                       tolerance: float) -> np.ndarray:
    """A randomized controller strategy (Mungojerrie's ``--tolerance``): uniform over the game
    actions whose Q is within ``tolerance · |max Q|`` of the best, so that a stall whose Q is
    within the learner's error of progress is never played forever. Where the best action is an
    ε-switch it is played purely; environment states get their greedy action.

    Returns ``float64 [P, A*]``, one distribution per state (rows sum to 1).
    """
    states = torch.arange(env.num_states, device=env.device)
    q = q_values(states).double()
    mask, owner = env.action_mask, env.owner
    greedy = greedy_actions(q, mask, owner, env.tie_rank)  # [P]
    best = torch.where(mask, q, -torch.inf).amax(dim=-1, keepdim=True)  # [P, 1]
    near = mask & (q >= best - tolerance * best.abs())
    near[:, env.num_game_actions:] = False
    pure = (owner != CONTROLLER) | (greedy >= env.num_game_actions) | ~near.any(dim=-1)
    distribution = near.double() / near.sum(dim=-1, keepdim=True).clamp(min=1)
    one_hot = torch.nn.functional.one_hot(greedy, q.shape[-1]).double()
    return torch.where(pure[:, None], one_hot, distribution).cpu().numpy()


@dataclass
class QTable:
    """Q-values of every product state ``q [P, A*]`` and each state's greedy action ``greedy
    [P]``, computed once: what a rollout with a fixed network needs (:func:`tabulated`).
    Called with states ``[N]`` it returns their rows ``[N, A*]``, like a network."""

    q: torch.Tensor
    greedy: torch.Tensor

    def __call__(self, states: torch.Tensor) -> torch.Tensor:
        return self.q.index_select(0, states)


@torch.inference_mode()  # no autograd bookkeeping at all: cheaper than no_grad per small op
def tabulated(q_values: Callable[[torch.Tensor], torch.Tensor], env: BatchedProductEnv) -> QTable:
    """``q_values`` of every state of ``env`` and their greedy actions, for a rollout of many
    small steps with a fixed network (the same values: a row's Q does not depend on the batch
    it is computed in)."""
    q = q_values(torch.arange(env.num_states, device=env.device))
    return QTable(q, greedy_actions(q, env.action_mask, env.owner, env.tie_rank))


def linear_schedule(start: float, end: float, fraction: float) -> float:
    """``start`` at fraction 0, ``end`` from fraction 1 on, linear between."""
    return start + (end - start) * min(max(fraction, 0.0), 1.0)


HORIZON_STAGES = 100
"""Steps of the discount curriculum (:func:`learning_discounts`)."""


def learning_discounts(env: BatchedProductEnv, shortening: float, fraction: float) -> Discounts:
    """The discounts to learn with at ``fraction`` of a discount curriculum (François-Lavet et
    al., 2015, "How to discount deep RL"): every horizon of the product's discounts shortened
    ``shortening``-fold at the start (:meth:`Discounts.shortened`), growing back geometrically in
    :data:`HORIZON_STAGES` equal steps to the product's own from ``fraction`` 1 on. A pure
    function of ``fraction``, so a resumed run learns under the same discounts; each stage
    changes ``env``'s tables once (:meth:`BatchedProductEnv.set_discounts`).

    With B rewards ``1 − γ_B`` a state's value builds over ~``1/(1 − γ_B)`` visits of B; short
    horizons build the ranking in fewer backups (adversary, value iteration from 0 —
    ``scripts/study_deep.py curriculum --shortening 90 --curriculum-sweeps 300``: the greedy
    strategy certifies the optimum at the start and on the grid after 300 sweeps, after 2,800
    without).
    """
    stage = min(int(max(fraction, 0.0) * HORIZON_STAGES), HORIZON_STAGES)
    return env.product_discounts.shortened(shortening ** (1.0 - stage / HORIZON_STAGES))


def follow_curriculum(env: BatchedProductEnv, config: DiscountCurriculum, env_steps: int,
                      total_steps: int) -> float:
    """Put :func:`learning_discounts` after ``env_steps`` of ``total_steps`` in force in ``env``
    (only when they change); returns the horizons' shortening factor now in force (1: the
    product's discounts)."""
    discounts = learning_discounts(env, config.horizon_shortening,
                                   env_steps / (config.horizon_fraction * total_steps))
    if discounts != env.discounts:
        env.set_discounts(discounts)
    return (1.0 - discounts.gamma_c) / (1.0 - env.product_discounts.gamma_c)


@dataclass
class Rollout:
    """``T`` steps of ``N`` plays; every field has shape ``[T, N]``.

    ``next_state`` is the true successor, also where the episode was truncated after the step
    (``truncated``) or ended in a dead state (``terminated``, see ``restart_dead`` of
    :class:`~deepcsrl.envs.batched.BatchedProductEnv`); ``greedy`` says whether the action taken
    was the greedy one; ``repeated`` whether it continued its player's exploratory run
    (εz-greedy; all False without it).
    """

    state: torch.Tensor
    action: torch.Tensor
    greedy: torch.Tensor
    repeated: torch.Tensor
    reward: torch.Tensor
    discount: torch.Tensor
    next_state: torch.Tensor
    truncated: torch.Tensor
    terminated: torch.Tensor

    @property
    def ended(self) -> torch.Tensor:
        """``bool [T, N]``: the play restarted after the step (truncated or terminated): a
        return must not run on into the next step."""
        return self.truncated | self.terminated


def zeta_weights(mu: float, longest: int) -> torch.Tensor:
    """``float64 [longest]``: P(n) ∝ n^(−μ) for run lengths n = 1 … ``longest`` (a zeta
    distribution cut at ``longest``; mean ~3.2 moves for μ = 2 and ``longest`` = 100)."""
    return torch.arange(1, longest + 1, dtype=torch.float64) ** -mu


def draw_from_cdf(cdf: torch.Tensor, uniform: torch.Tensor) -> torch.Tensor:
    """Inverse-CDF draws: ``cdf [K]`` non-decreasing with ``cdf[-1]`` = 1, ``uniform [N]`` in
    [0, 1) → ``int64 [N]`` in 0 … K−1, index k with probability ``cdf[k] − cdf[k−1]``. One
    uniform per draw and a binary search, where ``torch.multinomial`` draws an exponential per
    category (a 128-category row per play and step was half of εz-greedy acting's time)."""
    return torch.searchsorted(cdf, uniform, right=True).clamp_(max=len(cdf) - 1)


def uniform_available(mask: torch.Tensor, race: torch.Tensor) -> torch.Tensor:
    """One available action per row, uniformly: ``mask [N, A]`` (every row has one) and
    ``race [N, A]`` of independent Exp(1) draws → ``int64 [N]``. An exponential race
    (Gumbel-max): the argmax of ``mask / race``. It is how ``torch.multinomial(mask, 1)`` draws,
    without multinomial's input checks (two reductions and host syncs per call: three quarters
    of its time at 64 plays), and its draws can be made ahead for a whole rollout."""
    return torch.argmax(mask / race, dim=-1)  # bool / float: promoted inside the one op


@torch.inference_mode()  # ~14% less acting time than no_grad (its tensors never need grad)
def epsilon_greedy_rollout(env: BatchedProductEnv, q_values: Callable[[torch.Tensor], torch.Tensor],
                           epsilon: float, steps: int, dtype: torch.dtype,
                           repeat_mu: float = 0.0) -> Rollout:
    """Every play takes ``steps`` steps; at each, whoever owns the state acts greedily on
    ``q_values(states) [N, A*]`` (argmax for the controller, argmin for the environment; a
    :class:`QTable` has them per state already) or, with
    probability ε, uniformly among the available actions. ``dtype`` is that of the random draws
    (it fixes how the generator is consumed, so a learner's runs stay reproducible).

    Every random number of the rollout — the players' and the environment's
    (:meth:`~deepcsrl.envs.batched.BatchedProductEnv.draw`) — is drawn at its start, a few calls
    of ``T`` steps each instead of a few per step (per-call cost dominates at these sizes:
    adversary's acting 1.4× faster). The generator's state between rollouts is all a checkpoint
    needs, and a one-step rollout (tabular's) consumes it as one step of plain play did.

    With ``repeat_mu`` μ > 1, εz-greedy (Dabney et al., ICLR 2021, "Temporally-extended
    ε-greedy exploration"): an exploratory action is repeated for n of its player's own moves,
    n drawn from P(n) ∝ n^(−μ) up to ``steps``, as long as it stays available; while a play's
    run lasts, the other player of that play acts greedily (so a run's return is that of the
    repeated action against the greedy opponent). Runs end with the rollout. A repeated action
    can reach states one-step ε-greedy visits only by chance (a wait of many moves, a walk across
    the grid). With μ = 0 (off) the generator is consumed exactly as plain ε-greedy.
    """
    N, A, device, generator = env.num_envs, env.num_actions, env.device, env.generator
    columns: dict[str, list[torch.Tensor]] = {name: [] for name in Rollout.__dataclass_fields__}
    # the rollout's random numbers, in the order one step would draw them
    races = torch.empty(steps, N, A, dtype=dtype, device=device).exponential_(
        1.0, generator=generator)  # [T, N, A*]: uniform_available's
    explores = torch.rand(steps, N, generator=generator, device=device, dtype=dtype) < epsilon
    repeating = repeat_mu > 0
    if repeating:
        weights = zeta_weights(repeat_mu, steps)
        lengths_cdf = (weights.cumsum(0) / weights.sum()).to(device=device, dtype=dtype)
        run_lengths = draw_from_cdf(lengths_cdf, torch.rand(
            steps * N, generator=generator, device=device, dtype=dtype)).view(steps, N)
        run_action = torch.zeros(N, dtype=torch.int64, device=device)
        run_owner = torch.zeros(N, dtype=torch.int64, device=device)
        run_left = torch.zeros(N, dtype=torch.int64, device=device)  # owner's moves still to go
    env_draws = env.draw(steps)
    for t in range(steps):
        state = env.state
        mask = env.action_mask.index_select(0, state)  # [N, A*]
        owner = env.owner.index_select(0, state)
        greedy = (q_values.greedy.index_select(0, state) if isinstance(q_values, QTable)
                  else greedy_actions(q_values(state), mask, owner,
                                      env.tie_rank.index_select(0, state)))
        random = uniform_available(mask, races[t])
        explore = explores[t]
        if repeating:
            active = run_left > 0
            mine = active & (run_owner == owner)  # this play's run is the mover's own
            repeated = mine & mask.gather(1, run_action[:, None])[:, 0]  # ... and can go on
            # a run whose action is unavailable ends; while the other player's run lasts, the
            # mover plays greedily
            busy = repeated | (active ^ mine)  # mine implies active: ^ is active & ~mine
            start = explore > busy  # explore & ~busy in one op
            run_action = torch.where(start, random, run_action)
            run_owner = torch.where(start, owner, run_owner)
            run_left = torch.where(start, run_lengths[t],  # n − 1 moves still to go
                                   (run_left - repeated.long()).mul_(busy))  # 0 where none goes on
            action = torch.where(repeated | start, run_action, greedy)
        else:
            repeated = torch.zeros_like(explore)
            action = torch.where(explore, random, greedy)
        step = env.step(action, check=False, draws=env_draws[t])
        for name, value in (("state", state), ("action", action), ("greedy", greedy),
                            ("repeated", repeated), ("reward", step.reward),
                            ("discount", step.discount), ("next_state", step.next_state),
                            ("truncated", step.truncated), ("terminated", step.terminated)):
            columns[name].append(value)
    played = {name: torch.stack(values) for name, values in columns.items()}
    played["greedy"] = played["action"] == played["greedy"]  # one comparison, not T
    return Rollout(**played)
