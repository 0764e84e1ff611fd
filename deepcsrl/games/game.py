"""Labeled turn-based two-player stochastic games (paper Definition 1) held as arrays.

Transitions are padded: action ``a`` in state ``s`` leads to ``successors[s, a, j]`` with
probability ``probabilities[s, a, j]`` for ``j < K`` (``K`` the largest branching; unused slots have
probability 0 and successor 0). This is the layout batched environments gather from; the exact
solver turns it into sparse matrices.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from deepcsrl.errors import DeepCSRLError

CONTROLLER, ENVIRONMENT = 0, 1
"""Values of :attr:`StochasticGame.owner`."""

PROBABILITY_TOLERANCE = 1e-9


class GameError(DeepCSRLError, ValueError):
    """A game that violates Definition 1 (names the state and action) or a bad map."""


@dataclass(frozen=True, eq=False)
class StochasticGame:
    """A labeled turn-based stochastic game.

    Attributes:
        aps: sorted atomic propositions; bit ``j`` of a label is ``aps[j]``.
        owner: ``int8 [S]``, :data:`CONTROLLER` or :data:`ENVIRONMENT`.
        action_mask: ``bool [S, A]``, the actions available in each state.
        successors: ``int64 [S, A, K]``, successor states (padding: 0).
        probabilities: ``float64 [S, A, K]``, their probabilities (padding and unavailable: 0).
        labels: ``int64 [S]``, label bitmask of each state.
        start: the initial state ``s0``.
        action_names: names of the ``A`` action indices at controller states (for printing).
        environment_action_names: the same at environment states (default: ``action_names``).
        state_names: optional names of the states, for messages.
    """

    aps: tuple[str, ...]
    owner: np.ndarray
    action_mask: np.ndarray
    successors: np.ndarray
    probabilities: np.ndarray
    labels: np.ndarray
    start: int = 0
    action_names: tuple[str, ...] = ()
    environment_action_names: tuple[str, ...] = ()
    state_names: Sequence[str] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "owner", np.asarray(self.owner, dtype=np.int8))
        set_(self, "action_mask", np.asarray(self.action_mask, dtype=bool))
        set_(self, "successors", np.asarray(self.successors, dtype=np.int64))
        set_(self, "probabilities", np.asarray(self.probabilities, dtype=np.float64))
        set_(self, "labels", np.asarray(self.labels, dtype=np.int64))
        if not self.action_names:
            set_(self, "action_names", tuple(str(a) for a in range(self.action_mask.shape[1])))
        if not self.environment_action_names:
            set_(self, "environment_action_names", tuple(self.action_names))
        self._validate()
        for array in (self.owner, self.action_mask, self.successors, self.probabilities,
                      self.labels):
            array.setflags(write=False)

    def _validate(self) -> None:
        if tuple(sorted(set(self.aps))) != tuple(self.aps):
            raise GameError(f"propositions must be sorted and distinct, got {list(self.aps)}")
        S = self.owner.shape[0]
        if S == 0:
            raise GameError("a game needs at least one state")
        if self.action_mask.ndim != 2 or self.action_mask.shape[0] != S:
            raise GameError(f"action_mask must have shape [S={S}, A], got {self.action_mask.shape}")
        A = self.action_mask.shape[1]
        if self.successors.ndim != 3 or self.successors.shape[:2] != (S, A):
            raise GameError(f"successors must have shape [{S}, {A}, K], "
                            f"got {self.successors.shape}")
        if self.probabilities.shape != self.successors.shape:
            raise GameError("probabilities and successors must have the same shape")
        if self.labels.shape != (S,):
            raise GameError(f"labels must have shape [{S}], got {self.labels.shape}")
        if len(self.action_names) != A or len(self.environment_action_names) != A:
            raise GameError(f"need {A} action names for each player")
        if not np.isin(self.owner, (CONTROLLER, ENVIRONMENT)).all():
            s = int(np.flatnonzero(~np.isin(self.owner, (CONTROLLER, ENVIRONMENT)))[0])
            raise GameError(f"state {self.name(s)}: owner must be 0 (controller) or 1 "
                            "(environment)")
        no_action = ~self.action_mask.any(axis=1)
        if no_action.any():
            raise GameError(f"state {self.name(int(np.flatnonzero(no_action)[0]))} has no action")
        if (self.probabilities < 0).any():
            s, a, _ = np.argwhere(self.probabilities < 0)[0]
            raise GameError(f"state {self.name(s)}, action {self.action_name(s, a)}: "
                            "negative probability")
        total = self.probabilities.sum(axis=2)
        wrong = self.action_mask & (np.abs(total - 1) > PROBABILITY_TOLERANCE)
        if wrong.any():
            s, a = np.argwhere(wrong)[0]
            raise GameError(f"state {self.name(s)}, action {self.action_name(s, a)}: probabilities "
                            f"sum to {total[s, a]:.12g}, not 1")
        stray = ~self.action_mask & (total > 0)
        if stray.any():
            s, a = np.argwhere(stray)[0]
            raise GameError(f"state {self.name(s)}, action {self.action_name(s, a)}: unavailable "
                            "action with probabilities")
        used = self.probabilities > 0
        if (used & ((self.successors < 0) | (self.successors >= S))).any():
            s, a, _ = np.argwhere(used & ((self.successors < 0) | (self.successors >= S)))[0]
            raise GameError(f"state {self.name(s)}, action {self.action_name(s, a)}: successor "
                            f"outside [0, {S})")
        if (self.labels < 0).any() or (self.labels >= 2 ** len(self.aps)).any():
            s = int(np.flatnonzero((self.labels < 0) | (self.labels >= 2 ** len(self.aps)))[0])
            raise GameError(f"state {self.name(s)}: label {self.labels[s]} uses propositions "
                            f"beyond {list(self.aps)}")
        if not 0 <= self.start < S:
            raise GameError(f"start state {self.start} outside [0, {S})")

    # sizes -------------------------------------------------------------------------------------
    @property
    def num_states(self) -> int:
        return int(self.owner.shape[0])

    @property
    def num_actions(self) -> int:
        return int(self.action_mask.shape[1])

    @property
    def max_branching(self) -> int:
        return int(self.successors.shape[2])

    # names -------------------------------------------------------------------------------------
    def name(self, state: int) -> str:
        state = int(state)
        if self.state_names is not None:
            return f"{state} ({self.state_names[state]})"
        return str(state)

    def action_name(self, state: int, action: int) -> str:
        if self.owner[state] == CONTROLLER:
            return self.action_names[action]
        return self.environment_action_names[action]

    def label_set(self, state: int) -> frozenset[str]:
        label = int(self.labels[state])
        return frozenset(ap for j, ap in enumerate(self.aps) if label >> j & 1)


def game_from_transitions(
    aps: Sequence[str],
    owner: Sequence[int],
    transitions: dict[tuple[int, int], dict[int, float]],
    labels: Sequence[Sequence[str]],
    start: int = 0,
    action_names: Sequence[str] = (),
    environment_action_names: Sequence[str] = (),
    state_names: Sequence[str] | None = None,
) -> StochasticGame:
    """Build a game from a readable description.

    Args:
        aps: the propositions (any order; they are sorted).
        owner: per state, :data:`CONTROLLER` or :data:`ENVIRONMENT`.
        transitions: ``{(state, action): {successor: probability}}``.
        labels: per state, the propositions that hold.
        action_names: names of action indices ``0..A-1`` (default: their numbers).

    Raises:
        GameError: a label uses an unknown proposition, or the game violates Definition 1.
    """
    aps = tuple(sorted(set(aps)))
    S = len(owner)
    A = max([a for _, a in transitions] + [len(action_names) - 1]) + 1
    K = max([len(d) for d in transitions.values()] + [1])
    mask = np.zeros((S, A), dtype=bool)
    successors = np.zeros((S, A, K), dtype=np.int64)
    probabilities = np.zeros((S, A, K))
    for (s, a), distribution in transitions.items():
        if not 0 <= s < S:
            raise GameError(f"transition from unknown state {s} (the game has {S} states)")
        mask[s, a] = True
        for j, (target, p) in enumerate(sorted(distribution.items())):
            successors[s, a, j], probabilities[s, a, j] = target, p
    label_masks = np.zeros(S, dtype=np.int64)
    for s, props in enumerate(labels):
        for prop in props:
            if prop not in aps:
                raise GameError(f"state {s}: unknown proposition {prop!r} (known: {list(aps)})")
            label_masks[s] |= 1 << aps.index(prop)
    def padded(names):
        return tuple(names) + tuple(str(a) for a in range(len(names), A))

    return StochasticGame(aps, np.asarray(owner), mask, successors, probabilities, label_masks,
                          start, padded(action_names),
                          padded(environment_action_names or action_names), state_names)
