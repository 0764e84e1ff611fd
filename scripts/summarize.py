"""Table and curves of every run below some directories: python scripts/summarize.py DIR...

The checkout's entry point of ``deepcsrl-summarize`` (see :mod:`deepcsrl.commands.summarize`).
"""

import sys

from deepcsrl.commands.summarize import main

if __name__ == "__main__":
    sys.exit(main())
