"""Model-based ground truth: the discounted game solved exactly, certified satisfaction
probabilities of strategies, and bounds on the optimum. Never used by learners."""

from deepcsrl.exact.certify import (
    OptimumBounds,
    best_response_probability,
    certified_probability,
    optimum_bounds,
    upper_bound_from_environment,
)
from deepcsrl.exact.discounted import (
    DiscountedSolution,
    evaluate_strategy,
    q_values,
    solve_discounted,
    value_iteration,
)

__all__ = [
    "DiscountedSolution",
    "OptimumBounds",
    "best_response_probability",
    "certified_probability",
    "evaluate_strategy",
    "optimum_bounds",
    "q_values",
    "solve_discounted",
    "upper_bound_from_environment",
    "value_iteration",
]
