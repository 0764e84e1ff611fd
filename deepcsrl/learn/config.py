"""The learners' options as plain dataclasses: the defaults of ``agent=deep`` and
``agent=tabular`` (registered as Hydra structured configs by :mod:`deepcsrl.configs.schema`).

Kept apart from the learners so that reading a config imports no torch: ``solve`` and the
config tools compose the same options without it (torch's import was ~2 s of ``solve.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from deepcsrl.games.game import CONTROLLER, ENVIRONMENT
from deepcsrl.options import check_ranges


@dataclass
class DiscountCurriculum:
    """The discount curriculum's options, shared by both learners' configs (which extend this)."""

    horizon_shortening: float = 1.0
    """Discount curriculum: learn first with every horizon ``1/(1−γ)`` of the product's
    discounts divided by this (≥ 1; 1 keeps them), growing back geometrically to the product's
    own over ``horizon_fraction`` of ``total_steps`` (see :func:`learning_discounts`); the run
    is judged by the product's."""
    horizon_fraction: float = 0.25
    """Fraction of ``total_steps`` over which the discount curriculum ends."""

    CURRICULUM_RANGES: ClassVar[dict] = {"horizon_shortening": (1, None, "[)"),
                                         "horizon_fraction": (0, 1, "(]")}
    """Allowed values (part of each learner config's ``RANGES``)."""


@dataclass
class PlayOptions(DiscountCurriculum):
    """How the plays run, shared by both learners' configs (which extend this)."""

    episode_length: int = 1000
    """Steps before an episode is truncated (not terminal) and restarts in a random state."""
    restart_dead: bool = False
    """End a play that enters a dead state (its DRA state can never earn reward or accept again:
    worth exactly 0) and restart it elsewhere, instead of spending the rest of the episode
    there (see :class:`~deepcsrl.envs.batched.BatchedProductEnv`)."""
    evaluated_starts: float = 0.0
    """Share of episode starts drawn among the states an evaluation certifies (the start and
    the grid's cells), the rest uniformly among all states (``focus_share`` of
    :class:`~deepcsrl.envs.batched.BatchedProductEnv`)."""
    tie_break: str = "first"
    """Which of exactly tied best actions greedy play, targets and the run's strategy take:
    ``first``, the lowest action index (``argmax``'s rule; what every figure in README was
    measured with), or ``ranked``, a fixed order per state drawn by a hash of state and action
    (:func:`~deepcsrl.envs.batched.tie_ranks`), so that no action (N, a stall against the top
    wall) is favoured wherever a Q-table's initial values or a dead state's zeros tie."""

    def check_play_choices(self) -> None:
        if self.tie_break not in TIE_BREAKS:
            raise ValueError(f"tie_break={self.tie_break!r} is not one of {TIE_BREAKS}")

    PLAY_RANGES: ClassVar[dict] = {"episode_length": (1, None, "[]"),
                                   "evaluated_starts": (0, 1, "[]"),
                                   **DiscountCurriculum.CURRICULUM_RANGES}
    """Allowed values (part of each learner config's ``RANGES``)."""


LOSSES = ("huber", "mse")
TIE_BREAKS = ("first", "ranked")
"""``tie_break`` (:func:`deepcsrl.envs.batched.tie_rank_table`)."""
REPEAT_RETURNS = {"both": (CONTROLLER, ENVIRONMENT), "controller": (CONTROLLER,),
                  "environment": (ENVIRONMENT,), "none": (), "bounds": ()}
"""``repeat_returns`` → the players whose n-step targets run on through their own repeats
(``bounds``: nobody's; the returns through both players' repeats bound them instead)."""
UNCORRECTED_RETURNS = {name: REPEAT_RETURNS[name] for name in ("both", "controller",
                                                                 "environment", "none")}
"""``uncorrected_returns`` → the players whose exploratory moves n-step targets run on through."""


