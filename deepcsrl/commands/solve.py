"""``deepcsrl-solve`` (``python scripts/solve.py`` in a checkout): solve an experiment exactly.

    deepcsrl-solve +exp=robust        # or adversary, adversary10, adversary20

Prints sizes, times, the value at the start and the certified interval; writes solution.json and
strategy.png into the Hydra run directory (move it with hydra.run.dir=DIR).
"""

import time
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from deepcsrl.configs import CONFIG_MODULE
from deepcsrl.exact.certify import UPPER_BY
from deepcsrl.experiment import (
    build_setup,
    configured_discounts_check,
    grid_table,
    optimum,
    run_or_exit,
)
from deepcsrl.io import write_json


def solve(cfg: DictConfig, out_dir: str | Path) -> dict:
    """Solve the configured experiment exactly; write ``solution.json`` and ``strategy.png``.

    Returns the summary that was written.
    """
    from deepcsrl.viz import plot_grid_strategy  # matplotlib only where pictures are made

    started = time.perf_counter()
    out_dir = Path(out_dir)
    setup = build_setup(cfg)
    built = time.perf_counter()
    bounds = optimum(cfg, setup)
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
        "product": {"states": product.num_states, "actions": product.num_actions,
                    "dead_states": int(product.is_dead.sum())},
        "seconds": time.perf_counter() - started,
        "seconds_build": built - started,
        "discounts": dict(zip(("gamma_c", "gamma_b", "gamma"), setup.discounts.as_tuple())),
        "attempts": [
            {"discounts": list(a.discounts.as_tuple()), "gap": a.gap, "upper_by": a.upper_by,
             "seconds": a.seconds,
             "linear_solves": a.solution.iterations, "residual": a.solution.residual,
             "start_discounted_value": float(a.solution.values[start]),
             "start_certified": float(a.lower[start])}
            for a in bounds.attempts
        ],
        "certified_by": list(bounds.certified_by.as_tuple()) if bounds.certified_by else None,
        "cached_from": bounds.cached_from,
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
    values = shown.lower  # the certified probability of the strategy shown (nan at dummies)
    panels = plot_grid_strategy(
        setup.grid, product, shown.solution.strategy, values, out_dir / "strategy.png",
        title=f"{cfg.spec.formula}\ncertified optimum at start: {bounds.lower[start]:.4f}")
    summary["strategy_panels"] = [list(p) for p in panels]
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
        f"product      {s['product']['states']} states, {s['product']['actions']} actions, "
        f"{s['product']['dead_states']} dead (their DRA state never accepts again: worth 0)",
    ]
    for a in s["attempts"]:
        lines.append(f"discounts    (γ_C, γ_B, γ) = {tuple(a['discounts'])}: "
                     f"{a['linear_solves']} linear solves, {a['seconds']:.2f} s, "
                     f"bounds gap {a['gap']:.2e} (upper: {UPPER_BY[a['upper_by']]}), "
                     f"start value {a['start_discounted_value']:.6f}, "
                     f"certified {a['start_certified']:.6f}")
    st = s["start"]
    lines.append(f"start        {st['state']}")
    lines.append(f"optimum      [{st['certified_lower']:.9f}, {st['certified_upper']:.9f}]"
                 + ("  exact at every state" if s["exact"] else f"  (max gap {s['gap']:.2e})"))
    if s["certified_by"]:
        lines.append(f"certified by (γ_C, γ_B, γ) = {tuple(s['certified_by'])}")
    check = s["configured_discounts_optimal"]
    lines.append(f"configured discounts' strategy optimal: at start {check['at_start']}, "
                 f"on the grid {check['on_grid']} (max gap {check['max_grid_gap']:.2e}"
                 + ("" if check["grid_mean_ratio"] is None else
                    f", grid mean {check['grid_mean_ratio']:.4f}x the optimum's") + "), "
                 f"everywhere {check['everywhere']} (max gap {check['max_gap']:.2e})")
    if s.get("cached_from"):
        lines.append(f"cached       {s['cached_from']} (seconds above: the first solve's)")
    lines.append(f"seconds      {s['seconds']:.2f}")
    return "\n".join(lines)


@hydra.main(version_base=None, config_path=CONFIG_MODULE, config_name="config")
def main(cfg: DictConfig) -> None:
    out_dir = HydraConfig.get().runtime.output_dir
    summary = run_or_exit("solve", solve, cfg, out_dir)
    print(describe_solution(summary))
    print(f"wrote {out_dir}/solution.json and {out_dir}/strategy.png")


if __name__ == "__main__":
    main()
