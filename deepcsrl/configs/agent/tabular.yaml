# Tabular minimax-Q (the paper's Algorithm 1), vectorized over num_envs plays.
name: tabular
total_steps: 1200000000  # environment steps over all plays (about 8-10 minutes on one core)
eval_every: 50000000     # env steps between certifications (train.eval_every)
num_envs: 4096           # plays stepped at once
episode_length: 1000     # steps before truncation (not terminal); restarts in a random state
epsilon_start: 0.5       # ε-greedy for both players, linear from start to end (the paper's)
epsilon_end: 0.05
alpha_start: 0.5         # learning rate, linear from start to end (the paper's)
alpha_end: 0.0           # the paper: 0.05; decaying to 0 freezes the values, so the final greedy
                         # strategy is the converged one instead of one that still flips
q_init: 0.0              # initial Q of every entry (1.0 is optimistic: values are probabilities)
action_gap: 0.0          # advantage learning β: widens action gaps by 1/(1-β), keeps the best action
relabel: false           # counterfactual relabeling of each game step for every DRA state and copy
rollout_length: 1        # steps each play takes between updates (1: the paper's update after each)
lam: 0.0                 # λ-returns over a rollout through greedy steps (0: one-step, the paper's)
