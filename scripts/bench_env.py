"""Environment steps per second: the batched torch environment against the Gymnasium view.

    python scripts/bench_env.py                 # adversary case study, CPU
    python scripts/bench_env.py --device cuda   # the batched environment on a GPU

Random available actions for both players. Prints steps/s for the Gymnasium view (one play, the
baseline) and the batched environment at several batch sizes, with the ratio to the baseline
measured in this process. Not a test: the figures depend on the machine.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from deepcsrl.envs import BatchedProductEnv, ProductGameEnv
from deepcsrl.games import adversary_game, load_map
from deepcsrl.logic import translate
from deepcsrl.product import build_product

PHI2 = "(GF b & GF c & (FG d | FG e)) & G !a"


def gym_sps(product, steps: int) -> float:
    env = ProductGameEnv(product=product, random_start=True)
    _, info = env.reset(seed=0)
    rng = np.random.default_rng(0)
    started = time.perf_counter()
    for _ in range(steps):
        action = rng.choice(np.flatnonzero(info["action_mask"]))
        _, _, _, truncated, info = env.step(action)
        if truncated:
            _, info = env.reset()
    return steps / (time.perf_counter() - started)


def batched_sps(product, num_envs: int, iterations: int, device: str) -> float:
    env = BatchedProductEnv(product, num_envs, device=device, seed=0)
    env.reset()
    started = time.perf_counter()
    for _ in range(iterations):
        mask = env.action_mask[env.state].to(torch.float32)
        env.step(torch.multinomial(mask, 1, generator=env.generator)[:, 0], check=False)
    if env.device.type == "cuda":
        torch.cuda.synchronize()
    return num_envs * iterations / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    product = build_product(adversary_game(load_map("adversary")).game, translate(PHI2))
    baseline = gym_sps(product, 20_000)
    print(f"{'environment':<28} {'steps/s':>14} {'ratio':>8}")
    print(f"{'gymnasium view, 1 play':<28} {baseline:>14,.0f} {1.0:>8.1f}")
    for num_envs in (1, 64, 1024, 4096, 16384):
        sps = batched_sps(product, num_envs, max(50, 200_000 // num_envs), args.device)
        print(f"{f'batched, {num_envs} plays':<28} {sps:>14,.0f} {sps / baseline:>8.1f}")


if __name__ == "__main__":
    main()
