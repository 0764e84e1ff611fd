"""Certification of learners' strategies: its time, whether it returns at all, and the whole
product vs only what the strategy reaches from the evaluated states (the start and the grid
table's cells, as a training run evaluates).

    python scripts/bench_certify.py                  # adversary family N = 5, 10
    python scripts/bench_certify.py --sizes 10 20 --strategies 2
    python scripts/bench_certify.py --sizes 20 --strategies 10 --trained 4096000 --certify whole
    python scripts/bench_certify.py --sizes 20 --backend native    # the native solver only
    python scripts/bench_certify.py --sizes 10 --strategies 8 --backend native --check-storm \
        --strategy-files tests/data/adversary10_cycling_strategy.npz   # vs Storm, no time limit

For each size, the strategies certified are: the greedy strategies of untrained networks (the
deep learner the train command builds for that experiment, one per seed: its configured network
and encoding), uniformly random controller strategies (``--strategies`` of each kind), and the
greedy strategies of deep learners trained for each of ``--trained`` env steps (seed 0, the
experiment's configuration and schedule, stopped there as a run's evaluation finds it). Each is
certified on the whole product and/or restricted to the evaluated states (``--certify``) by the
exact module's ``--backend``; prints the seconds, the probability at the start, how many
states the restricted certification solved and the largest difference between the two on the
evaluated states (it must be round-off). ``--strategy-files`` adds saved strategies (``.npy``, or
``.npz`` with a ``strategy`` array; for one size). ``--check-storm`` also certifies each one with
Storm's topological value iteration (its values proven as native ones are) without a time limit
and prints the largest difference on the evaluated states. A certification that raises
(``SolverError``: a linear solve or iteration that does not converge) is printed as FAILED and
counted; the last line says for how many strategies every certification returned. Not a test:
the figures depend on the machine.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir

from deepcsrl.configs import CONFIG_DIR
from deepcsrl.errors import DeepCSRLError, SolverError
from deepcsrl.exact import certified_probability
from deepcsrl.exact.mdp import BACKENDS
from deepcsrl.experiment import evaluated_states
from deepcsrl.run.config import build_run

EXPERIMENTS = {5: "adversary", 10: "adversary10", 20: "adversary20"}


def deep_run(size: int, seed: int):
    """The train command's deep run for the experiment (no exact solve, nothing written)."""
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        cfg = compose("config", overrides=[f"+exp={EXPERIMENTS[size]}", "agent=deep",
                                           "train.optimum=skip", f"seed={seed}"])
    with tempfile.TemporaryDirectory() as run_dir:
        return build_run(cfg, Path(run_dir))


def load_strategy(path: Path) -> np.ndarray:
    loaded = np.load(path)
    return (loaded["strategy"] if path.suffix == ".npz" else loaded).astype(np.int64)


def strategies(size: int, count: int, trained: list[int],
               files: list[Path]) -> Iterator[tuple[str, np.ndarray]]:
    """``(name, strategy)``: the saved ones, greedy of untrained networks and random controller
    strategies alternately, then greedy of briefly trained learners."""
    for path in files:
        yield path.name, load_strategy(path)
    rng = np.random.default_rng(0)
    for seed in range(count):
        run = deep_run(size, seed)
        yield f"untrained network {seed}", run.learner.strategy(run.env)
        scores = rng.random(run.product.action_mask.shape) * run.product.action_mask
        yield f"random {seed}", scores.argmax(axis=1)
    for steps in trained:
        run = deep_run(size, 0)  # stopped early on its full schedule, as a run's evaluation

        def done(learner=run.learner, steps=steps) -> bool:
            return learner.env_steps >= steps

        run.learner.learn(run.env, stop=done)
        yield f"trained {steps:,} steps", run.learner.strategy(run.env)


