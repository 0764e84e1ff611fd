# A user-style map (not a case study): robust dynamics, goals g (top right) and h (bottom left), a
# trap t in the middle, two obstacles. Session 29 trained on it with the defaults (README,
# "Your own map and formula").
name: patrol
layout: |
  .....
  .#...
  ...#.
  .#...
  .....
labels: |
  {}  {}  {}  {}  {g}
  {}  {}  {}  {}  {}
  {}  {}  {t} {}  {}
  {}  {}  {}  {}  {}
  {h} {}  {}  {}  {}
