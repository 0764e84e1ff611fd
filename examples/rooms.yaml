# A user-style map (not a case study) for the robust dynamics: a two-pair formula's goals a (top
# left), b (bottom left) and c (top right), and an absorbing cell s (bottom right) that traps
# the robot. Session 36 trained on it with the defaults (README, "How the defaults do on games
# they were not tuned on"): the final check then misread a certified-1.0 greedy strategy.
#   python scripts/train.py game.map=examples/rooms.yaml 'game.start=[2,2]' \
#       'spec.formula="(GF a & GF b) | (GF c & FG !a)"'
name: rooms
layout: |
  ..#..
  .....
  .#.#.
  .....
  ..#.T
labels: |
  {a} {}  {}  {}  {c}
  {}  {}  {}  {}  {}
  {}  {}  {}  {}  {}
  {}  {}  {}  {}  {}
  {b} {}  {}  {}  {s}
