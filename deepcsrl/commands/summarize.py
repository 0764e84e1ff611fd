"""``deepcsrl-summarize DIR...`` (``python scripts/summarize.py`` in a checkout): one table and
one figure for every run below the given directories, e.g. a sweep's.

    deepcsrl-summarize outputs/train/multirun/2026-12-16_10-00-00.000000
    deepcsrl-summarize runs/a runs/b --out report/

Finds every ``train_result.json`` below ``DIR...`` and writes into ``--out`` (default: the first
DIR) ``summary.md`` and ``summary.csv`` — one row per run: its overrides, seed, final and best
certified probability at the start, the optimum, the env steps of the first evaluation at
≥ 0.99× the optimum (``first``) and of the one from which every evaluation to the end is
(``held_from``; — where there is none), grid mean against the optimum's, env steps, wall
seconds and SPS — and ``curves.png``: certified probability at the start against env steps and
wall time, runs grouped by their overrides without the seed (mean and spread over seeds), each
group's certified optimum as a dashed line. A run's overrides come from its ``.hydra/
overrides.yaml``. Exit status 2 when no run is found.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

from omegaconf import OmegaConf

COLUMNS = ("run", "overrides", "seed", "final", "final_tolerance", "best", "optimum", "first",
           "held_from", "grid_ratio", "env_steps", "wall_s", "sps", "finished")
"""``final_tolerance``: the final strategy's (0: the greedy one; > 0 where ``train.tolerance``
or the final check, ``train.final_check``, chose a mixed one)."""

NEAR_OPTIMUM = 0.99
"""``first`` and ``held_from`` count an evaluation certified ≥ this × the optimum at the start."""


def optimal_since(history: list[dict], optimum: float | None) -> tuple[int | None, int | None]:
    """Env steps of the first evaluation in ``history`` certified ≥ ``NEAR_OPTIMUM`` × the
    optimum at the start, and of the first from which every later one is (None: never; both
    None without a known optimum)."""
    if not optimum:
        return None, None
    near = [e["certified_probability"] >= NEAR_OPTIMUM * optimum for e in history]
    first = next((e["env_steps"] for e, ok in zip(history, near) if ok), None)
    held = None
    for entry, ok in zip(reversed(history), reversed(near)):
        if not ok:
            break
        held = entry["env_steps"]
    return first, held


def find_runs(directories: list[Path]) -> list[tuple[Path, dict]]:
    """``(run dir, train_result.json)`` of every run below ``directories``, sorted by path."""
    found = sorted({path.resolve() for d in directories for path in d.rglob("train_result.json")})
    return [(path.parent, json.loads(path.read_text())) for path in found]


def run_overrides(run_dir: Path) -> list[str]:
    """The command-line overrides the run was started with (Hydra's ``overrides.yaml``)."""
    path = run_dir / ".hydra" / "overrides.yaml"
    return [str(o) for o in OmegaConf.load(path)] if path.is_file() else []


def run_name(run_dir: Path, directories: list[Path]) -> str:
    """``run_dir`` relative to the first of ``directories`` it lies below (its own name where it
    is one of them), else its full path."""
    for directory in directories:
        if run_dir.is_relative_to(directory):
            return run_dir.name if run_dir == directory else str(run_dir.relative_to(directory))
    return str(run_dir)


def row(run_dir: Path, result: dict, name: str) -> dict:
    overrides = [o for o in run_overrides(run_dir) if not o.lstrip("+~").startswith("seed=")]
    grid = result["grid"]
    ratio = (grid["certified_mean"] / grid["optimum_mean"]
             if grid.get("certified_mean") is not None and grid.get("optimum_mean") else None)
    wall = result["seconds"] + result.get("startup_seconds", 0.0)
    optimum = result["start"].get("optimum_lower")
    first, held = optimal_since(result.get("history", []), optimum)
    return {"run": name, "overrides": " ".join(overrides),
            "seed": result["config"]["seed"],
            "final": result["start"]["certified_probability"],
            "final_tolerance": result.get("strategy", {}).get("tolerance"),
            "best": result["best"]["certified_probability"],
            "optimum": optimum, "first": first, "held_from": held, "grid_ratio": ratio,
            "env_steps": result["env_steps"], "wall_s": round(wall, 1), "sps": result["sps"],
            "finished": result["finished"]}


def _cell(value) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:,.0f}" if abs(value) >= 100 else f"{value:.4g}"
    if isinstance(value, int):
        return f"{value:,}"
    return str(value) or "(defaults)"


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def write_table(rows: list[dict], out: Path) -> None:
    with (out / "summary.csv").open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(_cell(r[c]) for c in COLUMNS) + " |" for r in rows]
    (out / "summary.md").write_text("\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    from deepcsrl.viz import plot_sweep_curves

    parser = argparse.ArgumentParser(
        prog="deepcsrl-summarize",
        description="One table (summary.md, summary.csv) and one figure (curves.png) for every "
                    "run (train_result.json) below the given directories, e.g. a sweep's.")
    parser.add_argument("directories", nargs="+", type=Path, metavar="DIR")
    parser.add_argument("--out", type=Path, help="where the table and figure go "
                        "(default: the first DIR)")
    args = parser.parse_args(argv)
    missing = [str(d) for d in args.directories if not d.is_dir()]
    if missing:
        print(f"deepcsrl-summarize: not a directory: {missing[0]}", file=sys.stderr)
        return 2
    runs = find_runs(args.directories)
    if not runs:
        where = " ".join(map(str, args.directories))
        print(f"deepcsrl-summarize: no train_result.json below {where}", file=sys.stderr)
        return 2
    out = args.out or args.directories[0]
    out.mkdir(parents=True, exist_ok=True)
    given = [d.resolve() for d in args.directories]
    rows = [row(run_dir, result, run_name(run_dir, given)) for run_dir, result in runs]
    write_table(rows, out)
    groups: dict[str, list[dict]] = {}
    for r, (_, result) in zip(rows, runs):
        groups.setdefault(r["overrides"] or "(defaults)", []).append(result)
    plot_sweep_curves(groups, out / "curves.png")
    print((out / "summary.md").read_text(), end="")
    print(f"wrote {out}/summary.md, summary.csv, curves.png ({_count(len(rows), 'run')}, "
          f"{_count(len(groups), 'configuration')})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
