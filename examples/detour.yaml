# A user-style map (not a case study) for the robust dynamics: goals a (top left) and b (bottom
# right), a wall across the second row and a trap t in the middle row, so the way between the
# goals runs past the trap or round the wall. Session 36 trained on it with the defaults and with
# +exp=robust (README, "How the defaults do on games they were not tuned on"):
#   python scripts/train.py game.map=examples/detour.yaml 'game.start=[2,0]' \
#       'spec.formula="GF a & GF b & G !t"'
name: detour
layout: |
  ......
  .####.
  ......
  .#..#.
  ......
labels: |
  {a} {}  {}  {}  {}  {}
  {}  {}  {}  {}  {}  {}
  {}  {}  {t} {t} {}  {}
  {}  {}  {}  {}  {}  {}
  {}  {}  {}  {}  {}  {b}
