"""Everything built from a Hydra config: the game, the automaton, the discounts, the optimum's
bounds; and the tables both commands report (values per grid cell, whether the configured
discounts' strategy is optimal).

Core packages never import this module.
"""

from __future__ import annotations

import logging
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from deepcsrl.errors import DeepCSRLError
from deepcsrl.exact import OptimumBounds, optimum_bounds
from deepcsrl.exact.cache import OptimumCache
from deepcsrl.exact.mdp import check_backend
from deepcsrl.games import GridGame, adversary_family_map, adversary_game, load_map, robust_game
from deepcsrl.games.grid import OBSTACLE
from deepcsrl.logic import Translation, translate_with_candidates
from deepcsrl.product import Discounts, ProductGame, build_product

log = logging.getLogger(__name__)


class ConfigError(DeepCSRLError, ValueError):
    """A config that names something that does not exist or cannot work together."""


@dataclass(frozen=True)
class Setup:
    """The model-side objects of an experiment, and how the exact module solves
    (``exact_backend``, one of :data:`deepcsrl.exact.mdp.BACKENDS`)."""

    grid: GridGame
    translation: Translation
    discounts: Discounts
    max_product_states: int
    exact_backend: str = "auto"

    @property
    def game(self):
        return self.grid.game

    @property
    def automaton(self):
        return self.translation.automaton


def run_or_exit(command: str, work, cfg, run_dir):
    """``work(cfg, run_dir)``; bad input (any :class:`DeepCSRLError`) ends the program with exit
    status 2 and one line naming the problem instead of a traceback, and removes the run dir if
    it holds nothing but what Hydra wrote into it for this failed start."""
    try:
        return work(cfg, run_dir)
    except DeepCSRLError as error:
        print(f"{command}: {error}", file=sys.stderr)
        run_dir = Path(run_dir)
        logging.shutdown()  # close Hydra's log file before removing it
        if run_dir.is_dir() and all(p.name == ".hydra" or p.suffix == ".log"
                                    for p in run_dir.iterdir()):
            shutil.rmtree(run_dir, ignore_errors=True)
        sys.exit(2)


