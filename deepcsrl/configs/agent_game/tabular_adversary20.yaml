# @package agent
# Tabular minimax-Q on the N = 20 adversary grid (used with game=adversary20 and agent=tabular).
# One certification at N = 20 takes 2-4 minutes (500,528 product states, in the background
# process), while the default 5e7 steps between them are ~1 minute of learning: the learner
# would wait for most of the run. 2e8 gives 6 evaluations and the final one over 1.2e9 steps.
eval_every: 2e8
