"""Certification of learners' strategies: the whole product vs only what the strategy reaches
from the evaluated states (the start and the grid table's cells, as a training run evaluates).

    python scripts/bench_certify.py                  # adversary family N = 5, 10
    python scripts/bench_certify.py --sizes 10 20 --strategies 2

For each size: the greedy strategies of untrained networks (several seeds, the default network
and one-hot encoding) and uniformly random controller strategies, each certified on the whole
product and restricted; prints the seconds of both, their ratio, how many states the restricted
one solved, and the largest difference on the evaluated states (it must be round-off). Not a
test: the figures depend on the machine.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from deepcsrl.configs import compose
from deepcsrl.envs import BatchedProductEnv
from deepcsrl.exact import certified_probability
from deepcsrl.experiment import build_setup, evaluated_states
from deepcsrl.learn.networks import QNetwork, one_hot_game_features, product_features
from deepcsrl.learn.rollout import greedy_strategy
from deepcsrl.product import build_product

EXPERIMENTS = {5: "adversary", 10: "adversary10", 20: "adversary20"}


def strategies(setup, product, count: int):
    """``(name, strategy)``: greedy of untrained networks, then random controller strategies."""
    env = BatchedProductEnv(product, 1, 1)
    features = product_features(env, one_hot_game_features(setup.game.num_states))
    rng = np.random.default_rng(0)
    for seed in range(count):
        torch.manual_seed(seed)
        network = QNetwork(features, env.num_actions)
        yield f"untrained network {seed}", greedy_strategy(
            lambda s, net=network: net(s).detach().double(), env)
        scores = rng.random(product.action_mask.shape) * product.action_mask
        yield f"random {seed}", scores.argmax(axis=1)


def bench(size: int, count: int) -> None:
    setup = build_setup(compose([f"+exp={EXPERIMENTS[size]}"]))
    product = build_product(setup.game, setup.automaton, setup.discounts)
    sources = evaluated_states(setup.grid, product)
    print(f"N = {size}: {product.num_states:,} product states, {len(sources)} evaluated")
    total_full = total_restricted = 0.0
    for name, strategy in strategies(setup, product, count):
        started = time.perf_counter()
        full = certified_probability(product, strategy)
        middle = time.perf_counter()
        restricted = certified_probability(product, strategy, sources)
        done = time.perf_counter()
        total_full += middle - started
        total_restricted += done - middle
        difference = float(np.abs(full[sources] - restricted[sources]).max())
        print(f"  {name:<20} whole {middle - started:7.2f} s, restricted {done - middle:7.2f} s "
              f"({(middle - started) / max(done - middle, 1e-9):5.1f}x) on "
              f"{int((~np.isnan(restricted)).sum()):,} states; start "
              f"{restricted[product.start]:.4f}, max difference {difference:.1e}")
    print(f"  total: whole {total_full:.1f} s, restricted {total_restricted:.1f} s "
          f"({total_full / max(total_restricted, 1e-9):.1f}x)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[5, 10],
                        choices=sorted(EXPERIMENTS))
    parser.add_argument("--strategies", type=int, default=3, help="of each kind")
    args = parser.parse_args()
    torch.set_num_threads(1)
    for size in args.sizes:
        bench(size, args.strategies)


if __name__ == "__main__":
    main()
