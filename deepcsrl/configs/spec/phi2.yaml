# The paper's phi_2: phi_1, and never share a cell with the adversary (a).
formula: (GF b & GF c & (FG d | FG e)) & G !a