@dataclass
class DeepConfig(PlayOptions):
    """Hyper-parameters of deep minimax-Q: the defaults of ``agent=deep`` (registered as its
    structured config, :mod:`deepcsrl.configs.schema`)."""

    total_steps: int = 60_000_000
    """Environment steps over all plays (relabeled siblings do not count). Robust's: on 6·10⁷
    steps seeds 0, 1 and 2 ended certified 1.0 at the start and on the grid, holding it over the
    last four evaluations; on 4·10⁷ (the default until session 21) seed 2 ended at 0.917× on the
    grid. Adversary needs more (README)."""
    num_envs: int = 256
    """Plays stepped at once."""
    n_step: int = 32
    """Steps per play per iteration; a transition runs on through up to ``n_step`` greedy steps."""
    relabel: bool = True
    """Counterfactual relabeling of every sampled game step (one-step siblings; with
    ``consistent``, a controller step that the environment answered greedily is relabeled as
    the pair of steps, so a stall stays a loop in every DRA state and copy:
    :func:`answered_siblings`)."""
    hidden: int = 64
    """Width of the MLP (64 × 1 layer learned faster per second than 128 × 2, README)."""
    layers: int = 1
    """ReLU layers after the summed feature embeddings."""
    layer_norm: bool = False
    """LayerNorm before every ReLU of the MLP (PQN, Gallici et al., ICLR 2025)."""
    buffer_size: int = 1_000_000
    """Replay capacity in transitions (kept on the training device)."""
    batch_size: int = 2048
    """Transitions per gradient step."""
    balanced_replay: float = 0.0
    """Fraction of each minibatch drawn uniformly over the state-action pairs seen so far
    (:class:`~deepcsrl.learn.replay.StateActionReplay`, each pair's latest ``balanced_slots``
    transitions) instead of uniformly over the buffer: rarely visited pairs get as many updates
    as frequent ones, as in a value-iteration sweep. 0: off."""
    balanced_slots: int = 8
    """Transitions kept per state-action pair for ``balanced_replay`` (memory: pairs × slots)."""
    learning_starts: int = 50_000
    """Transitions in the buffer before the first gradient step."""
    gradient_steps: int = 32
    """Gradient steps per iteration (of ``num_envs · n_step`` env steps). With 8 the values on
    robust stayed at 0.32 where the exact value is 0.70 (too few updates per sample)."""
    learning_rate: float = 1e-3
    """Adam's step size at the start."""
    learning_rate_end: float = 0.0
    """Adam's step size falls linearly from ``learning_rate`` to this over ``total_steps``, so the
    greedy strategy settles at the end (a run's final strategy is what gets certified; robust,
    seed 0: grid mean 0.958 with 0, 0.95 with 1e-4)."""
    learning_rate_decay: float = 1.0
    """The fraction of ``total_steps``, at the end, over which the step size falls to
    ``learning_rate_end``; before it, it stays at ``learning_rate`` (the stable-then-decay shape
    of warmup-stable-decay schedules). 1.0: it falls over the whole run."""
    target_tau: float = 0.05
    """Polyak weight of the online network in each target update; 1.0 = hard copy."""
    target_update_every: int = 1
    """Gradient steps between target updates."""
    double_q: bool = True
    """Double Q-learning: the online network picks the next action, the target network values
    it (otherwise the target network does both)."""
    action_gap: float = 0.0
    """β of advantage learning: the target subtracts ``β · (V(s) − Q(s, a))`` (target network),
    widening every gap to the best action by ``1/(1−β)`` (see :class:`TabularConfig`)."""
    action_gap_end: float | None = None
    """β falls linearly from ``action_gap`` to this over ``total_steps`` (null: constant), so that
    advantage learning's early growth of values can end as plain minimax-Q, whose greedy action
    is not held by the widened gaps (tabular and deep advantage learning both ended stuck on a
    sub-optimal action on adversary, README)."""
    loss: str = "mse"
    """``mse`` regresses the mean of stochastic targets; ``huber`` is biased towards their median
    once errors exceed ``huber_delta`` (measured: 0.86 learned for a value of 0.57)."""
    huber_delta: float = 1.0
    """In units of the scaled values (a B visit's reward is 1 with the default scale)."""
    max_grad_norm: float = 10.0
    """Gradient clipping (global norm)."""
    fused_adam: bool = False
    """Adam as one fused kernel per step where torch has it (CPU from torch 2.4, CUDA): 1.3-1.4x
    the env steps/s on adversary (one-hot), 3.9x at N = 20, where the dense embedding update is
    memory-bound. Off by default: the defaults' results were measured without it, and it changes
    the rounding, so runs differ (robust seed 0 ended certified 0 with it, 1.0 without)."""
    epsilon_start: float = 0.2
    """ε-greedy for both players, falling linearly over ``exploration_fraction`` of the run ..."""
    epsilon_end: float = 0.05
    """... to this, then constant."""
    exploration_fraction: float = 0.5
    """Fraction of ``total_steps`` over which ε falls linearly, then stays at ``epsilon_end``."""
    exploration_repeat_mu: float = 0.0
    """εz-greedy (Dabney et al., ICLR 2021): an exploratory action is repeated for n of its
    player's moves, P(n) ∝ n^(−μ) up to ``n_step``, and the n-step transitions of that player
    run on through its repeats (see :func:`n_step_transitions`). 0: plain ε-greedy; Dabney et
    al. use μ = 2. Otherwise above 1."""
    repeat_returns: str = "both"
    """With εz-greedy: whose n-step transitions run on through that player's own repeated
    exploratory moves — ``both`` players', only the ``controller``'s or the ``environment``'s,
    or ``none`` (repeats explore only; returns stop at them like at any non-greedy move). Such
    a return is that of repeating the action, not of the greedy play after it: for the
    controller a lower estimate of Q*, for the environment an upper one, and both also reach the
    greedy action's value when the repeated action was the greedy one at the run's first step
    (see :func:`n_step_transitions`). ``bounds``: each row keeps both returns — the one that
    stops at repeats (as ``none``) and the one through both players' repeats (as ``both``) — and
    its target is the larger of their targets at controller states, the smaller at the
    environment's (optimality tightening, He et al., ICLR 2017: repeating an action is one way
    to play it, so its return bounds the controller's Q from below and the environment's from
    above). A wait still learns its repeated return; a move whose repeat runs into trouble is no
    longer dragged below its value by it."""
    repeat_returns_until: float = 1.0
    """Fraction of ``total_steps`` up to which rollouts are stored with ``repeat_returns``;
    after it their returns stop at repeats (as ``none``: repeats still explore), so that the
    values the returns through repeats carried far early are pulled to the greedy play's, whose
    values a repeat's return underestimates for the controller (the replay still holds older
    rows for ``buffer_size`` transitions). 1: the whole run."""
    uncorrected_returns: str = "none"
    """Whose exploratory moves the n-step transitions run on through (uncorrected n-step
    returns, as DQN's and Rainbow's; Peng's Q(λ) with λ = 1, Kozuno et al., AISTATS 2021) —
    ``both`` players', only the ``controller``'s or the ``environment``'s — instead of stopping
    before them (``none``: Watkins). A return then carries a value further than the ~1/ε steps
    to the next exploratory move, but it is the value of play in which that player explores: a
    lower estimate of Q* through the controller's explorations, an upper one through the
    environment's. With any but ``none``, ``repeat_returns=bounds`` is refused."""
    uncorrected_until: float = 1.0
    """Fraction of ``total_steps`` up to which rollouts are stored with ``uncorrected_returns``;
    after it they are stored with Watkins' returns again, so the values that the uncorrected
    returns carried far early are then pulled to the greedy play's (the replay still holds
    older rows for ``buffer_size`` transitions). 1: the whole run."""
    act_ahead: bool = False
    """Start each rollout before the iteration's gradient steps and store it after them (the
    gradient steps learn from the rollouts before it; the rollout acts with the weights the
    previous iteration left): one iteration of lag, as in actor-learner architectures, so that
    acting and learning can run at once (``actor_process``). False: play, store, then learn."""
    actor_process: bool | None = None
    """With ``act_ahead``: play the rollouts in a child process (CPU only) while this one takes
    the gradient steps — two cores' work, the same rollouts and weights as ``act_ahead`` alone,
    bit for bit (:mod:`deepcsrl.learn.actor`). null (default): a child process exactly when
    ``act_ahead`` is on, the env is on the CPU and this process may run on at least two cores
    (:func:`~deepcsrl.learn.actor.use_process_actor`); the run computes the same either way."""
    reward_scale: float | None = None
    """Global factor on rewards (null: 1 / the largest reward, i.e. 1/(1-γ_B))."""
    average_horizon: int = 0
    """Env steps spanned by an exponential moving average of the online network's weights
    (updated once per iteration with weight ``num_envs · n_step / average_horizon``; Polyak–Ruppert
    iterate averaging): with it, :meth:`DeepLearner.q_values` and the run's strategy read the
    averaged network, which averages out the noise of the last gradient steps. Acting and
    targets still use the online and target networks. 0: no average."""
    average_from: float | None = None
    """Fraction of the run from which the reported network is the uniform mean of the online
    weights at the end of every iteration since (stochastic weight averaging, Izmailov et al.,
    UAI 2018) instead of the exponential average: every iteration of the window weighs the
    same, so the mean spans the whole window while lagging its last weights by only half its
    length (an exponential average lags by its whole horizon). Before it the reported network
    is ``average_horizon``'s average (or the online network, with 0). null: no window."""
    consistent: bool = True
    """Self-loop-consistent n-step targets (see :func:`n_step_transitions`): a greedy run that
    returns to its start state bootstraps from the action it took there, so that a stall the
    other player can hold is worth ~0 instead of ~V (on robust: relative gaps of 2·10⁻⁴ become
    0.98, checked against the exact game)."""
    loop_steps: int = 0
    """With ``consistent``: only a return to the start state within this many steps is a loop
    (2: a move and the other player's answer that leave the state as it was — a stall, the
    operator validated model-based in ``tests/test_consistent_operator.py``). 0: any return
    within the run, however long (on adversary the wandering adversary brings the play back
    often, and those cuts shorten the n-step transitions 2–10×)."""
    clamp_targets: bool = True
    """Clip the bootstrapped value ``Q_target(s', a*)`` into the known value range
    ``[0, max_s R(s) / (1 − Γ(s))]`` (``[0, 1]`` unscaled: a B visit earns ``1−γ_B`` and discounts
    by ``γ_B``). Every value lies there, so the fixed point is unchanged; it stops values from
    drifting out of the range (measured: below 0 at the start state)."""

    RANGES: ClassVar[dict] = {
        **{name: (1, None, "[]") for name in (
            "total_steps", "num_envs", "n_step", "hidden", "layers",
            "buffer_size", "batch_size", "gradient_steps", "target_update_every",
            "balanced_slots")},
        "balanced_replay": (0, 1, "[]"),
        "learning_starts": (0, None, "[]"), "loop_steps": (0, None, "[]"),
        "learning_rate": (0, None, "()"),
        "learning_rate_end": (0, None, "[]"), "learning_rate_decay": (0, 1, "(]"),
        "target_tau": (0, 1, "(]"),
        "action_gap": (0, 1, "[)"), "action_gap_end": (0, 1, "[)"), "huber_delta": (0, None, "()"),
        "max_grad_norm": (0, None, "()"), "epsilon_start": (0, 1, "[]"),
        "epsilon_end": (0, 1, "[]"), "exploration_fraction": (0, 1, "(]"),
        "reward_scale": (0, None, "()"), "average_horizon": (0, None, "[]"),
        "average_from": (0, 1, "[)"), "uncorrected_until": (0, 1, "(]"),
        "repeat_returns_until": (0, 1, "(]"),
        "exploration_repeat_mu": (0, None, "[]"),
        **PlayOptions.PLAY_RANGES,
    }
    """Allowed values, checked by :func:`deepcsrl.options.build_config` and here."""

    def __post_init__(self) -> None:
        self.check_play_choices()
        if self.loss not in LOSSES:
            raise ValueError(f"loss={self.loss!r} is not one of {LOSSES}")
        if self.actor_process and not self.act_ahead:
            raise ValueError("actor_process=true needs act_ahead=true (a process actor plays "
                             "while this process learns, which only act_ahead's order allows)")
        if self.repeat_returns not in REPEAT_RETURNS:
            raise ValueError(f"repeat_returns={self.repeat_returns!r} is not one of "
                             f"{tuple(REPEAT_RETURNS)}")
        if self.uncorrected_returns not in UNCORRECTED_RETURNS:
            raise ValueError(f"uncorrected_returns={self.uncorrected_returns!r} is not one of "
                             f"{tuple(UNCORRECTED_RETURNS)}")
        if self.uncorrected_returns != "none" and self.repeat_returns == "bounds":
            raise ValueError("uncorrected_returns other than none needs repeat_returns other "
                             "than bounds (the returns that stop at repeats would not stop)")
        check_ranges(self, self.RANGES)
        if 0 < self.exploration_repeat_mu <= 1:
            raise ValueError(f"exploration_repeat_mu={self.exploration_repeat_mu!r} must be 0 "
                             "(plain ε-greedy) or above 1 (a zeta distribution needs μ > 1)")


