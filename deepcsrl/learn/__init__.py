"""Learners: tabular minimax-Q (the paper's Algorithm 1). They never read transition
probabilities."""

from deepcsrl.learn.tabular import TabularConfig, TabularLearner, train_tabular

__all__ = ["TabularConfig", "TabularLearner", "train_tabular"]
