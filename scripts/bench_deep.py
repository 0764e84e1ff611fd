"""Where the time of a deep minimax-Q iteration goes, per phase, on the configured device.

    python scripts/bench_deep.py                       # robust and adversary, 2e6 env steps each
    python scripts/bench_deep.py --cases adversary --steps 4000000 --device cuda
    python scripts/bench_deep.py --cases adversary --steps 1000000 --compare-adam
    python scripts/bench_deep.py --cases adversary --compare act_ahead=true actor_process=true

Prints each phase's share of the timed total and its milliseconds per iteration, plus env steps/s
and gradient steps/s with the timer on (on a GPU the timer synchronises after every phase).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import torch
import yaml
from hydra import compose, initialize_config_dir

from deepcsrl.configs import CONFIG_DIR
from deepcsrl.envs import BatchedProductEnv
from deepcsrl.experiment import build_setup
from deepcsrl.learn.deep import train_deep
from deepcsrl.learn.timing import PhaseTimer
from deepcsrl.product import build_product
from deepcsrl.run.config import agent_config, new_learner

CONFIGS = str(CONFIG_DIR)


def bench(case: str, steps: int, device: str, options: dict | None = None) -> float:
    """One timed run of ``steps`` env steps; returns env steps per second. ``options``: agent
    options set on top of the case's (``--compare`` runs the case's own first, as the
    baseline)."""
    with initialize_config_dir(config_dir=CONFIGS, version_base=None):
        cfg = compose("config", overrides=[f"+exp={case}", "agent=deep"])
    config = dataclasses.replace(agent_config(cfg.agent), total_steps=steps,
                                 learning_starts=10_000)
    if options:
        config = dataclasses.replace(config, **options)
    setup = build_setup(cfg)
    product = build_product(setup.game, setup.automaton, setup.discounts)
    env = BatchedProductEnv(product, config.num_envs, config.episode_length, random_start=True,
                            device=device, seed=0, restart_dead=config.restart_dead,
                            tie_break=config.tie_break)
    env.reset()
    learner = new_learner(cfg, config, env, setup)  # the case's encoding, as train.py builds it
    timer = PhaseTimer(device)
    started = time.perf_counter()
    train_deep(env, config, learner, timer=timer)
    seconds = time.perf_counter() - started
    iterations = learner.env_steps // (config.num_envs * config.n_step)
    adam = "fused" if learner.optimizer.defaults.get("fused") else "separate"
    shown = "".join(f", {key}={value}" for key, value in (options or {}).items())
    print(f"{case} on {device}, {adam} Adam{shown}: {learner.env_steps:,} env steps in "
          f"{seconds:.1f} s = "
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
    parser.add_argument("--compare", nargs="+", metavar="OPTION=VALUE", default=[],
                        help="run each case as configured, then with these agent options, and "
                             "print the ratio (e.g. act_ahead=true actor_process=true)")
    parser.add_argument("--compare-adam", action="store_true",
                        help="run each case without and then with agent.fused_adam and print "
                             "the ratio")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    options = {key: yaml.safe_load(value)
               for key, value in (item.split("=", 1) for item in args.compare)}
    for case in args.cases:
        if args.compare_adam:
            baseline = bench(case, args.steps, args.device, {"fused_adam": False})
            rate = bench(case, args.steps, args.device, {"fused_adam": True})
            print(f"{case}: fused Adam {rate / baseline:.2f}x the env steps/s of separate Adam")
        elif options:
            baseline = bench(case, args.steps, args.device)
            rate = bench(case, args.steps, args.device, options)
            print(f"{case}: {' '.join(args.compare)} {rate / baseline:.2f}x the env steps/s of "
                  f"the case's own options")
        else:
            bench(case, args.steps, args.device)


if __name__ == "__main__":
    main()
