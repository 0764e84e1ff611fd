"""Where the time of a deep minimax-Q iteration goes, per phase, on the configured device.

    python scripts/bench_deep.py                       # robust and adversary, 2e6 env steps each
    python scripts/bench_deep.py --cases adversary --steps 4000000 --device cuda
    python scripts/bench_deep.py --cases adversary --steps 1000000 --compare-adam

Prints each phase's share of the timed total and its milliseconds per iteration, plus env steps/s
and gradient steps/s with the timer on (on a GPU the timer synchronises after every phase).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import torch
from hydra import compose, initialize_config_dir

from deepcsrl.configs import CONFIG_DIR
from deepcsrl.envs import BatchedProductEnv
from deepcsrl.experiment import build_setup
from deepcsrl.learn.deep import train_deep
from deepcsrl.learn.timing import PhaseTimer
from deepcsrl.product import build_product
from deepcsrl.run.config import agent_config, new_learner

CONFIGS = str(CONFIG_DIR)


def bench(case: str, steps: int, device: str, fused_adam: bool | None = None) -> float:
    """One timed run of ``steps`` env steps; returns env steps per second. ``fused_adam``: the
    option of that name (None: the case's own; ``--compare-adam`` runs without it first, as the
    baseline)."""
    with initialize_config_dir(config_dir=CONFIGS, version_base=None):
        cfg = compose("config", overrides=[f"+exp={case}", "agent=deep"])
    config = dataclasses.replace(agent_config(cfg.agent), total_steps=steps,
                                 learning_starts=10_000)
    if fused_adam is not None:
        config = dataclasses.replace(config, fused_adam=fused_adam)
    setup = build_setup(cfg)
    product = build_product(setup.game, setup.automaton, setup.discounts)
    env = BatchedProductEnv(product, config.num_envs, config.episode_length, random_start=True,
                            device=device, seed=0, restart_dead=config.restart_dead)
    env.reset()
    learner = new_learner(cfg, config, env, setup)  # the case's encoding, as train.py builds it
    timer = PhaseTimer(device)
    started = time.perf_counter()
    train_deep(env, config, learner, timer=timer)
    seconds = time.perf_counter() - started
    iterations = learner.env_steps // (config.num_envs * config.n_step)
    adam = "fused" if learner.optimizer.defaults.get("fused") else "separate"
    print(f"{case} on {device}, {adam} Adam: {learner.env_steps:,} env steps in {seconds:.1f} s = "
          f"{learner.env_steps / seconds:,.0f} env steps/s, "
          f"{learner.gradient_steps / seconds:,.0f} gradient steps/s "
          f"({config.gradient_steps} per iteration of {config.num_envs * config.n_step} steps)")
    for phase, share in sorted(timer.shares().items(), key=lambda item: -item[1]):
        print(f"  {phase:<8} {share:6.1%}  {1000 * timer.seconds[phase] / iterations:7.2f} ms "
              f"per iteration")
    return learner.env_steps / seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=["robust", "adversary"])
    parser.add_argument("--steps", type=int, default=2_000_000)
    parser.add_argument("--compare-adam", action="store_true",
                        help="run each case without and then with agent.fused_adam and print "
                             "the ratio")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    for case in args.cases:
        baseline = bench(case, args.steps, args.device, False) if args.compare_adam else None
        rate = bench(case, args.steps, args.device, True if args.compare_adam else None)
        if baseline:
            print(f"{case}: fused Adam {rate / baseline:.2f}x the env steps/s of separate Adam")


if __name__ == "__main__":
    main()
