# The paper's phi_1: visit b and c infinitely often and eventually stay in d or in e.
formula: GF b & GF c & (FG d | FG e)
