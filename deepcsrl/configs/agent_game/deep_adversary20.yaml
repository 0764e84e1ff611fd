# @package _global_
# Deep minimax-Q on the N = 20 adversary grid (used with game=adversary20 and agent=deep, e.g.
# +exp=adversary20): the N = 10 recipe (agent_game/deep_adversary10.yaml: the 5x5 adversary
# recipe with the grid encoding and the adversary's offsets from the robot, adversary's faster
# discounts) on a schedule stretched to what fits in an hour on 2 CPU cores. Their discounted-
# optimal strategy is optimal at the start at N = 20 too, 0.9883x the optimum's grid mean
# (python scripts/solve.py +exp=adversary20 prints the check).
# Session 26 (seed 0, beside one other run; 2,961 s): FINAL 0.4624 at the start (0.948x the
# optimum 0.488) and grid mean 0.1763 (0.750x of 0.2352), peak 0.2051 (0.872x) at 1e8 steps;
# one evaluation (1.2e8) could not be certified (logged, the run went on). Until session 25 the
# robust-style defaults with the grid encoding on 4e7 steps: 0.488 / 0.015 (best 0.147).
defaults:
  - deep_adversary10
  - _self_

agent:
  total_steps: 200_000_000
  exploration_fraction: 0.8  # eps falls over 1.6e8 steps; the step size is held to 1.5e8
  # One certification at N = 20 takes 10-40 s (500,528 product states, in the background
  # process): every 2e7 steps, ten in a run.
  eval_every: 20_000_000
