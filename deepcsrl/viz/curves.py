"""Learning curves: the certified probability of a run's strategy against env steps (one run,
``curve.png``) and across the runs of a sweep, grouped by configuration (``curves.png``)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")  # files only; no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_run_curve(history: Sequence[Mapping], optimum: float, optimum_grid_mean: float,
                   path: str | os.PathLike, title: str = "") -> None:
    """``curve.png`` of one run: certified probability at the start and grid mean at every
    evaluation (``history`` entries of ``train_result.json``), the optimum's as dashed lines."""
    steps = [h["env_steps"] for h in history]
    figure, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(steps, [h["certified_probability"] for h in history], "o-", ms=3,
            label="certified at the start", color="tab:blue")
    ax.plot(steps, [_number(h.get("certified_grid_mean")) for h in history], "s-", ms=3,
            label="certified grid mean", color="tab:orange")
    if np.isfinite(optimum):  # nan: trained without the optimum (train.optimum=skip)
        ax.axhline(optimum, ls="--", color="tab:blue", lw=1, label=f"optimum {optimum:.4f}")
    if np.isfinite(optimum_grid_mean):
        ax.axhline(optimum_grid_mean, ls=":", color="tab:orange", lw=1,
                   label=f"optimum grid mean {optimum_grid_mean:.4f}")
    ax.set_xlabel("env steps")
    ax.set_ylabel("certified probability")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(title, fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def plot_sweep_curves(groups: Mapping[str, Sequence[Mapping]], path: str | os.PathLike) -> None:
    """``curves.png`` of a sweep: for every configuration (``groups``: label → its runs'
    ``train_result.json`` dicts, one per seed) the certified probability at the start against
    env steps and against wall seconds, mean over seeds with min–max spread, and each group's
    certified optimum as a dashed line. Runs of a group are aligned on their evaluation index
    (all seeds of one configuration evaluate at the same steps)."""
    figure, (by_steps, by_time) = plt.subplots(1, 2, figsize=(12, 4.2))
    colors = plt.get_cmap("tab10")
    for index, (label, runs) in enumerate(groups.items()):
        color = colors(index % 10)
        length = min(len(r["history"]) for r in runs)
        if length == 0:
            continue
        values = np.array([[h["certified_probability"] for h in r["history"][:length]]
                           for r in runs], dtype=float)  # [seeds, evaluations]; failed: nan
        steps = np.array([h["env_steps"] for h in runs[0]["history"][:length]])
        # wall time of each evaluation: its share of the run's learning time (steps are even)
        seconds = np.mean([np.array([h["env_steps"] for h in r["history"][:length]])
                           / max(r["env_steps"], 1) * r["seconds"] for r in runs], axis=0)
        name = f"{label} ({len(runs)} run{'s' if len(runs) > 1 else ''})"
        for ax, x in ((by_steps, steps), (by_time, seconds)):
            ax.plot(x, values.mean(axis=0), "o-", ms=3, color=color, label=name)
            if len(runs) > 1:
                ax.fill_between(x, values.min(axis=0), values.max(axis=0), color=color,
                                alpha=0.2)
            if runs[0]["start"]["optimum_lower"] is not None:  # null: trained without it
                ax.axhline(runs[0]["start"]["optimum_lower"], ls="--", lw=1, color=color)
    for ax, xlabel in ((by_steps, "env steps"), (by_time, "learning seconds")):
        ax.set_xlabel(xlabel)
        ax.set_ylabel("certified probability at the start")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    by_steps.legend(fontsize=7, loc="best")
    figure.suptitle("mean over seeds (line), min–max (band), certified optimum (dashed)",
                    fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _number(value) -> float:
    return float("nan") if value is None else float(value)
