"""Everything built from a Hydra config: the game, the automaton, the product; and the solve
command's work (exact optimum, certified bounds, ``solution.json``, ``strategy.png``).

Core packages never import this module.
"""

from __future__ import annotations

import logging
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from deepcsrl.errors import DeepCSRLError
from deepcsrl.exact import certified_probability, optimum_bounds
from deepcsrl.games import GridGame, adversary_family_map, adversary_game, load_map, robust_game
from deepcsrl.games.grid import OBSTACLE
from deepcsrl.io import write_json
from deepcsrl.logic import Translation, translate_with_candidates
from deepcsrl.product import Discounts, ProductGame

log = logging.getLogger(__name__)


class ConfigError(DeepCSRLError, ValueError):
    """A config that names something that does not exist or cannot work together."""


@dataclass(frozen=True)
class Setup:
    """The model-side objects of an experiment."""

    grid: GridGame
    translation: Translation
    discounts: Discounts
    max_product_states: int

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
    grid = build_grid_game(cfg.game)
    timeout = cfg.automaton.get("timeout_s")
    translation = translate_with_candidates(str(cfg.spec.formula),
                                            max_states=int(cfg.automaton.max_states),
                                            timeout_s=None if timeout is None else float(timeout))
    return Setup(grid, translation, discounts_from(cfg), int(cfg.product.max_states))


def discount_schedule(cfg: DictConfig) -> list[Discounts]:
    """The configured discounts, then each tighter setting of ``solve.tighter_discounts``."""
    first = discounts_from(cfg)
    schedule = [first]
    for triple in cfg.solve.get("tighter_discounts", []):
        candidate = Discounts(*(float(x) for x in triple))
        if candidate.gamma > first.gamma:
            schedule.append(candidate)
    return schedule


def grid_table(grid: GridGame, product: ProductGame, values: np.ndarray,
               dra_state: int | None = None, copy: int = 0) -> list[list[float | None]]:
    """rows × cols table of ``values`` with the robot in each cell, the DRA in ``dra_state``
    (default initial), the given copy, and (adversary game) the adversary at its start cell.
    ``None`` for obstacles and states outside the product."""
    q = product.automaton.initial if dra_state is None else dra_state
    adversary = (tuple(grid.adversary_cell[grid.game.start]) if grid.dynamics == "adversary"
                 else None)
    table = []
    for r in range(grid.map.rows):
        row = []
        for c in range(grid.map.cols):
            if grid.map.kinds[r][c] == OBSTACLE:
                row.append(None)
                continue
            p = product.encode(grid.state((r, c), adversary), q, copy)
            row.append(None if p < 0 or not np.isfinite(values[p]) else float(values[p]))
        table.append(row)
    return table


def configured_discounts_check(grid: GridGame, bounds, tolerance: float) -> dict:
    """Is the discounted-optimal strategy at the configured (first) discounts optimal, at the
    start, on every cell of the grid table, and at every state? Learning with these discounts
    only makes sense where it is: a learner converging to that strategy is judged there."""
    product = bounds.product
    certified = bounds.attempts[0].lower  # certified probability of that strategy
    real = ~product.is_dummy
    gap = float(np.nanmax(bounds.upper[real] - certified[real]))
    cells = [(c, u) for row_c, row_u in zip(grid_table(grid, product, certified),
                                             grid_table(grid, product, bounds.upper))
             for c, u in zip(row_c, row_u) if c is not None]
    grid_gap = max((u - c for c, u in cells), default=0.0)
    return {"at_start": bool(bounds.upper[product.start] - certified[product.start] <= tolerance),
            "on_grid": bool(grid_gap <= tolerance), "everywhere": bool(gap <= tolerance),
            "max_gap": gap, "max_grid_gap": float(grid_gap)}


