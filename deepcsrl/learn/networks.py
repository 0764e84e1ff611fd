"""Q-networks over product states, and the categorical features they read.

A product state is described by categorical features: the game state's features (its index, or
for grid games one feature per coordinate of each agent, optionally with the adversary's
offsets from the robot), the DRA state and the copy. The network
sums one learned embedding per feature, which is exactly a linear layer on the concatenated
one-hot vectors without materialising them, and maps the sum through an MLP to one Q-value per
action of A*.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from deepcsrl.envs.batched import BatchedProductEnv


def one_hot_game_features(num_game_states: int) -> np.ndarray:
    """One feature per game state: its index. ``int64 [S, 1]``."""
    return np.arange(num_game_states, dtype=np.int64)[:, None]


def grid_game_features(robot_cell: np.ndarray, adversary_cell: np.ndarray) -> np.ndarray:
    """Factored features of grid game states: robot row and column, adversary row and column
    (0 where there is no adversary), and which of the states sharing these cells it is (whose turn,
    which move is pending). ``int64 [S, 5]``; the map from states to features is one-to-one, so
    the encoding loses nothing, and grows with rows + columns rather than their product."""
    cells = np.concatenate([robot_cell, adversary_cell + 1], axis=1).astype(np.int64)  # [S, 4]
    _, group = np.unique(cells, axis=0, return_inverse=True)
    group = group.reshape(-1)
    order = np.argsort(group, kind="stable")
    rank = np.empty(len(group), dtype=np.int64)
    first = np.searchsorted(group[order], group[order])  # where each state's group starts
    rank[order] = np.arange(len(group)) - first
    return np.concatenate([cells, rank[:, None]], axis=1)


def relative_grid_features(robot_cell: np.ndarray, adversary_cell: np.ndarray) -> np.ndarray:
    """:func:`grid_game_features` plus the adversary's row and column offsets from the robot
    (``adversary − robot``, shifted to be non-negative; 0 where there is no adversary), so that
    the network reads how far the hunter is directly instead of composing it from four absolute
    coordinates. ``int64 [S, 7]``."""
    present = (adversary_cell >= 0).all(axis=1, keepdims=True)  # [S, 1]
    span = np.maximum(robot_cell.max(axis=0), adversary_cell.max(axis=0)) + 1  # [2] rows, cols
    offset = adversary_cell - robot_cell + span  # in [1, 2·span − 1]
    relative = np.where(present, offset, 0).astype(np.int64)  # [S, 2]
    return np.concatenate([grid_game_features(robot_cell, adversary_cell), relative], axis=1)


def product_features(env: BatchedProductEnv, game_features: np.ndarray) -> torch.Tensor:
    """Features of every product state: game features, DRA state, copy. ``int64 [P, F + 2]``."""
    game = torch.as_tensor(game_features, dtype=torch.int64, device=env.device)
    return torch.cat([game[env.game_state], env.dra_state[:, None], env.copy[:, None]], dim=1)


def product_state_features(env: BatchedProductEnv) -> torch.Tensor:
    """One feature per product state: its index (one embedding per product state, as a table has
    one row; nothing is shared between DRA states or copies). ``int64 [P, 1]``."""
    return torch.arange(env.num_states, device=env.device)[:, None]


class QNetwork(nn.Module):
    """``state [B] → Q [B, A*]``: summed feature embeddings, then ``layers`` ReLU layers
    (defaults: :class:`~deepcsrl.learn.config.DeepConfig`'s ``hidden``, ``layers`` and
    ``layer_norm``).

    Args:
        features: ``int64 [P, F]`` categorical features of every product state (a buffer: it
            travels with the module to the device).
        layer_norm: normalise every hidden pre-activation (``LayerNorm`` before each ReLU, as
            PQN does: Gallici et al., ICLR 2025, who show it stabilises off-policy TD).
    """

    def __init__(self, features: torch.Tensor, num_actions: int, hidden: int = 64,
                 layers: int = 1, layer_norm: bool = False) -> None:
        super().__init__()
        if layers < 1 or hidden < 1:
            raise ValueError(f"need layers >= 1 and hidden >= 1, got {layers}, {hidden}")
        sizes = features.amax(dim=0) + 1  # [F]
        offsets = torch.cumsum(sizes, 0) - sizes
        self.register_buffer("index", features + offsets[None, :])  # rows of one shared table
        self.embedding = nn.EmbeddingBag(int(sizes.sum()), hidden, mode="sum")
        def activation() -> list[nn.Module]:
            return [nn.LayerNorm(hidden), nn.ReLU()] if layer_norm else [nn.ReLU()]

        blocks: list[nn.Module] = []
        for _ in range(layers - 1):
            blocks += [*activation(), nn.Linear(hidden, hidden)]
        blocks += [*activation(), nn.Linear(hidden, num_actions)]
        self.head = nn.Sequential(*blocks)
        self.bias = nn.Parameter(torch.zeros(hidden))

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        # index_select, not self.index[state]: the same rows, at a fraction of advanced
        # indexing's cost per call (three calls per gradient step)
        return self.head(self.embedding(self.index.index_select(0, state)) + self.bias)
