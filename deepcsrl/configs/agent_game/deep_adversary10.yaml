# @package agent
# Deep minimax-Q on the N = 10 adversary grid (used with game=adversary10 and agent=deep, e.g.
# +exp=adversary10). The factored grid encoding (robot and adversary row and column) generalises
# across cells where one embedding per game state does not: at N = 10 it certified 0.36 at the
# start (the optimum) from 2.4e7 steps on, the one-hot encoding 0 through 4.5e7 steps, and it
# steps 2.5x faster (measured in session 3, issue 9; the README's "Per-game agent settings").
# Override with agent.encoding=one_hot.
encoding: grid
