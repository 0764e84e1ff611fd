# @package _global_
# Deep minimax-Q on the N = 20 adversary grid (used with game=adversary20 and agent=deep, e.g.
# +exp=adversary20): the N = 10 recipe as it is (agent_game/deep_adversary10.yaml: the 5x5
# adversary recipe with the grid encoding and the adversary's offsets from the robot, adversary's
# faster discounts, 1e8 steps, evaluations every 2e7). Their discounted-optimal strategy is
# optimal at the start at N = 20 too, 0.9883x the optimum's grid mean (python scripts/solve.py
# +exp=adversary20 prints the check).
# Session 26 (seed 0; README's larger-grids table): FINAL 0.4752 at the start (0.974x the optimum
# 0.488) and grid mean 0.1923 (0.818x of 0.2352), 1,556 s beside a benchmark. On 2e8 steps
# (agent.total_steps=200000000) it peaked at 0.2051 (0.872x) at 1e8 and ended at 0.4624 / 0.1763
# (0.948x / 0.750x), 2,961 s. Until session 25: the robust-style defaults with the grid encoding
# on 4e7 steps, 0.488 / 0.015 (best 0.147).
defaults:
  - deep_adversary10
  - _self_

# N = 10's 3e7-step weight average (session 33) was not measured here: keep the 2e7 that the
# figures above were measured with.
agent:
  average_horizon: 20_000_000