@dataclass
class TabularConfig(PlayOptions):
    """Hyper-parameters of tabular minimax-Q: the defaults of ``agent=tabular`` (registered as
    its structured config, :mod:`deepcsrl.configs.schema`). The paper's schedules are
    ε 0.5 → 0.05 and α 0.5 → 0.05; α falls to 0 here so the final greedy strategy is the
    converged one instead of one that still flips."""

    total_steps: int = 1_200_000_000
    """Environment steps over all plays (about 8-10 minutes on one core)."""
    num_envs: int = 4096
    """Plays stepped at once."""
    epsilon_start: float = 0.5
    """ε-greedy for both players, falling linearly from this (the paper's) ..."""
    epsilon_end: float = 0.05
    """... to this over ``total_steps``."""
    alpha_start: float = 0.5
    """The learning rate α, falling linearly from this (the paper's) ..."""
    alpha_end: float = 0.0
    """... to this over ``total_steps`` (the paper: 0.05; at 0 the values freeze, so the final
    greedy strategy is the converged one instead of one that still flips)."""
    q_init: float = 0.0
    """Initial Q-value of every entry (1.0 is optimistic: values are probabilities)."""
    rollout_length: int = 1
    """Steps each play takes between updates (1: the paper's update after every step)."""
    lam: float = 0.0
    """λ of the returns over a rollout (0: one-step targets, the paper's). Returns only run on
    through greedy actions of both players (Watkins); exploring players would bias them."""
    action_gap: float = 0.0
    """β of advantage learning (Baird; Bellemare et al., "Increasing the Action Gap", AAAI 2016):
    the target subtracts ``β · (V(s) − Q(s, a))``, which widens the gap between the best and
    every other action by ``1/(1−β)`` and keeps the best action (0: plain minimax-Q). Gaps
    matter here: a stalling action is worse than progress by only ``(1−γ)·V``. One-step only."""
    relabel: bool = False
    """Counterfactual relabeling: every sampled game step also updates the same step from every
    other DRA state and copy (see :mod:`deepcsrl.learn.relabel`). One-step targets only."""
    consistent: bool = False
    """Self-loop-consistent targets (Bellemare et al., AAAI 2016; the two-step operator validated
    model-based in ``tests/test_consistent_operator.py``, which deep minimax-Q follows too): a
    controller entry ``Q(x, a)`` learns from its step together with the environment's answer in
    the play's next step, ``r₁ + d₁ · (r₂ + d₂ · W)``, where ``W = Q(x, a)`` if the answer returned
    the play to ``x`` (a stall the environment can hold: worth what it earns, ~0) and ``V`` of the
    successor otherwise. Only answers that are the environment's greedy action are samples of it;
    a controller step answered by exploration, or cut by a restart, teaches nothing (a one-step
    target there would be the standard operator's, whose stall is worth ``γ²·V``: the near-ties
    that keep the greedy strategy flipping until α reaches 0). Environment entries keep one-step
    targets. A loop's value falls by only ``α · (1 − γ²)`` of itself per update, so a stall that
    was overrated comes down slowly (solving each entry's loop from running means instead was
    tried and dropped: noisy wherever a loop is left at random; the README). A controller step
    whose answer comes in the next iteration waits for it (``TabularLearner.pending``,
    checkpointed). One-step targets only, no relabeling. Off by default: on adversary it
    certified 0 (the README's results)."""
    average_horizon: int = 0
    """Env steps spanned by an exponential moving average of the Q-table (Polyak–Ruppert
    iterate averaging, as deep's ``average_horizon`` averages weights): the run's values and
    strategy are read from it, the plays act and bootstrap on the table itself. With it the
    final strategy need not wait for α to reach 0: the average's noise shrinks with the
    horizon, not with the step size. 0: no average."""

    RANGES: ClassVar[dict] = {
        "total_steps": (1, None, "[]"), "num_envs": (1, None, "[]"),
        "epsilon_start": (0, 1, "[]"),
        "epsilon_end": (0, 1, "[]"), "alpha_start": (0, 1, "[]"), "alpha_end": (0, 1, "[]"),
        "q_init": (None, None, "[]"), "rollout_length": (1, None, "[]"), "lam": (0, 1, "[]"),
        "action_gap": (0, 1, "[)"), "average_horizon": (0, None, "[]"),
        **PlayOptions.PLAY_RANGES,
    }
    """Allowed values, checked by :func:`deepcsrl.options.build_config` and here."""

    def __post_init__(self) -> None:
        self.check_play_choices()
        check_ranges(self, self.RANGES)
        if self.action_gap > 0 and self.lam > 0:
            raise ValueError("action_gap > 0 needs one-step targets (lam=0)")
        if self.consistent and (self.lam > 0 or self.relabel):
            raise ValueError("consistent=true needs one-step targets (lam=0) without relabeling "
                             "(relabel=false)")
        if self.relabel and self.lam > 0:
            raise ValueError("relabel=true needs one-step targets (lam=0): a relabeled play would "
                             "follow a different automaton path through the rollout")