def solve(cfg: DictConfig, out_dir: str | Path) -> dict:
    """Solve the configured experiment exactly; write ``solution.json`` and ``strategy.png``.

    Returns the summary that was written.
    """
    from deepcsrl.viz import plot_grid_strategy  # matplotlib only where pictures are made

    started = time.perf_counter()
    out_dir = Path(out_dir)
    setup = build_setup(cfg)
    built = time.perf_counter()
    bounds = optimum_bounds(setup.game, setup.automaton, discount_schedule(cfg),
                            max_states=setup.max_product_states,
                            tolerance=float(cfg.solve.tolerance))
    product = bounds.product
    first = bounds.attempts[0]
    # which strategy to show: the one of the first attempt that certified, else the last
    shown = next((a for a in bounds.attempts if a.gap <= float(cfg.solve.tolerance)),
                 bounds.attempts[-1])
    start = product.start
    summary = {
        "experiment": {"game": OmegaConf.to_container(cfg.game), "formula": str(cfg.spec.formula)},
        "automaton": {
            "states": setup.automaton.num_states,
            "pairs": setup.automaton.num_pairs,
            "chosen": setup.translation.chosen,
            "candidates": [{"name": c.name, "states": getattr(c.automaton, "num_states", None),
                            "pairs": getattr(c.automaton, "num_pairs", None), "error": c.error}
                           for c in setup.translation.candidates],
        },
        "game": {"states": setup.game.num_states},
        "product": {"states": product.num_states, "actions": product.num_actions},
        "seconds": time.perf_counter() - started,
        "seconds_build": built - started,
        "discounts": dict(zip(("gamma_c", "gamma_b", "gamma"), setup.discounts.as_tuple())),
        "attempts": [
            {"discounts": list(a.discounts.as_tuple()), "gap": a.gap, "seconds": a.seconds,
             "linear_solves": a.solution.iterations, "residual": a.solution.residual,
             "start_discounted_value": float(a.solution.values[start]),
             "start_certified": float(a.lower[start])}
            for a in bounds.attempts
        ],
        "certified_by": list(bounds.certified_by.as_tuple()) if bounds.certified_by else None,
        "exact": bounds.exact,
        "gap": bounds.gap,
        "configured_discounts_optimal": configured_discounts_check(
            setup.grid, bounds, float(cfg.solve.tolerance)),
        "start": {
            "state": product.describe(start),
            "discounted_value": float(first.solution.values[start]),
            "certified_lower": float(bounds.lower[start]),
            "certified_upper": float(bounds.upper[start]),
        },
        "grid": {
            "rows": setup.grid.map.rows,
            "cols": setup.grid.map.cols,
            "certified_lower": grid_table(setup.grid, product, bounds.lower),
            "certified_upper": grid_table(setup.grid, product, bounds.upper),
        },
    }
    write_json(out_dir / "solution.json", summary)
    values = certified_probability(product, shown.solution.strategy)
    panels = plot_grid_strategy(
        setup.grid, product, shown.solution.strategy, values, out_dir / "strategy.png",
        title=f"{cfg.spec.formula}\ncertified optimum at start: {bounds.lower[start]:.4f}")
    summary["strategy_panels"] = [list(p) for p in panels]
    log.info("wrote %s", out_dir / "solution.json")
    return summary


def describe_solution(summary: dict) -> str:
    """A readable summary of ``solve``'s result for the terminal."""
    s = summary
    lines = [
        f"formula      {s['experiment']['formula']}",
        f"automaton    {s['automaton']['states']} states, {s['automaton']['pairs']} pairs "
        f"({s['automaton']['chosen']}; candidates: " + ", ".join(
            f"{c['name']} {c['states']}x{c['pairs']}" if c["states"] else f"{c['name']} failed"
            for c in s["automaton"]["candidates"]) + ")",
        f"game         {s['game']['states']} states",
        f"product      {s['product']['states']} states, {s['product']['actions']} actions",
    ]
    for a in s["attempts"]:
        lines.append(f"discounts    (γ_C, γ_B, γ) = {tuple(a['discounts'])}: "
                     f"{a['linear_solves']} linear solves, {a['seconds']:.2f} s, "
                     f"bounds gap {a['gap']:.2e}, start value {a['start_discounted_value']:.6f}, "
                     f"certified {a['start_certified']:.6f}")
    st = s["start"]
    lines.append(f"start        {st['state']}")
    lines.append(f"optimum      [{st['certified_lower']:.9f}, {st['certified_upper']:.9f}]"
                 + ("  exact at every state" if s["exact"] else f"  (max gap {s['gap']:.2e})"))
    if s["certified_by"]:
        lines.append(f"certified by (γ_C, γ_B, γ) = {tuple(s['certified_by'])}")
    check = s["configured_discounts_optimal"]
    lines.append(f"configured discounts' strategy optimal: at start {check['at_start']}, "
                 f"on the grid {check['on_grid']} (max gap {check['max_grid_gap']:.2e}), "
                 f"everywhere {check['everywhere']} (max gap {check['max_gap']:.2e})")
    lines.append(f"seconds      {s['seconds']:.2f}")
    return "\n".join(lines)
