# The paper's robust-control case study (Section V-A): 5x5 grid, the environment perturbs moves.
dynamics: robust       # robust | adversary
map: robust            # a shipped map name (deepcsrl/games/maps/) or a path to a map file
size: null             # only for map: adversary_family, the N of the N x N map
start: [0, 0]          # robot's start cell (row, column), controller to move
adversary_start: null  # game.dynamics=adversary only: the adversary's start cell [row, column]
