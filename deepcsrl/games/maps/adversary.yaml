# The paper's avoiding-adversary case study (Section V-B): four safe zones, two corridors between
# the top and the bottom, absorbing traps beside the corridors.
# layout: one row per line, one character per cell: '.' empty, '#' obstacle, 'T' absorbing.
# labels: one row per line, one proposition set per cell, e.g. {b,d} or {}.
# Rows are listed top to bottom (row 0 first), columns left to right.
name: adversary
layout: |
  ..#..
  T.T.T
  #.#.#
  .....
  .....
labels: |
  {b,d} {c,d} {} {c,d} {b,d}
  {}    {}    {} {}    {}
  {}    {}    {} {}    {}
  {c,e} {}    {} {}    {c,e}
  {b,e} {}    {} {}    {b,e}
