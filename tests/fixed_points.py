"""Fixed points of the operators learners follow, computed model-based for tests."""

import numpy as np

from deepcsrl.exact import evaluate_strategy, q_values, solve_discounted
from deepcsrl.games import CONTROLLER


def consistent_fixed_point(product, iterations=20000, tolerance=1e-13):
    """Value iteration of the two-step consistent operator, from the standard ``Q*``."""
    P, A, _ = product.successors.shape
    mask, controller = product.action_mask, product.owner == CONTROLLER
    reward, discount = product.reward_discount(np.arange(P)[:, None], np.arange(A)[None, :])
    succ, prob = product.successors, product.probabilities
    q = np.where(mask, q_values(product, solve_discounted(product).values), np.nan)
    for _ in range(iterations):
        v = np.where(controller, np.nanmax(np.where(mask, q, -np.inf), 1),
                     np.nanmin(np.where(mask, q, np.inf), 1))
        standard = np.where(mask, reward + discount * (prob * v[succ]).sum(2), np.nan)
        choice = np.where(mask, standard, np.inf).argmin(1)  # the environment's greedy action
        new = standard.copy()
        for a in range(A):
            x = np.flatnonzero(controller & mask[:, a])
            y = succ[x, a]  # [m, K]
            b = choice[y]
            back = succ[y, b] == x[:, None, None]  # [m, K, K]
            after = np.where(back, q[x, a][:, None, None], v[succ[y, b]])
            through_env = reward[y, b] + discount[y, b] * (prob[y, b] * after).sum(2)
            direct = np.where(y == x[:, None], q[x, a][:, None], v[y])
            w = np.where(controller[y], direct, through_env)
            new[x, a] = reward[x, a] + discount[x, a] * (prob[x, a] * w).sum(1)
        change = np.nanmax(np.abs(new - q))
        q = new
        if change < tolerance:
            break
    return q


def greedy_controller(product, q):
    strategy = np.where(product.action_mask, q, -np.inf).argmax(1)
    return np.where(product.owner == CONTROLLER, strategy, 0)


def assert_optimal(product, solution, atol=1e-10):
    """Both players' strategies achieve the best one-step look-ahead of the values, and the
    values are those of the strategies."""
    q = q_values(product, solution.values)
    chosen = q[np.arange(product.num_states), solution.strategy]
    controller = product.owner == CONTROLLER
    best_max = np.where(product.action_mask, q, -np.inf).max(axis=1)
    best_min = np.where(product.action_mask, q, np.inf).min(axis=1)
    np.testing.assert_allclose(chosen[controller], best_max[controller], atol=atol)
    np.testing.assert_allclose(chosen[~controller], best_min[~controller], atol=atol)
    np.testing.assert_allclose(evaluate_strategy(product, solution.strategy), solution.values,
                               atol=atol)


def assert_same_solution(product, solution, reference, atol=1e-10):
    """``solution`` has ``reference``'s values and strategies optimal for both players."""
    np.testing.assert_allclose(solution.values, reference.values, atol=atol)
    assert_optimal(product, solution, atol)
