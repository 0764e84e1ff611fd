"""Model-free simulation of product games: a batched torch environment and a Gymnasium view.
Neither exposes transition probabilities to learners."""

from deepcsrl.envs.batched import BatchedProductEnv, Step
from deepcsrl.envs.gym_env import ENV_ID, ProductGameEnv

__all__ = ["ENV_ID", "BatchedProductEnv", "ProductGameEnv", "Step"]
