# The paper's robust-control case study (Section V-A): the environment perturbs the robot's moves.
# layout: one row per line, one character per cell: '.' empty, '#' obstacle, 'T' absorbing.
# labels: one row per line, one proposition set per cell, e.g. {b,d} or {}.
# Rows are listed top to bottom (row 0 first), columns left to right.
name: robust
layout: |
  ..#..
  .....
  .....
  .....
  .....
labels: |
  {b,d} {c,d} {}  {b,d} {c,d}
  {e}   {e}   {e} {e}   {e}
  {e}   {e}   {e} {e}   {e}
  {e}   {e}   {}  {e}   {e}
  {e}   {b,e} {e} {c,e} {e}
