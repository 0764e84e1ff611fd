"""Learners: tabular minimax-Q (the paper's Algorithm 1) and deep minimax-Q, both
:class:`Learner`. They never read transition probabilities.

The learners are imported on first use (PEP 562), so that their configs
(:mod:`deepcsrl.learn.config`) can be read without importing torch.
"""

import importlib

_HOMES = {"DeepConfig": "config", "TabularConfig": "config", "DeepLearner": "deep",
          "train_deep": "deep", "TabularLearner": "tabular", "train_tabular": "tabular",
          "Learner": "protocol"}

__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
