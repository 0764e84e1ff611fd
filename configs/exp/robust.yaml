# @package _global_
# The robust experiment: python scripts/solve.py +exp=robust (or scripts/train.py +exp=robust).
defaults:
  - override /game: robust
  - override /spec: phi1

# Learning uses (γ_C, γ_B, γ) = (0.99, 0.999, 0.99999) instead of the paper's (0.99, 0.9999,
# 0.999999): values build up over ~1/(1-γ_B) B-visits, so ten times fewer. Allowed because the
# exact module certifies that the discounted-optimal strategy under them is still optimal where
# learning is judged (python scripts/solve.py +exp=robust prints the check; train_result.json holds
# it as configured_discounts_optimal). Override with discounts.gamma_b=... for other settings.
# robust: optimal at every state with these discounts, as with the paper's.
discounts:
  gamma_c: 0.99
  gamma_b: 0.999
  gamma: 0.99999
