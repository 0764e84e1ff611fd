# @package agent
# Deep minimax-Q on the N = 20 adversary grid (used with game=adversary20 and agent=deep, e.g.
# +exp=adversary20). The factored grid encoding (robot and adversary row and column) generalises
# across cells where one embedding per game state does not: at N = 10 it certified 0.36 at the
# start (the optimum) from 2.4e7 steps on, the one-hot encoding 0 through 4.5e7 steps, and it
# steps 2.5x faster (measured in session 3, issue 9; the README's "Per-game agent settings").
# Override with agent.encoding=one_hot.
encoding: grid
# One certification at N = 20 takes 2-4 minutes (500,528 product states, in the background
# process); at the default 4e6 steps (2-3 minutes of learning here) the learner waited for each.
eval_every: 1e7
total_steps: 40_000_000  # the measured run's (the deep default was 4e7 until session 21)
