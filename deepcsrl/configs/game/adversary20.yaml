# The adversary family at N = 20 (see deepcsrl.games.adversary_family_map): corner safe zones,
# corridors with traps, an open lower area. N = 5 is the paper's map.
dynamics: adversary
map: adversary_family
size: 20
start: [0, 18]
adversary_start: [19, 1]
