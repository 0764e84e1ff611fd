# @package _global_
# The robust experiment: python scripts/solve.py +exp=robust (or scripts/train.py +exp=robust).
defaults:
  - override /game: robust
  - override /spec: phi1

# Learning uses (γ_C, γ_B, γ) = (0.9, 0.99, 0.9999) instead of the paper's (0.99, 0.9999,
# 0.999999): values build up over ~1/(1-γ_B) B-visits, a hundred times fewer, and a stall costs
# 1-γ² = 2e-4 of the value instead of 2e-6. Allowed because the exact module certifies that the
# discounted-optimal strategy under them is optimal at every state (python scripts/solve.py
# +exp=robust prints the check; train_result.json holds it as configured_discounts_optimal).
# (0.9, 0.99, 0.999) is not: its discounted-optimal strategy certifies 0. Override with
# discounts.gamma=... for other settings.
discounts:
  gamma_c: 0.9
  gamma_b: 0.99
  gamma: 0.9999
