# Deep minimax-Q (DQN-style): a Q-network over product states, replay on the device, target
# network, double Q-learning (argmax at controller states, argmin at environment states).
name: deep
total_steps: 40000000    # environment steps over all plays (relabeled siblings do not count);
                         # robust certifies by then, adversary needs more (README)
eval_every: 4000000      # env steps between certifications (train.eval_every)
num_envs: 256            # plays stepped at once
episode_length: 1000     # steps before truncation (not terminal); restarts in a random state
n_step: 32               # steps per play per iteration; returns run on through greedy steps only
relabel: true            # counterfactual relabeling: each game step also for every DRA state/copy
encoding: one_hot        # one_hot (embedding of the game state), grid (one per coordinate), or
                         # product (one per product state: nothing shared across DRA states)
hidden: 64               # width of the MLP (64 x 1 layer learned faster per second than 128 x 2)
layers: 1                # ReLU layers after the summed feature embeddings
buffer_size: 1000000     # replay capacity in transitions (kept on the training device)
batch_size: 2048         # transitions per gradient step
learning_starts: 50000   # transitions in the buffer before the first gradient step
gradient_steps: 32       # per iteration (num_envs * n_step env steps); with 8 the values on robust
                         # stayed at 0.32 where the exact value is 0.70 (too few updates per sample)
learning_rate: 0.001     # Adam, at the start ...
learning_rate_end: 0.0   # ... falling linearly to this over total_steps: the final strategy is read
                         # from frozen weights (robust, seed 0: grid mean 0.958 vs 0.95 with 1e-4)
target_tau: 0.05         # Polyak weight per target update; 1.0 = hard copy
target_update_every: 1   # gradient steps between target updates
double_q: true           # online network picks the next action, target network values it
action_gap: 0.0          # advantage learning β: widens action gaps by 1/(1-β), keeps the best action
consistent: true         # self-loop-consistent n-step targets: a run back to its start state
                         # bootstraps the action it took (a held stall is worth ~0, not ~V)
clamp_targets: true      # clip the bootstrapped value into the value range [0, 1] (unscaled)
loss: mse                # mse regresses the mean of stochastic targets; huber is biased towards
                         # their median once errors exceed huber_delta (measured: 0.86 for 0.57)
huber_delta: 1.0         # in scaled units (a B visit's reward is 1 at the default scale)
max_grad_norm: 10.0      # gradient clipping (global norm)
fused_adam: false        # Adam as one fused kernel: 1.3-1.4x env steps/s (3.9x at N = 20, one-hot),
                         # but other rounding: the defaults' results were measured without it
epsilon_start: 0.2       # ε-greedy for both players, linear over exploration_fraction ...
epsilon_end: 0.05        # ... of total_steps, then constant
exploration_fraction: 0.5
reward_scale: null       # global factor on rewards; null = 1/(1-gamma_b); values are reported unscaled
