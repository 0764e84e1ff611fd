# A user-style map (not a case study) for the adversary dynamics: the robot starts on g (top left)
# and must reach h (bottom right) without being caught (a), the adversary starting between them.
# Its optimum is low (0.0727 at the start): a reach-avoid game the adversary nearly always wins.
# Session 36 trained on it (README, "How the defaults do on games they were not tuned on"):
#   python scripts/train.py +exp=adversary game.map=examples/chase.yaml 'game.start=[0,0]' \
#       'game.adversary_start=[3,2]' 'spec.formula="!a U (g & (!a U h))"'
name: chase
layout: |
  .....
  .#.#.
  .....
  .#.#.
labels: |
  {g} {}  {}  {}  {}
  {}  {}  {}  {}  {}
  {}  {}  {}  {}  {}
  {}  {}  {}  {}  {h}
