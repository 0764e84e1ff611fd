"""A batched, on-device simulator of the product game: N plays step at once.

The learner sees what a model-free learner may see: the current product state (and its
components: game state, DRA state, copy), whose turn it is, which actions are available, and for
each step the sampled successor with the reward and discount of the step. The reward and discount
come from the automaton, which is known; the transition probabilities stay inside this class.

Everything is a tensor gather on precomputed tables; there is no Python loop per play or per step.
Episodes are truncated after ``max_steps`` steps and reset automatically inside :meth:`step`; a
truncation is not a terminal state (learners bootstrap from ``next_state``). With
``restart_dead`` a play also ends (``terminated``) when it enters a dead state — one whose DRA
state can never earn reward or accept again (:meth:`RabinAutomaton.dead_states`), so it is worth
exactly 0 — and restarts: without it most steps of the case studies' plays are spent in the
rejecting sink of ``G !a`` (adversary: 72% of the steps of the optimal strategy played with 5%
exploration).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from deepcsrl.product import Discounts, ProductGame


def tie_ranks(states: torch.Tensor, num_actions: int) -> torch.Tensor:
    """Each state's fixed order of preference among exactly tied actions: ``int64 [N, A]``, row
    ``n`` a permutation of ``0 … A-1`` (higher wins a tie) drawn by a hash of ``(state, action)``.

    A pure function of the state index, the same on every device, in every run and for every
    caller (learners, certification, ``study_deep.py``), so a tied state's greedy action is one
    memoryless choice — not action 0 everywhere (N, the stall against the top wall, wherever a
    Q-table's initial values or a dead state's zeros tie), nor a fresh coin flip per call.
    ``states`` must be below ``2**31 // num_actions``.
    """
    x = states[:, None] * num_actions + torch.arange(num_actions, device=states.device)
    # the integer hash of Thomas Mueller (a bijection of 32-bit words): every product stays
    # below 2**63, so int64 arithmetic is exact on CPU and GPU alike
    for _ in range(2):
        x = (((x >> 16) ^ x) * 0x45D9F3B) & 0xFFFFFFFF
    x = (x >> 16) ^ x
    return x.argsort(dim=-1).argsort(dim=-1)  # distinct keys: ranks 0 … A-1


def tie_rank_table(num_states: int, num_actions: int, tie_break: str,
                   device: str | torch.device = "cpu") -> torch.Tensor:
    """Every state's preference among exactly tied actions, ``int16 [P, A]`` (higher wins):
    ``first`` the lowest action index (what ``argmax`` returns), ``ranked`` :func:`tie_ranks`."""
    if tie_break == "first":
        descending = torch.arange(num_actions - 1, -1, -1, device=device, dtype=torch.int16)
        return descending.expand(num_states, num_actions)
    if tie_break == "ranked":
        return tie_ranks(torch.arange(num_states, device=device), num_actions).to(torch.int16)
    raise ValueError(f"tie_break={tie_break!r} is not one of ('first', 'ranked')")


@dataclass
class Step:
    """What one :meth:`BatchedProductEnv.step` returns; every field has shape ``[N]``.

    Attributes:
        next_state: the sampled successor of each play (bootstrap from it, even when truncated).
        reward, discount: of the step just taken (float64; ε-switches: 0 and 1).
        truncated: the episode hit ``max_steps``; ``state`` then is a fresh start.
        terminated: ``next_state`` is dead and the env restarts dead plays (``restart_dead``):
            ``state`` is a fresh start; the value of ``next_state`` is 0 (bootstrap 0).
        state: where each play continues: ``next_state``, or the reset state where truncated
            or terminated.
    """

    next_state: torch.Tensor
    reward: torch.Tensor
    discount: torch.Tensor
    truncated: torch.Tensor
    terminated: torch.Tensor
    state: torch.Tensor


@dataclass
class StepDraws:
    """The random numbers of environment steps drawn ahead (:meth:`BatchedProductEnv.draw`), so
    that a rollout of ``T`` steps draws them in two calls instead of ``2 T``: leading shape
    ``[T, N]``; ``draws[t]`` are step ``t``'s (shape ``[N, ...]``).

    Attributes:
        successor: ``float64 [T, N, 1]`` uniforms in [0, 1) that pick each step's successor.
        start: ``int64 [T, N]`` the fresh start each play continues from where its episode ends
            after the step (drawn for every play, used where it ends: no host sync).
    """

    successor: torch.Tensor
    start: torch.Tensor

    def __getitem__(self, t: int) -> StepDraws:
        return StepDraws(self.successor[t], self.start[t])


class BatchedProductEnv:
    """``num_envs`` plays of a product game on ``device``.

    Args:
        product: the k-copy product game.
        num_envs: plays stepped at once.
        max_steps: episode length before truncation (the paper: 1000).
        random_start: start episodes in uniformly random product states that are not ε-dummies
            (the paper starts in random states); otherwise at the product's start state.
        seed: seeds the sampling generator (same seed, same plays on one device).
        restart_dead: end a play when it enters a dead state (:attr:`dead`; ``terminated``)
            and restart it; random starts then avoid dead states (unless every state is dead).
        focus_starts: product states (``int [m]``, e.g. those an evaluation certifies) where a
            share ``focus_share`` of the random starts is drawn uniformly; the rest are drawn
            as without them. A reset the user of a simulator chooses, like ``random_start``.
        focus_share: in ``[0, 1]``; 0 (the default) draws exactly as without ``focus_starts``.
        tie_break: which of exactly tied best actions a learner's greedy choice takes (the
            table :attr:`tie_rank`, :func:`tie_rank_table`): ``first`` (the lowest index) or
            ``ranked`` (a fixed hashed order per state, :func:`tie_ranks`).
    """

    def __init__(self, product: ProductGame, num_envs: int, max_steps: int = 1000,
                 random_start: bool = True, device: str | torch.device = "cpu",
                 seed: int | None = None, restart_dead: bool = False,
                 focus_starts: np.ndarray | None = None, focus_share: float = 0.0,
                 tie_break: str = "first") -> None:
        if num_envs < 1 or max_steps < 1:
            raise ValueError(f"need num_envs >= 1 and max_steps >= 1, got {num_envs}, {max_steps}")
        if not 0.0 <= focus_share <= 1.0:
            raise ValueError(f"focus_share must lie in [0, 1], got {focus_share}")
        if focus_share > 0 and focus_starts is None:
            raise ValueError(f"focus_share={focus_share} needs focus_starts")
        self.device = torch.device(device)
        self.num_envs, self.max_steps, self.random_start = num_envs, max_steps, random_start
        self.num_states, self.num_actions = product.num_states, product.num_actions
        self.num_game_actions = product.num_game_actions
        tensor = lambda a, dtype: torch.tensor(np.asarray(a), dtype=dtype, device=self.device)  # noqa: E731
        # the tables of every (state, action) pair, one row per flat index p·A* + a (a step
        # gathers rows of the pairs it takes: a quarter of 2-D indexing's cost)
        P, A = product.action_mask.shape
        # successors: sample j with cumulative[pair, j-1] <= u < cumulative[pair, j]
        self._successors = tensor(product.successors.reshape(P * A, -1), torch.int64)  # [P·A*, K]
        # closed at 1 from the last real successor on, so that no round-off mass of a
        # distribution summing to 1 ± ε ever falls on a padding slot
        cumulative = np.cumsum(product.probabilities, axis=2)
        K = cumulative.shape[2]
        last = K - 1 - np.argmax((product.probabilities > 0)[..., ::-1], axis=2)  # [P, A*]
        closed = np.arange(K)[None, None, :] >= last[..., None]
        cumulative = np.where(closed, np.where(product.action_mask, 1.0, 0.0)[..., None],
                              cumulative)
        self._cumulative = tensor(cumulative.reshape(P * A, K), torch.float64)  # [P·A*, K]
        # reward and discount of every (state, action), ε-switches included: the product's rule
        self._product = product
        self._reward = torch.empty(P * A, dtype=torch.float64, device=self.device)  # [P·A*]
        self._discount = torch.empty_like(self._reward)
        self.set_discounts(product.discounts)
        # what the learner may read about a state
        self.owner = tensor(product.owner, torch.int64)  # [P], 0 controller, 1 environment
        self.action_mask = tensor(product.action_mask, torch.bool)  # [P, A*]
        # each state's fixed preference among exactly tied actions (greedy_actions)
        self.tie_rank = tie_rank_table(self.num_states, self.num_actions, tie_break,
                                       self.device)  # [P, A*]
        self.game_state = tensor(product.game_state, torch.int64)
        self.dra_state = tensor(product.dra_state, torch.int64)
        self.copy = tensor(product.copy, torch.int64)
        # what the known automaton tells about any state, for counterfactual relabeling: the next
        # DRA state after game state s is read in DRA state q, and the index of every
        # (s, q, copy) (-1 where that combination is not part of the product)
        S, Q, C = product.game.num_states, product.automaton.num_states, product.num_copies
        self.num_pairs = product.num_pairs
        self.automaton_step = tensor(product.next_dra_state, torch.int64)  # [S, Q]
        s, q, c = np.meshgrid(np.arange(S), np.arange(Q), np.arange(C), indexing="ij")
        self.product_index = tensor(product.encode(s, q, c), torch.int64)  # [S, Q, C]
        # states worth exactly 0 whatever is played: known from the automaton alone
        self.dead = tensor(product.is_dead, torch.bool)  # [P]
        startable = ~product.is_dummy & ~product.is_dead
        self.restart_dead = bool(restart_dead)
        self._restarts_at = self.dead & self.restart_dead  # [P]: a play entering it restarts
        if not (self.restart_dead and startable.any()):
            startable = ~product.is_dummy
        self._starts = tensor(np.flatnonzero(startable), torch.int64)
        self._fixed_start = int(product.start)
        self.focus_share = float(focus_share)
        if self.focus_share > 0:
            focus = np.asarray(focus_starts, dtype=np.int64).reshape(-1)
            if focus.size == 0 or focus.min() < 0 or focus.max() >= self.num_states:
                raise ValueError(f"focus_starts must be product states in [0, "
                                 f"{self.num_states}), got {focus_starts!r}")
            if product.is_dummy[focus].any():
                raise ValueError("focus_starts must not hold ε-dummy states")
            self._focus = tensor(focus, torch.int64)
        self.generator = torch.Generator(device=self.device)
        if seed is not None:
            self.generator.manual_seed(int(seed))
        self.state = torch.zeros(num_envs, dtype=torch.int64, device=self.device)
        self.elapsed = torch.zeros(num_envs, dtype=torch.int64, device=self.device)

    @property
    def product_discounts(self) -> Discounts:
        """The discounts the product was built with: those a run is judged by."""
        return self._product.discounts

    def set_discounts(self, discounts: Discounts) -> None:
        """Report every later step's reward and discount under ``discounts`` (the product's rule
        and B and C states; e.g. a learner's discount curriculum). :attr:`discounts` says which
        are in force; the product's own are those the run is judged by."""
        product = self._product.with_discounts(discounts)
        reward, discount = product.reward_discount(np.arange(product.num_states)[:, None],
                                                   np.arange(product.num_actions)[None, :])
        self._reward.copy_(torch.as_tensor(reward).view(-1))
        self._discount.copy_(torch.as_tensor(discount).view(-1))
        self.discounts = discounts

    def reward_discount(self, states: torch.Tensor,
                        actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Reward and discount (float64) of taking ``actions`` in ``states`` (same shapes): known
        from the automaton, as every step reports them."""
        pair = states * self.num_actions + actions
        return self._reward[pair], self._discount[pair]

    def _start_states(self, count: int) -> torch.Tensor:
        if not self.random_start:
            return torch.full((count,), self._fixed_start, dtype=torch.int64, device=self.device)
        pick = torch.randint(len(self._starts), (count,), generator=self.generator,
                             device=self.device)
        starts = self._starts.index_select(0, pick)
        if self.focus_share > 0:  # drawn only then: without a focus the stream is unchanged
            focused = torch.rand(count, generator=self.generator, device=self.device,
                                 dtype=torch.float64) < self.focus_share
            pick = torch.randint(len(self._focus), (count,), generator=self.generator,
                                 device=self.device)
            starts = torch.where(focused, self._focus.index_select(0, pick), starts)
        return starts

    def reset(self) -> torch.Tensor:
        """Start every play afresh; returns the states ``[N]``."""
        self.state = self._start_states(self.num_envs)
        self.elapsed.zero_()
        return self.state

    def draw(self, steps: int) -> StepDraws:
        """The random numbers of the next ``steps`` calls of :meth:`step`, drawn now from
        :attr:`generator` (pass ``draws[t]`` to the ``t``-th). ``draw(1)[0]`` consumes the
        generator exactly as a :meth:`step` without draws does, so the two give the same play."""
        successor = torch.rand(steps, self.num_envs, 1, generator=self.generator,
                               device=self.device, dtype=torch.float64)
        start = self._start_states(steps * self.num_envs).view(steps, self.num_envs)
        return StepDraws(successor, start)

    def step(self, actions: torch.Tensor, check: bool = True,
             draws: StepDraws | None = None) -> Step:
        """Take ``actions [N]`` (they must be available: see :attr:`action_mask`) in every play.

        ``check=False`` skips the availability check, which costs a device-to-host sync.
        ``draws``: this step's random numbers (one step of :meth:`draw`); None draws them now.
        """
        actions = actions.to(device=self.device, dtype=torch.int64)
        state = self.state
        if check and not bool(self.action_mask[state, actions].all()):
            bad = int(torch.nonzero(~self.action_mask[state, actions])[0, 0])
            raise ValueError(f"play {bad}: action {int(actions[bad])} is not available in "
                             f"product state {int(state[bad])}")
        if draws is None:
            draws = self.draw(1)[0]
        pair = torch.add(actions, state, alpha=self.num_actions)  # [N]: the tables' rows
        # how many cumulative probabilities are <= u (the rows are sorted)
        column = torch.searchsorted(self._cumulative.index_select(0, pair), draws.successor,
                                    right=True)  # [N, 1]
        next_state = self._successors.index_select(0, pair).gather(1, column).squeeze(1)
        reward = self._reward.index_select(0, pair)
        discount = self._discount.index_select(0, pair)
        self.elapsed += 1
        truncated = self.elapsed >= self.max_steps
        terminated = self._restarts_at.index_select(0, next_state)
        ended = truncated | terminated
        continuing = torch.where(ended, draws.start, next_state)
        self.elapsed.masked_fill_(ended, 0)
        self.state = continuing
        return Step(next_state, reward, discount, truncated, terminated, continuing)
