# The adversary family at N = 10 (see deepcsrl.games.adversary_family_map): corner safe zones,
# corridors with traps, an open lower area. N = 5 is the paper's map.
dynamics: adversary
map: adversary_family
size: 10
start: [0, 8]
adversary_start: [9, 1]
