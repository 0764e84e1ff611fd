# @package _global_
# The adversary10 experiment: python scripts/solve.py +exp=adversary10 (or scripts/train.py +exp=adversary10).
defaults:
  - override /game: adversary10
  - override /spec: phi2
