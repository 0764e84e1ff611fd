"""Learning speed of both learners on the adversary family, per device and grid size.

    python scripts/bench_learn.py                      # cpu (and cuda if present), N = 5, 10, 20
    python scripts/bench_learn.py --sizes 5 10 --steps 2000000 --devices cpu
    python scripts/bench_learn.py --agents deep agent.gradient_steps=8   # overrides last

Each row builds what ``train.py +exp=<case> agent=<agent> device=<device>`` learns with (the train
command's own ``build_run`` with ``train.optimum=skip``: the product at the configured
discounts, the configured encoding, no exact solve), runs the learner
for ``--warmup`` env steps untimed (allocation, the first kernels, the replay buffer filling),
then times ``--steps`` env steps (``--tabular-steps`` for tabular) and prints env steps/s and
gradient steps/s (tabular makes no gradient steps: its Q-table takes one update per env step).
``ratio`` is the env steps/s against the first row of the same agent in this process (the
baseline: its first device and size). No certification, no checkpoints: the figures are the
learner's alone. Not a test: they depend on the machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

from deepcsrl.configs import CONFIG_DIR
from deepcsrl.run.config import build_run

CASES = {5: "adversary", 10: "adversary10", 20: "adversary20"}


def synchronize(device: str) -> None:
    if torch.device(device).type == "cuda":
        torch.cuda.synchronize(device)


def bench(size: int, agent: str, device: str, warmup: int, steps: int,
          overrides: list[str]) -> dict:
    """Time one learner; returns its product size, env steps, seconds, env steps/s and (deep)
    gradient steps/s."""
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        cfg = compose("config", overrides=[f"+exp={CASES[size]}", f"agent={agent}",
                                           f"device={device}", "train.optimum=skip", *overrides])
    with tempfile.TemporaryDirectory() as run_dir:  # a fresh run: nothing is written there
        run = build_run(cfg, Path(run_dir))
    learner, env, config = run.learner, run.env, run.config
    # learning starts within the warm-up, so the timed part makes its gradient steps
    extra = {"learning_starts": min(config.learning_starts, warmup // 2)} if agent == "deep" else {}
    # untimed warm-up, then the timed part; no callbacks, so no host syncs but the learner's own
    learner.config = dataclasses.replace(config, total_steps=warmup, **extra)
    learner.learn(env)
    learner.config = dataclasses.replace(config, total_steps=warmup + steps, **extra)
    steps_then, gradient_then = learner.env_steps, getattr(learner, "gradient_steps", 0)
    synchronize(device)
    started = time.perf_counter()
    learner.learn(env)
    synchronize(device)
    seconds = time.perf_counter() - started
    env_steps = learner.env_steps - steps_then
    gradient_steps = getattr(learner, "gradient_steps", 0) - gradient_then
    return {"product": run.product.num_states, "env_steps": env_steps, "seconds": seconds,
            "sps": env_steps / seconds,
            "gradient_steps": gradient_steps / seconds if agent == "deep" else None}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[5, 10, 20], choices=list(CASES))
    parser.add_argument("--agents", nargs="+", default=["tabular", "deep"])
    parser.add_argument("--devices", nargs="+",
                        default=["cpu", "cuda"] if torch.cuda.is_available() else ["cpu"])
    parser.add_argument("--warmup", type=int, default=500_000)
    parser.add_argument("--steps", type=int, default=2_000_000, help="timed env steps (deep)")
    parser.add_argument("--tabular-steps", type=int, default=20_000_000,
                        help="timed env steps (tabular, ~10x faster per step)")
    parser.add_argument("overrides", nargs="*",
                        help="Hydra overrides for every row (e.g. threads=2; default 1, as train)")
    args = parser.parse_args()
    missing = [d for d in args.devices if d.startswith("cuda") and not torch.cuda.is_available()]
    if missing:
        parser.error(f"no CUDA device here for --devices {' '.join(missing)}")
    print(f"{'agent':<8} {'device':<7} {'N':>3} {'product':>9} {'env steps':>10} {'s':>7} "
          f"{'env steps/s':>12} {'grad steps/s':>13} {'ratio':>6}")
    baseline: dict[str, float] = {}
    for agent in args.agents:
        for device in args.devices:
            for size in args.sizes:
                steps = args.tabular_steps if agent == "tabular" else args.steps
                row = bench(size, agent, device, args.warmup, steps, args.overrides)
                baseline.setdefault(agent, row["sps"])
                updates = ("-" if row["gradient_steps"] is None
                           else f"{row['gradient_steps']:,.0f}")
                print(f"{agent:<8} {device:<7} {size:>3} {row['product']:>9,} "
                      f"{row['env_steps']:>10,} {row['seconds']:>7.1f} {row['sps']:>12,.0f} "
                      f"{updates:>13} {row['sps'] / baseline[agent]:>6.2f}", flush=True)


if __name__ == "__main__":
    main()
