"""Build and solve times of the exact module on the case studies and the larger grids.

    python scripts/bench_exact.py                 # robust, adversary, adversary family N = 10, 20
    python scripts/bench_exact.py --sizes 10 25   # other family sizes (25: above a million states)
    python scripts/bench_exact.py --backend native   # maximal reachability without Storm
    python scripts/bench_exact.py --compare-lookahead 1 10 --sizes 10 20  # strategy iteration only
    python scripts/bench_exact.py --check-upper --sizes 6 7 8 10   # every setting's best response
    python scripts/bench_exact.py --compare-substitution --sizes 10 20   # linear solves' halving

Prints, per case: game/product sizes, seconds to build the product, to solve the discounted game
and certify the bounds (all discount attempts), the optimum at the start, the largest bound gap,
the peak resident memory so far, and the time as a ratio to the robust case run first in this
process. ``--backend`` is ``exact.backend`` (default auto: Storm when stormpy is installed).
``--compare-lookahead H1 H2 ...`` times only the discounted game's strategy iteration at the
paper's discounts with each look-ahead (``solve_discounted(lookahead=H)``), as a ratio to the
first, and checks that the values agree. ``--check-upper`` also solves the best response of
every discount setting (what ``optimum_bounds`` did before session 26, where it now solves only
the last setting's, or none where a few backups prove the lower bound) and prints how far the
upper bound from all of them lies below the one given, and their seconds as a ratio to the
solve's. ``--compare-substitution`` times the discounted game's strategy iteration (the paper's
discounts) and the certification of its strategy, with the linear solves' substitution of one
player's states (``solve_chain(substitute=...)``, which the discounted evaluations use) and
without it (the baseline, first: the solves as they were before session 27), and checks that
the values agree. (Certification's evaluations do not substitute: session 27 measured them
1.07× slower with it at N = 20, their solves being a small part.) Not a test: the figures
depend on the machine.
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np

from deepcsrl.exact import (
    certified_probability,
    linear,
    optimum_bounds,
    solve_discounted,
    upper_bound_from_environment,
)
from deepcsrl.exact.mdp import BACKENDS
from deepcsrl.games import adversary_family_map, adversary_game, load_map, robust_game
from deepcsrl.logic import translate
from deepcsrl.product import build_product

PHI1 = "GF b & GF c & (FG d | FG e)"
PHI2 = f"({PHI1}) & G !a"


def peak_gib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB on Linux


def cases(sizes):
    yield "robust", lambda: robust_game(load_map("robust")), PHI1
    yield "adversary", lambda: adversary_game(load_map("adversary")), PHI2
    for n in sizes:
        yield (f"adversary N={n}",
               lambda n=n: adversary_game(adversary_family_map(n), (0, n - 2), (n - 1, 1)), PHI2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="*", default=[10, 20])
    parser.add_argument("--backend", default="auto", choices=BACKENDS,
                        help="how maximal reachability is solved (exact.backend)")
    parser.add_argument("--compare-lookahead", type=int, nargs="+", metavar="H",
                        help="time strategy iteration alone with each look-ahead instead")
    parser.add_argument("--check-upper", action="store_true",
                        help="also solve every discount setting's best response and compare")
    parser.add_argument("--compare-substitution", action="store_true",
                        help="time strategy iteration and one certification with and without "
                             "the linear solves' substitution instead")
    args = parser.parse_args()
    if args.compare_lookahead:
        compare_lookahead(args.sizes, args.compare_lookahead)
        return
    if args.compare_substitution:
        compare_substitution(args.sizes, args.backend)
        return
    baseline = None
    print(f"{'case':<16} {'game':>8} {'product':>9} {'build s':>8} {'solve s':>8} "
          f"{'ratio':>7} {'optimum at start':>22} {'max gap':>9} {'peak GiB':>8}")
    for name, make_game, formula in cases(args.sizes):
        started = time.perf_counter()
        grid = make_game()
        automaton = translate(formula)
        product = build_product(grid.game, automaton)
        built = time.perf_counter() - started
        started = time.perf_counter()
        bounds = optimum_bounds(grid.game, automaton, backend=args.backend)
        solved = time.perf_counter() - started
        total = built + solved
        baseline = baseline or total
        low, high = bounds.at(bounds.product.start)
        print(f"{name:<16} {grid.game.num_states:>8} {product.num_states:>9} {built:>8.2f} "
              f"{solved:>8.2f} {total / baseline:>7.1f} {f'[{low:.6f}, {high:.6f}]':>22} "
              f"{bounds.gap:>9.1e} {peak_gib():>8.2f}", flush=True)
        for attempt in bounds.attempts:
            print(f"{'':<16}   discounts {attempt.discounts.as_tuple()}: "
                  f"{attempt.solution.iterations} linear solves, {attempt.seconds:.2f} s, "
                  f"gap {attempt.gap:.1e}, upper bound: {attempt.upper_by}", flush=True)
        if args.check_upper:
            check_upper(bounds, solved)
        del product, bounds


def check_upper(bounds, solved: float) -> None:
    """Every attempt's best response solved and combined, against the bounds' upper bound."""
    started = time.perf_counter()
    every = np.full(bounds.product.num_states, np.inf)
    for attempt in bounds.attempts:  # best responses do not depend on the discounts
        every = np.fmin(every, upper_bound_from_environment(bounds.product,
                                                            attempt.solution.strategy))
    seconds = time.perf_counter() - started
    real = ~bounds.product.is_dummy
    below = float(np.max(bounds.upper[real] - every[real]))
    print(f"{'':<16}   every setting's best response: at most {below:.1e} below the upper bound "
          f"given ({seconds:.2f} s, {seconds / solved:.2f}x the solve)", flush=True)


def compare_lookahead(sizes, lookaheads) -> None:
    """Strategy iteration alone, per case and look-ahead: linear solves, seconds, ratio."""
    print(f"{'case':<16} {'product':>9} {'lookahead':>9} {'solves':>7} {'seconds':>8} "
          f"{'ratio':>7} {'max |ΔV|':>9}")
    for name, make_game, formula in cases(sizes):
        product = build_product(make_game().game, translate(formula))
        first = None
        for lookahead in lookaheads:
            solution = solve_discounted(product, lookahead=lookahead)
            first = first or solution
            print(f"{name:<16} {product.num_states:>9} {lookahead:>9} {solution.iterations:>7} "
                  f"{solution.seconds:>8.2f} {solution.seconds / first.seconds:>7.2f} "
                  f"{np.abs(solution.values - first.values).max():>9.1e}", flush=True)
        del product


def compare_substitution(sizes, backend: str) -> None:
    """Strategy iteration and its strategy's certification, per case, without and with
    substitution: seconds, ratio, and the largest difference of the values."""
    substituting = linear.solve_chain

    def without_substitution(*args, substitute=None, **kwargs):
        return substituting(*args, **kwargs)

    print(f"{'case':<16} {'product':>9} {'substitution':>12} {'solve s':>8} {'certify s':>9} "
          f"{'ratio':>7} {'max |ΔV|':>9} {'max |Δcert|':>11}")
    for name, make_game, formula in cases(sizes):
        product = build_product(make_game().game, translate(formula))
        first = None
        for label, solve_chain in (("off", without_substitution), ("on", substituting)):
            linear.solve_chain = solve_chain
            try:
                solution = solve_discounted(product)
                started = time.perf_counter()
                certified = certified_probability(product, solution.strategy, backend=backend)
                certifying = time.perf_counter() - started
            finally:
                linear.solve_chain = substituting
            total = solution.seconds + certifying
            first = first or (solution, certified, total)
            print(f"{name:<16} {product.num_states:>9} {label:>12} {solution.seconds:>8.2f} "
                  f"{certifying:>9.2f} {total / first[2]:>7.2f} "
                  f"{np.abs(solution.values - first[0].values).max():>9.1e} "
                  f"{np.nanmax(np.abs(certified - first[1])):>11.1e}", flush=True)
        del product


if __name__ == "__main__":
    main()
