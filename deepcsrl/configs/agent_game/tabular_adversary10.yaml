# @package agent
# Tabular minimax-Q on the N = 10 adversary grid (used with game=adversary10 and agent=tabular,
# e.g. +exp=adversary10 agent=tabular). With the paper's discounts, which this experiment learns
# with, tabular values never left ~0 in 1.2e9 steps (certified 0 at the start and on the grid).
# The discount curriculum (horizons shortened 90-fold, grown back over the first quarter) and a
# 2.4e9-step schedule (~17 minutes alone on one core) certified, at the end, 0.349 at the start
# and grid mean 0.178 (0.97x and 0.93x the optimum; seed 1: 0.90x and 0.85x); 1.2e9 steps with
# it: 0.80x and 0.83x (session 9, issue 9; the README's larger-grids table).
horizon_shortening: 90
total_steps: 2_400_000_000
# Plays that enter the dead sink of G !a restart instead of spending the rest of their episode
# there (65% of the steps of optimal play at N = 10): seed 0 0.954x / 0.915x, seed 1 0.980x /
# 0.948x the optimum at the start / on the grid (session 12, two runs side by side, ~1,490 s each).
restart_dead: true
