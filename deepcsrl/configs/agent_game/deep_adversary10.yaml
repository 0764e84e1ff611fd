# @package _global_
# Deep minimax-Q on the N = 10 adversary grid (used with game=adversary10 and agent=deep, e.g.
# +exp=adversary10): the 5x5 adversary recipe (agent_game/deep_adversary.yaml: 64 plays x
# 128-step returns, eps-z-greedy, 8 gradient steps, no advantage learning, plays restarted at the
# dead sink, a weight average) with the factored grid encoding (robot and adversary row and
# column), which generalises across cells where one embedding per game state does not (session
# 3: one-hot certified 0 through 4.5e7 steps, grid 0.36 at the start from 2.4e7 steps on).
# Session 14 (issue 9; the README's larger-grids table): on 1.6e8 steps the FINAL strategy
# certified 0.3465 at the start (0.96x the optimum 0.36) and grid mean 0.170 (0.89x) on seed 0,
# 0.36 and 0.108 (0.57x: a plateau from 4e7 steps on) on seed 1, ~32 minutes each side by side;
# on the recipe's 2.4e8 steps seed 0 reached 0.36 / 0.175 (0.92x) at 1.4e8-2.0e8 and fell to
# 0.34 / 0.134 by the end. Session 19: with the recipe's step size held for three quarters of
# the run (inherited, learning_rate_decay 0.25) seed 0 ended at 0.335 / 0.153 (0.93x / 0.80x;
# 0.36 / 0.173 at 1.0e8, before the decay) and seed 1 at 0.36 / 0.156 (1.0x / 0.82x): the worse
# seed's grid mean up from 0.57x, seed 0's down. The bar (0.99x at the start, 0.9x on the grid)
# is not met. Session 25 (docs/findings.md): ending at 1e8 steps, a step size of 2e-3, and the
# adversary's offsets as features (encoding: grid_relative) each alone peaked near 1e8 steps and
# ended lower; both together (the schedule ended at 1e8 steps with eps's course unchanged, the
# step size annealed from 7.5e7) ended seed 0 at 0.36 / 0.1739 (1.0x / 0.910x: the bar met) and
# seed 1 at 0.3475 / 0.1706 (0.965x / 0.893x), ~20 minutes each two at a time: the default now.
# Session 26: seed 2 ended at 0.36 / 0.1607 (1.0x / 0.841x); on seed 1, 12 gradient steps,
# batches of 4096, eps_end 0.1 and gamma_b 0.995 all ended lower (docs/findings.md). Seed 1
# misses the start by one state: robot (0, 8) with the adversary right below, where the wait
# (N) is 10% better than E and the network ranks them 1e-4 apart. Session 33: the weight average
# over 3e7 env steps instead of the recipe's 2e7 ended seed 0 at 0.36 / 0.1741 (1.0x / 0.911x)
# and seed 1 at 0.36 / 0.1742 (1.0x / 0.912x), 1,616 / 1,598 s two at a time: the bar met on both
# (2e7 missed seed 1's start, 4e7 lagged both grids, session 31): the default now. It is the one
# of this session's settings that met both seeds, chosen between the two measured before it.
defaults:
  - deep_adversary
  - _self_

agent:
  encoding: grid_relative  # agent.encoding=grid (session 14-24's) or one_hot to compare
  total_steps: 100_000_000
  exploration_fraction: 0.8  # eps falls over 8e7 steps, as on the 1.6e8-step schedule before
  average_horizon: 30_000_000  # the strategy read from a 3e7-step weight average (session 33)

# Deep learns with adversary's faster discounts (exp/adversary.yaml), as the recipe does at N = 5:
# their discounted-optimal strategy is optimal at the start, and its grid mean is 0.9966x the
# optimum's, the same as with the paper's discounts (python scripts/solve.py +exp=adversary10
# prints the check). Tabular keeps the paper's, with which its curriculum was tuned (with the
# faster ones, session 11, seed 1 ended at 0 / 0.26x).
discounts:
  gamma_c: 0.99
  gamma_b: 0.999
  gamma: 0.99999
