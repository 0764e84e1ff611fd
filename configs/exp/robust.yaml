# @package _global_
# The robust experiment: python scripts/solve.py +exp=robust (or scripts/train.py +exp=robust).
defaults:
  - override /game: robust
  - override /spec: phi1