def _cell(game_cfg: DictConfig, key: str) -> tuple[int, int]:
    value = game_cfg.get(key)
    if not (OmegaConf.is_list(value) and len(value) == 2
            and all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
        raise ConfigError(f"game.{key} must be a cell [row, column], got {value!r}")
    return tuple(value)


def build_grid_game(game_cfg: DictConfig) -> GridGame:
    """The grid game a ``game/`` config describes."""
    dynamics = game_cfg.get("dynamics")
    if game_cfg.get("map") == "adversary_family":
        if game_cfg.get("size") is None:
            raise ConfigError("game.map=adversary_family needs game.size (the N of N x N)")
        grid_map = adversary_family_map(int(game_cfg.size))
    else:
        grid_map = load_map(game_cfg.map)
    if dynamics == "robust":
        return robust_game(grid_map, _cell(game_cfg, "start"))
    if dynamics == "adversary":
        if game_cfg.get("adversary_start") is None:
            raise ConfigError("game.dynamics=adversary needs game.adversary_start")
        return adversary_game(grid_map, _cell(game_cfg, "start"),
                              _cell(game_cfg, "adversary_start"))
    raise ConfigError(f"unknown game.dynamics {dynamics!r}; use 'robust' or 'adversary'")


def discounts_from(cfg: DictConfig) -> Discounts:
    d = cfg.discounts
    return Discounts(float(d.gamma_c), float(d.gamma_b), float(d.gamma))


def build_setup(cfg: DictConfig) -> Setup:
    backend = str(OmegaConf.select(cfg, "exact.backend", default="auto"))
    try:
        check_backend(backend)
    except DeepCSRLError as error:
        raise ConfigError(str(error)) from None
    grid = build_grid_game(cfg.game)
    timeout = cfg.automaton.get("timeout_s")
    translation = translate_with_candidates(str(cfg.spec.formula),
                                            max_states=int(cfg.automaton.max_states),
                                            timeout_s=None if timeout is None else float(timeout))
    return Setup(grid, translation, discounts_from(cfg), int(cfg.product.max_states), backend)


def discount_schedule(cfg: DictConfig) -> list[Discounts]:
    """The configured discounts, then each tighter setting of ``solve.tighter_discounts``."""
    first = discounts_from(cfg)
    schedule = [first]
    for triple in cfg.solve.get("tighter_discounts", []):
        candidate = Discounts(*(float(x) for x in triple))
        if candidate.gamma > first.gamma:
            schedule.append(candidate)
    return schedule


def grid_indices(grid: GridGame, product: ProductGame, dra_state: int | None = None,
                 copy: int = 0) -> list[list[int | None]]:
    """rows × cols table of product state indices with the robot in each cell, the DRA in
    ``dra_state`` (default initial), the given copy, and (adversary game) the adversary at its
    start cell. ``None`` for obstacles and states outside the product."""
    q = product.automaton.initial if dra_state is None else dra_state
    adversary = (tuple(grid.adversary_cell[grid.game.start]) if grid.dynamics == "adversary"
                 else None)
    table = []
    for r in range(grid.map.rows):
        row = []
        for c in range(grid.map.cols):
            p = (-1 if grid.map.kinds[r][c] == OBSTACLE
                 else product.encode(grid.state((r, c), adversary), q, copy))
            row.append(None if p < 0 else int(p))
        table.append(row)
    return table


def evaluated_states(grid: GridGame, product: ProductGame) -> np.ndarray:
    """The product states an evaluation reports: the start and :func:`grid_indices`' cells,
    ``int64 [n]`` sorted (what a training run certifies, restricted to what they reach)."""
    cells = [p for row in grid_indices(grid, product) for p in row if p is not None]
    return np.unique(np.array([product.start, *cells], dtype=np.int64))


def grid_table(grid: GridGame, product: ProductGame, values: np.ndarray,
               dra_state: int | None = None, copy: int = 0) -> list[list[float | None]]:
    """:func:`grid_indices`' table of ``values``: ``None`` for obstacles, states outside the
    product and non-finite values."""
    return [[None if p is None or not np.isfinite(values[p]) else float(values[p]) for p in row]
            for row in grid_indices(grid, product, dra_state, copy)]


def grid_mean(table) -> float:
    """Mean over the cells of a :func:`grid_table` (None cells left out); nan without cells."""
    values = [v for row in table for v in row if v is not None]
    return float(np.mean(values)) if values else float("nan")


def configured_discounts_check(grid: GridGame, bounds, tolerance: float) -> dict:
    """Is the discounted-optimal strategy at the configured (first) discounts optimal, at the
    start, on every cell of the grid table, and at every state? And its grid mean as a share of
    the optimum's (``grid_mean_ratio``: the most a learner converging to it can reach there).
    Learning with these discounts only makes sense where it is optimal where a run is judged."""
    product = bounds.product
    certified = bounds.attempts[0].lower  # certified probability of that strategy
    real = ~product.is_dummy
    gap = float(np.nanmax(bounds.upper[real] - certified[real]))
    cells = [(c, u) for row_c, row_u in zip(grid_table(grid, product, certified),
                                             grid_table(grid, product, bounds.upper))
             for c, u in zip(row_c, row_u) if c is not None]
    grid_gap = max((u - c for c, u in cells), default=0.0)
    # what a run is judged by: its grid mean against the optimum's (lower bounds, as evaluated)
    optimum_mean = grid_mean(grid_table(grid, product, bounds.lower))
    ratio = (grid_mean(grid_table(grid, product, certified)) / optimum_mean
             if optimum_mean > 0 else float("nan"))  # nan > 0 is False: no grid
    return {"at_start": bool(bounds.upper[product.start] - certified[product.start] <= tolerance),
            "on_grid": bool(grid_gap <= tolerance), "everywhere": bool(gap <= tolerance),
            "max_gap": gap, "max_grid_gap": float(grid_gap),
            "grid_mean_ratio": float(ratio) if np.isfinite(ratio) else None}  # None: no grid


def optimum(cfg: DictConfig, setup: Setup) -> OptimumBounds:
    """Certified bounds on the optimum of the configured experiment (``solve.*`` options): the
    configured discounts first, then each tighter setting, until the bounds meet. Shows progress
    per discount setting (a bar on a terminal, log lines elsewhere): a large product takes
    minutes, and the exact module logs each strategy-iteration round of a long solve. Read from
    ``solve.cache_dir`` when these inputs were solved before (:mod:`deepcsrl.exact.cache`)."""
    from deepcsrl.run.progress import Progress

    schedule = discount_schedule(cfg)
    tolerance = float(cfg.solve.tolerance)
    folder = cache_dir(cfg)
    cache = OptimumCache(folder) if folder is not None else None
    if cache is not None:
        path = cache.path(setup.game, setup.automaton, schedule, tolerance)
        if path.exists():
            product = build_product(setup.game, setup.automaton, schedule[0],
                                    max_states=setup.max_product_states)
            bounds = cache.load(path, product)
            if bounds is not None:
                log.info("exact optimum read from the cache %s (solved before in %.1f s)", path,
                         sum(a.seconds for a in bounds.attempts))
                return bounds
    log.info("solving for the exact optimum (up to %d discount settings)", len(schedule))
    progress = Progress(len(schedule), every_s=0.0, unit="discount settings")
    done = []

    def report(attempt) -> None:
        done.append(attempt)  # one bar step (or log line) per discount setting
        progress.update(len(done), discounts=attempt.discounts.as_tuple(),
                        seconds=f"{attempt.seconds:.1f}", bounds_gap=f"{attempt.gap:.2e}",
                        upper_bound=attempt.upper_by)

    try:
        bounds = optimum_bounds(setup.game, setup.automaton, schedule,
                                max_states=setup.max_product_states, tolerance=tolerance,
                                on_attempt=report, backend=setup.exact_backend)
    finally:
        progress.close()
    if cache is not None:
        cache.save(path, bounds)
    return bounds


def cache_dir(cfg: DictConfig) -> Path | None:
    """``solve.cache_dir`` with ``~`` expanded; None (no cache) when it is null or empty."""
    folder = cfg.solve.get("cache_dir")
    return Path(str(folder)).expanduser() if folder else None
