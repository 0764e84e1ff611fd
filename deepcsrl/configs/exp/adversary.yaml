# @package _global_
# The adversary experiment: python scripts/solve.py +exp=adversary (or scripts/train.py +exp=adversary).
defaults:
  - override /game: adversary
  - override /spec: phi2

# Learning uses (γ_C, γ_B, γ) = (0.99, 0.999, 0.99999) instead of the paper's (0.99, 0.9999,
# 0.999999): values build up over ~1/(1-γ_B) B-visits, so ten times fewer. Allowed because the
# exact module certifies that the discounted-optimal strategy under them is still optimal where
# learning is judged (python scripts/solve.py +exp=adversary prints the check; train_result.json holds
# it as configured_discounts_optimal). Override with discounts.gamma_b=... for other settings.
# adversary: optimal at the start and within 1.3e-5 on every grid cell, as with the paper's
# discounts (neither is optimal at every state: max gaps 0.3 here, 0.012 with the paper's).
discounts:
  gamma_c: 0.99
  gamma_b: 0.999
  gamma: 0.99999
