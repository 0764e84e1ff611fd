# A user-style map (not a case study) for the adversary dynamics: the paper's adversary layout
# widened to six columns, with its safe zones in the four corners. Session 29 trained on it with
# +exp=adversary (README, "Your own map and formula").
name: hide
layout: |
  ..#...
  T.T..T
  #.##.#
  ......
  ......
labels: |
  {b,d} {c,d} {} {c,d} {} {b,d}
  {}    {}    {} {}    {} {}
  {}    {}    {} {}    {} {}
  {c,e} {}    {} {}    {} {c,e}
  {b,e} {}    {} {}    {} {b,e}
