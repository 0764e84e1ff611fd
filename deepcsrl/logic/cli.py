"""``deepcsrl-ltl2dra``: print the deterministic Rabin automaton of an LTL formula as HOA.

Examples::

    deepcsrl-ltl2dra 'GF b & GF c & (FG d | FG e)'
    deepcsrl-ltl2dra --stats 'GF b | FG d'
    deepcsrl-ltl2dra --hoa-in automaton.hoa --stats

Exit status 0 on success, 2 with a one-line message on bad input.
"""

from __future__ import annotations

import argparse
import sys

from deepcsrl.errors import DeepCSRLError
from deepcsrl.logic.hoa import read_hoa, write_hoa
from deepcsrl.logic.translate import DEFAULT_MAX_STATES, translate_with_candidates


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="deepcsrl-ltl2dra",
        description="Translate an LTL formula (Spot syntax) into a deterministic Rabin automaton "
        "and print it as HOA v1.",
    )
    parser.add_argument("formula", nargs="?", help="LTL formula, e.g. 'GF b & FG !a'")
    parser.add_argument("--hoa-in", metavar="FILE", help="load an automaton instead of translating")
    parser.add_argument(
        "--stats", action="store_true", help="print states, pairs and the candidates' sizes"
    )
    parser.add_argument(
        "--max-states", type=int, default=DEFAULT_MAX_STATES, help="refuse larger automata"
    )
    parser.add_argument(
        "--timeout", type=float, default=60.0, metavar="SECONDS",
        help="give up on a translation by Spot that takes longer (default 60)"
    )
    args = parser.parse_args(argv)
    if (args.formula is None) == (args.hoa_in is None):
        print("deepcsrl-ltl2dra: error: give either a FORMULA or --hoa-in FILE", file=sys.stderr)
        return 2
    try:
        if args.hoa_in is not None:
            automaton, candidates = read_hoa(args.hoa_in, max_states=args.max_states), ()
        else:
            translation = translate_with_candidates(args.formula, max_states=args.max_states,
                                                    timeout_s=args.timeout)
            automaton, candidates = translation.automaton, translation.candidates
    except DeepCSRLError as error:
        # one line; a formula error's first line already names the formula and position
        print(f"deepcsrl-ltl2dra: {str(error).splitlines()[0]}", file=sys.stderr)
        return 2
    if args.stats:
        print(f"states: {automaton.num_states}")
        print(f"pairs: {automaton.num_pairs}")
        print(f"aps: {' '.join(automaton.aps)}")
        for candidate in candidates:
            print(f"candidate {candidate.describe()}")
    else:
        sys.stdout.write(write_hoa(automaton))
    return 0


if __name__ == "__main__":
    sys.exit(main())
