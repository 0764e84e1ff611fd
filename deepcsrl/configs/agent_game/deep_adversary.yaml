# @package agent
# Deep minimax-Q on the 5x5 adversary case study (game=adversary, agent=deep: +exp=adversary).
# The defaults (consistent targets, 32 gradient steps) are robust's; on adversary they certified 0.
# What certified the optimum at the start here (session 12, seed 0: 0.2 from 4e7 steps to the end,
# 0 wrong states at 1.8e8; the README's results table lists every seed): advantage learning
# (beta 0.9) and 8 gradient steps per iteration without consistent targets or relabeling (session
# 6's recipe, which stalled at 0.144-0.16), plus three things: 128-step returns from 64 plays (the
# top zone's value builds over ~1/(1-gamma_B) laps, and longer returns carry it in fewer
# backups), eps-z-greedy exploration (mu = 2: an exploratory action repeats for a zeta-distributed
# number of moves, so "press N against the wall and wait", the optimal play there, is tried and
# its return evaluated as a whole), and plays restarted where they enter the dead sink of G !a.
total_steps: 240_000_000
num_envs: 64
n_step: 128
gradient_steps: 8
action_gap: 0.9
consistent: false
relabel: false
exploration_repeat_mu: 2.0
restart_dead: true
fused_adam: true
average_horizon: 20_000_000
eval_every: 20_000_000  # the measured runs certified every 2e7 steps (0.1-2 s each)
