# deepcsrl's root config. Pick an experiment with +exp=NAME (configs/exp/), or the parts:
#   python scripts/solve.py game=adversary spec=phi2
defaults:
  - _self_              # first: what follows may set this file's options for its case
  - game: robust
  - spec: phi1
  - agent: deep         # or agent=tabular (the paper's Algorithm 1)
  - optional agent_game: ${agent}_${game}  # an agent's own settings for a game, if it has any

seed: 0
device: cpu            # cpu or cuda (learners; the exact solver always runs on the CPU)
threads: 1             # torch CPU threads: the batched ops are small, one thread is fastest
                       # (2 threads ran 4.5x slower next to another busy process); null = torch's

# The reward/discount scheme of the paper's Theorem 1: reward 1-gamma_b in B states, discount
# gamma_b there, gamma_c in C states, gamma elsewhere. Needs 0 < gamma_c < gamma_b < gamma < 1.
# The defaults are the paper's (1-eps, 1-eps^2, 1-eps^3 with eps = 0.01).
discounts:
  gamma_c: 0.99
  gamma_b: 0.9999
  gamma: 0.999999

automaton:
  max_states: 10000    # refuse LTL formulas whose deterministic Rabin automaton is larger
  timeout_s: 60        # give up on a formula whose translation by Spot takes longer (null: no limit)

product:
  max_states: 20000000 # refuse products predicted to be larger (checked before building)

solve:
  # Discounts tried after the configured ones when the bounds on the optimum do not meet; the
  # configured ones come first. Tighter than 1-1e-9 the linear solves lose precision.
  tighter_discounts:
    - [0.999, 0.999999, 0.999999999]
  tolerance: 1.0e-9    # lower and upper bound closer than this count as equal
  # Solved optima are kept here, one file per content key (game and automaton arrays, discounts,
  # tolerance), and reused by solve and train; null: always solve. Safe to delete.
  cache_dir: ${oc.env:DEEPCSRL_CACHE_DIR,'~/.cache/deepcsrl'}

exact:
  # How certifications solve maximal reachability in MDPs: storm (stormpy >= 2, optimistic value
  # iteration, answers accepted only with Storm's own bounds within 1e-10: seconds at N = 20),
  # native (policy iteration with sparse linear solves: seconds at N = 20 too), auto (a run's
  # certifications of learned strategies native first, the optimum's Storm first; each falls
  # back to the other where it gives up; without stormpy native). The optimum's upper bound is
  # solved natively except with storm (value iteration is slow there). They agree to ~1e-12.
  backend: auto

train:
  eval_every: ${agent.eval_every}  # env steps between certifications of the greedy strategy
                              # (each agent's own default: tabular 5e7, deep 4e6)
  log_every: 100              # iterations (of num_envs steps) between TensorBoard scalars
  progress_every_s: 30        # seconds between progress lines when stderr is not a terminal
                              # (on a terminal: a progress bar)
  checkpoint_every_s: 180     # seconds between checkpoints (also written at the end)
  resume: false               # continue from the run dir's checkpoint.pt
  overwrite: false            # start afresh in a run dir that already holds a run's results
  stop_after_steps: null      # stop early (as if interrupted) after this many env steps
  background_certification: auto  # certify in another process while the learner goes on: true,
                              # false, or auto (from 20,000 product states on); the final
                              # strategy is always certified in the training process
  optimum: solve              # solve: the exact optimum first (cached in solve.cache_dir), to judge
                              # the learned strategies against; skip: train without it (every
                              # strategy is still certified; the optimum is reported unknown)
  figure_every_eval: true     # add the strategy figure to TensorBoard at every evaluation
  tolerance: 0.0              # 0: the run's strategy is the greedy one; > 0: the controller mixes
                              # uniformly over game actions within tolerance*|max Q| of the best
  report_tolerances: []       # also certify the mixed strategy at these tolerances (history, TB);
                              # each costs one more certification per evaluation
  final_check: true           # with tolerance 0, simulate the final greedy strategy from the start
                              # (model-free: plays of the learner's simulator); where it accepts
                              # clearly less than half its value at the start, the final strategy
                              # is the mixed one of final_check_tolerances that plays best
                              # (deepcsrl/learn/final_check.py; train_result.json strategy.final_check)
  final_check_tolerances: [0.001, 0.01, 0.05]
  final_check_plays: 1024     # plays of 2 x agent.episode_length steps each (burn-in, then window)

hydra:
  run:
    dir: outputs/${hydra:job.name}/${now:%Y-%m-%d_%H-%M-%S.%f}  # unique: microseconds
  sweep:  # -m (multirun): one subdir per run, each with its own results and tensorboard/
    dir: outputs/${hydra:job.name}/multirun/${now:%Y-%m-%d_%H-%M-%S.%f}
    subdir: ${hydra.job.num}
  job:
    chdir: false
