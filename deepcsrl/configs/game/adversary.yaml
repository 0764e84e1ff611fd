# The paper's avoiding-adversary case study (Section V-B): 5x5 grid, a second agent hunts the robot.
dynamics: adversary
map: adversary
size: null
start: [0, 3]            # robot's start cell (row, column), controller to move
adversary_start: [4, 1]  # adversary's start cell
