"""Learn a controller: python scripts/train.py +exp=adversary (or +exp=robust).

The checkout's entry point of ``deepcsrl-train`` (see :mod:`deepcsrl.commands.train`).
"""

from deepcsrl.commands.train import main

if __name__ == "__main__":
    main()