def timed_certification(product, strategy, sources, backend):
    """``(values or None, seconds, error message or None)``."""
    started = time.perf_counter()
    try:
        values, error = certified_probability(product, strategy, sources, backend), None
    except (DeepCSRLError, SolverError) as failure:  # bad input, or a solver that gave up
        values, error = None, f"{type(failure).__name__}: {failure}"
    return values, time.perf_counter() - started, error


def storm_difference(product, strategy, sources, values) -> str:
    """Storm's certification without a time limit against ``values`` on the ``sources``."""
    from deepcsrl.exact import storm

    limit, storm.MIN_SECONDS = storm.MIN_SECONDS, float("inf")
    try:
        checked, seconds, error = timed_certification(product, strategy, sources, "storm")
    finally:
        storm.MIN_SECONDS = limit
    if error:
        return f"Storm FAILED: {error}"
    return f"Storm {seconds:.1f} s, differs by {np.abs(checked - values)[sources].max():.1e}"


def bench(size: int, count: int, trained: list[int], modes: list[str],
          backend: str, files: list[Path], check_storm: bool) -> tuple[int, int]:
    """Print one line per strategy; returns (strategies, strategies all of whose
    certifications returned)."""
    run = deep_run(size, 0)
    product = run.product
    sources = evaluated_states(run.setup.grid, product)
    print(f"N = {size}: {product.num_states:,} product states, {len(sources)} evaluated, "
          f"backend {backend}", flush=True)
    seconds = dict.fromkeys(modes, 0.0)
    total = returned = 0
    for name, strategy in strategies(size, count, trained, files):
        results = {}
        for mode in modes:
            results[mode] = timed_certification(
                product, strategy, sources if mode == "restricted" else None, backend)
            seconds[mode] += results[mode][1]
        errors = [f"{mode} FAILED ({s:.1f} s): {error}"
                  for mode, (_, s, error) in results.items() if error]
        total += 1
        returned += not errors
        parts = [f"{mode} {s:7.2f} s" for mode, (_, s, _) in results.items()]
        values = [v for v, _, _ in results.values() if v is not None]
        if values:
            parts.append(f"start {values[0][product.start]:.4f}")
        if "restricted" in results and results["restricted"][0] is not None:
            parts.append(f"{int((~np.isnan(results['restricted'][0])).sum()):,} states solved")
        if len(values) == 2:
            difference = float(np.abs(values[0][sources] - values[1][sources]).max())
            parts.append(f"{results['whole'][1] / max(results['restricted'][1], 1e-9):.1f}x, "
                         f"max difference {difference:.1e}")
        if check_storm and values:
            parts.append(storm_difference(product, strategy, sources, values[0]))
        print(f"  {name:<22} " + ", ".join(parts + errors), flush=True)
    print("  total: " + ", ".join(f"{mode} {s:.1f} s" for mode, s in seconds.items())
          + f"; every certification returned for {returned} of {total} strategies", flush=True)
    return total, returned


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[5, 10],
                        choices=sorted(EXPERIMENTS))
    parser.add_argument("--strategies", type=int, default=3, help="of each kind")
    parser.add_argument("--trained", type=float, nargs="*", default=[],
                        help="env steps of deep learners whose greedy strategy is certified too")
    parser.add_argument("--certify", nargs="+", default=["whole", "restricted"],
                        choices=["whole", "restricted"])
    parser.add_argument("--backend", default="auto", choices=BACKENDS,
                        help="how maximal reachability is solved (exact.backend)")
    parser.add_argument("--strategy-files", type=Path, nargs="*", default=[],
                        help="saved strategies (.npy, or .npz with 'strategy') to certify too")
    parser.add_argument("--check-storm", action="store_true",
                        help="also certify with Storm, no time limit, and print the difference")
    args = parser.parse_args()
    if args.strategy_files and len(args.sizes) != 1:
        parser.error("--strategy-files belong to one product: give one --sizes")
    torch.set_num_threads(1)
    for size in args.sizes:
        bench(size, args.strategies, [int(t) for t in args.trained], args.certify, args.backend,
              args.strategy_files, args.check_storm)


if __name__ == "__main__":
    main()
