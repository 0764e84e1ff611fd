"""Learners: tabular minimax-Q (the paper's Algorithm 1) and deep minimax-Q, both
:class:`Learner`. They never read transition probabilities."""

from deepcsrl.learn.deep import DeepConfig, DeepLearner, train_deep
from deepcsrl.learn.protocol import Learner
from deepcsrl.learn.tabular import TabularConfig, TabularLearner, train_tabular

__all__ = ["DeepConfig", "DeepLearner", "Learner", "TabularConfig", "TabularLearner",
           "train_deep", "train_tabular"]
