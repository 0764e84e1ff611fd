# @package _global_
# The adversary experiment: python scripts/solve.py +exp=adversary (or scripts/train.py +exp=adversary).
defaults:
  - override /game: adversary
  - override /spec: phi2
