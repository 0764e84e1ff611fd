"""Solve an experiment exactly: python scripts/solve.py +exp=robust (or adversary, adversary20).

The checkout's entry point of ``deepcsrl-solve`` (see :mod:`deepcsrl.commands.solve`).
"""

from deepcsrl.commands.solve import main

if __name__ == "__main__":
    main()
