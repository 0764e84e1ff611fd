# @package _global_
# The adversary20 experiment: python scripts/solve.py +exp=adversary20 (or scripts/train.py +exp=adversary20).
defaults:
  - override /game: adversary20
  - override /spec: phi2
