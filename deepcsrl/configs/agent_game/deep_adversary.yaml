# @package agent
# Deep minimax-Q on the 5x5 adversary case study (game=adversary, agent=deep: +exp=adversary).
# The defaults (consistent targets, 32 gradient steps) are robust's; on adversary they certified 0.
# What certified the optimum here (README's results table lists every seed): 8 gradient steps per
# iteration without consistent targets or relabeling (session 6's recipe, which stalled at
# 0.144-0.16), plus three things found in session 12: 128-step returns from 64 plays (the top
# zone's value builds over ~1/(1-gamma_B) laps, and longer returns carry it in fewer backups),
# eps-z-greedy exploration (mu = 2: an exploratory action repeats for a zeta-distributed number
# of moves, so "press N against the wall and wait", the optimal play there, is tried and its
# return evaluated as a whole), and plays restarted where they enter the dead sink of G !a.
# Session 13 dropped advantage learning (beta 0.9 until then): with it the start certified the
# optimum on seeds 0, 1 and 2 but the grid mean stayed at 0.53-0.93x of the optimum's, its
# widened gaps holding wrong actions in the bottom zone; without it seeds 0, 1 and 2 ended at 0.2
# at the start and 0.987x, 0.977x, 0.959x on the grid (39-40 minutes each).
# Session 19: the step size held at 1e-3 for the first three quarters and annealed to 0 over the
# last quarter (it fell linearly over the whole run until then): the FINAL strategy certified 0.2
# at the start and 0.990x, 0.971x, 0.982x the optimum's grid mean on seeds 0, 1 and 2, each
# holding 0.2 from 1.2e8 steps on (seed 2 had ended at 0.932x on the grid); seed 3 ended at 0.18
# and 0.910x (the README's results table).
learning_rate_decay: 0.25
total_steps: 240_000_000
num_envs: 64
n_step: 128
gradient_steps: 8
action_gap: 0.0
consistent: false
relabel: false
exploration_repeat_mu: 2.0
restart_dead: true
fused_adam: true
average_horizon: 20_000_000
eval_every: 20_000_000  # the measured runs certified every 2e7 steps (0.1-2 s each)
