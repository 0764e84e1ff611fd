"""Optimum bounds cached on disk, keyed by the content of everything they depend on.

The exact optimum of a large product takes minutes (N = 20: ~8 min) and is the same every time
the same game, automaton, discount schedule and tolerance are solved, so ``solve`` and ``train``
share one file per content key under a cache folder (``solve.cache_dir``, by default
``~/.cache/deepcsrl``). The key hashes the game's and automaton's arrays byte for byte (not
their names or file paths), the schedule, the tolerance and :data:`CACHE_FORMAT`; change any of
them and the key changes, so a stale file is never read. A file that cannot be read is reported
and solved afresh, never trusted and never fatal.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from deepcsrl.exact.certify import BoundsAttempt, OptimumBounds
from deepcsrl.exact.discounted import DiscountedSolution
from deepcsrl.games.game import StochasticGame
from deepcsrl.io import write_atomic
from deepcsrl.logic.automaton import RabinAutomaton
from deepcsrl.product import Discounts, ProductGame

log = logging.getLogger(__name__)

CACHE_FORMAT = 2  # 2: attempts record how their upper bound was found (upper_by)
"""Part of every key: bump it when the solver can give different bounds for the same inputs."""

_SOLUTION_FIELDS = ("values", "q_values", "strategy", "iterations", "residual", "seconds")


def bounds_key(game: StochasticGame, automaton: RabinAutomaton, schedule: Sequence[Discounts],
               tolerance: float) -> str:
    """Hex digest of the inputs of :func:`~deepcsrl.exact.optimum_bounds` (32 characters)."""
    digest = hashlib.sha256(f"deepcsrl optimum bounds, format {CACHE_FORMAT}\n".encode())

    def add(name: str, value) -> None:
        if isinstance(value, np.ndarray):
            value = np.ascontiguousarray(value)
            digest.update(f"{name} {value.dtype.str} {value.shape}\n".encode())
            digest.update(value.tobytes())
        else:
            digest.update(f"{name} {value!r}\n".encode())

    for name in ("owner", "action_mask", "successors", "probabilities", "labels"):
        add(f"game.{name}", np.asarray(getattr(game, name)))
    add("game.aps", tuple(game.aps))
    add("game.start", int(game.start))
    for name in ("delta", "fin", "inf"):
        add(f"automaton.{name}", np.asarray(getattr(automaton, name)))
    add("automaton.aps", tuple(automaton.aps))
    add("automaton.initial", int(automaton.initial))
    add("schedule", [tuple(float(x) for x in d.as_tuple()) for d in schedule])
    add("tolerance", float(tolerance))
    return digest.hexdigest()[:32]


def save_bounds(path: str | Path, bounds: OptimumBounds) -> Path:
    """Write ``bounds`` atomically as ``.npz`` (without the product: it is rebuilt on loading)."""
    arrays: dict[str, np.ndarray] = {
        "lower": bounds.lower, "upper": bounds.upper,
        "certified_by": np.array(bounds.certified_by.as_tuple() if bounds.certified_by else []),
        "attempts": np.array(len(bounds.attempts)),
    }
    for i, attempt in enumerate(bounds.attempts):
        arrays[f"{i}.discounts"] = np.array(attempt.discounts.as_tuple())
        arrays[f"{i}.lower"], arrays[f"{i}.upper"] = attempt.lower, attempt.upper
        arrays[f"{i}.seconds"] = np.array(attempt.seconds)
        arrays[f"{i}.upper_by"] = np.array(attempt.upper_by)
        for name in _SOLUTION_FIELDS:
            arrays[f"{i}.solution.{name}"] = np.asarray(getattr(attempt.solution, name))

    def write(temporary: str) -> None:
        with open(temporary, "wb") as file:  # a file object: savez would append ".npz"
            np.savez(file, **arrays)

    return write_atomic(path, write)


def load_bounds(path: str | Path, product: ProductGame) -> OptimumBounds:
    """Read bounds written by :func:`save_bounds`; ``product`` is the product at the first
    attempt's discounts. Raises ``ValueError`` (or ``OSError``) for a file that does not fit."""
    with np.load(path, allow_pickle=False) as saved:
        attempts = []
        for i in range(int(saved["attempts"])):
            fields = {name: saved[f"{i}.solution.{name}"] for name in _SOLUTION_FIELDS}
            solution = DiscountedSolution(**{  # scalars back as Python numbers
                name: value.item() if value.ndim == 0 else value for name, value in fields.items()})
            attempts.append(BoundsAttempt(Discounts(*saved[f"{i}.discounts"].tolist()), solution,
                                          saved[f"{i}.lower"], saved[f"{i}.upper"],
                                          float(saved[f"{i}.seconds"]),
                                          str(saved[f"{i}.upper_by"])))
        certified_by = saved["certified_by"].tolist()
        bounds = OptimumBounds(product, saved["lower"], saved["upper"], attempts,
                               Discounts(*certified_by) if certified_by else None, str(path))
    if not attempts or attempts[0].discounts != product.discounts:
        raise ValueError("its first discounts are not the product's")
    if bounds.lower.shape != (product.num_states,):
        raise ValueError(f"it holds {bounds.lower.shape[0]} states, the product has "
                         f"{product.num_states}")
    return bounds


class OptimumCache:
    """One ``.npz`` file per content key in ``folder / "optimum"``."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder).expanduser() / "optimum"

    def path(self, game: StochasticGame, automaton: RabinAutomaton,
             schedule: Sequence[Discounts], tolerance: float) -> Path:
        return self.folder / f"{bounds_key(game, automaton, schedule, tolerance)}.npz"

    def load(self, path: Path, product: ProductGame) -> OptimumBounds | None:
        """The bounds in ``path``, or None when there are none or they cannot be read (then
        the file is named in a warning and solved afresh)."""
        if not path.exists():
            return None
        try:
            return load_bounds(path, product)
        except (OSError, ValueError, KeyError, TypeError) as error:
            log.warning("cached optimum %s is unreadable (%s); solving again", path, error)
            return None

    def save(self, path: Path, bounds: OptimumBounds) -> None:
        try:
            save_bounds(path, bounds)
        except OSError as error:  # a read-only or full disk costs the next run a solve, no more
            log.warning("could not write the optimum to the cache %s: %s", path, error)
