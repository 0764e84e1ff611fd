"""The run's final strategy checked by simulation, model-free: does playing it earn what its
values predict? If not, a tolerance-mixed strategy that plays better in simulation ends the run.

Why: where the discounted values of a game are flat (every state worth ~0.84, the moves a
learner must tell apart 10⁻⁶–10⁻³ below the best relatively, e.g. a two-pair formula on a user's
map), learned values cannot rank the near-tied moves, and one wrong near-tie per cell closes a
loop that never visits B: the greedy strategy then satisfies the formula with probability 0
although its values promise ~0.84. Mixing the near-tied moves uniformly (Mungojerrie's
``--tolerance``) cannot keep to such a loop, but on other games it mixes in moves that lose
(robust's case study). Simulation tells the two apart without the model: plays of the learner's
own simulator (:class:`~deepcsrl.envs.BatchedProductEnv`) from the start, both players following
the candidate strategy (the environment its greedy action, the learner's model of the worst case).

A play counts as accepting when, after ``burn_in`` steps, its next ``window`` steps visit, for some
Rabin pair i, a state marked ``Inf(i)`` and none marked ``Fin(i)`` (the automaton's marks of the
states' edges, ``ProductGame.inf`` / ``fin``: known to the learner, as the automaton is): the
play has settled in a part of the game where pair i holds. Not the k-copy game's reward: it
counts only the pair of the play's current copy, and a play that satisfies another copy's pair
without switching earns nothing although it satisfies the formula (a two-pair game where the
greedy strategy certified 1.0 earned no reward in 5,000 steps, session 36).

The greedy strategy is kept unless its accepting share is clearly (``SAMPLING_ERRORS`` standard
errors) below half (``VALUE_SHARE``) of its own value at the start (the learned discounted
value, which approaches the satisfaction probability as the discounts approach 1). A strategy
certified ``p`` satisfies the formula with probability at least ``p`` against any environment
strategy, the simulated one included, so a greedy strategy certified at the optimum is replaced
only where its learned value at the start exceeds about twice the optimum, or where the window
misreads its plays. Then the candidate with the largest accepting share ends the run (the
smallest tolerance within sampling error of it) if it beats the greedy one clearly and itself
accepts at least half the value at the start (within sampling error); otherwise the greedy one
stays. The second condition: a candidate that also plays far below the values is no better
founded, and against a weak learned environment it can simulate better than it certifies (deep
on ``examples/chase.yaml``, stopped at 3.4·10⁷ steps: value 0.17, greedy accepted 0.018,
τ = 5·10⁻² 0.052 and certified 0.0042 where the greedy strategy certified ~0.018, session 36).

Limits: the environment plays the learner's greedy strategy, not the worst case against the
mixed one, so a mixed strategy can simulate better than it certifies; plays start at the start
state only (the grid's other cells are not simulated); ``Inf`` visits rarer than once per
``window`` steps read as rejection for every candidate alike.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import torch

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.learn.rollout import state_value

SAMPLING_ERRORS = 3.0
"""How many standard errors of a share a difference must exceed to count as clear."""

VALUE_SHARE = 0.5
"""The greedy strategy is checked further where it accepts clearly less than this share of its
learned value at the start: room for values learned up to ~2x too high (patrol's deep values
were up to 4% high, robust's and adversary's below the exact ones)."""


@dataclass
class FinalCheck:
    """What :func:`check_final_strategy` found.

    Attributes:
        value_at_start: the learner's greedy Q-value at the start (unscaled, a probability).
        plays, burn_in, window: the simulation's size (plays from the start; steps).
        accepting: tolerance (0.0: the greedy strategy) → share of accepting plays, in [0, 1].
        greedy_consistent: the greedy strategy accepted at least half its value at the start
            (within sampling error), so no mixed strategy was simulated.
        tolerance: the chosen strategy's tolerance; 0.0 keeps the greedy one.
        seconds: the check's wall time.
    """

    value_at_start: float
    plays: int
    burn_in: int
    window: int
    accepting: dict[float, float] = field(default_factory=dict)
    greedy_consistent: bool = True
    tolerance: float = 0.0
    seconds: float = 0.0

    def summary(self) -> str:
        """One line for the train log."""
        line = (f"the greedy strategy accepted {self.accepting[0.0]:.3f} of {self.plays} "
                f"simulated plays from the start (its value there {self.value_at_start:.4f})")
        if not self.greedy_consistent:
            line += "; mixed: " + ", ".join(f"tolerance {tau:g} {share:.3f}" for tau, share
                                            in self.accepting.items() if tau > 0)
            line += (f"; the run ends with tolerance {self.tolerance:g}" if self.tolerance > 0
                     else "; the greedy strategy stays")
        return line + f" ({self.seconds:.1f} s)"

    def as_dict(self) -> dict:
        return {"value_at_start": self.value_at_start, "plays": self.plays,
                "burn_in": self.burn_in, "window": self.window,
                "accepting": {str(tau): share for tau, share in self.accepting.items()},
                "greedy_consistent": self.greedy_consistent, "tolerance": self.tolerance,
                "seconds": self.seconds}


def standard_error(share: float, plays: int) -> float:
    """Of a share of ``plays`` Bernoulli outcomes; at least that of one play in ``plays``."""
    share = min(max(share, 1.0 / plays), 1.0 - 1.0 / plays) if plays > 1 else 0.5
    return math.sqrt(share * (1.0 - share) / plays)


def plays_as_valued(share: float, plays: int, value: float) -> bool:
    """Does an accepting ``share`` of ``plays`` reach ``VALUE_SHARE`` of the learned ``value`` at
    the start, within ``SAMPLING_ERRORS`` standard errors?"""
    return share + SAMPLING_ERRORS * standard_error(share, plays) >= VALUE_SHARE * value


@torch.no_grad()
def accepting_shares(product, strategies: torch.Tensor, plays: int, burn_in: int, window: int,
                     device: str | torch.device = "cpu", seed: int = 0) -> list[float]:
    """For each strategy, the share of its ``plays`` plays from the start (a fresh
    :class:`~deepcsrl.envs.BatchedProductEnv` of ``product``, all strategies' plays stepped
    at once) that, in the ``window`` steps after ``burn_in``, visit for some Rabin pair i a state
    marked ``Inf(i)`` and none marked ``Fin(i)``, every state's action drawn from the strategy.

    Args:
        strategies: ``float [C, P, A*]``, each a distribution over every state's available
            actions (rows sum to 1; pure strategies are one-hot rows).

    Returns: ``C`` shares in [0, 1].
    """
    count, num_states, num_actions = strategies.shape
    env = BatchedProductEnv(product, plays * count, burn_in + window + 1, random_start=False,
                            device=device, seed=seed)
    fin = torch.tensor(product.fin, device=env.device)  # bool [P, k] (False at dummies)
    inf = torch.tensor(product.inf, device=env.device)
    # the strategies' draws from a stream of their own: seeded like the env's, the same numbers
    # would pick an action and then its successor (session 36: a 50/50 stay/go strategy whose
    # go reaches the goal w.p. 0.05 never reached it, as every go had drawn u >= 0.5)
    strategy_seed = int(np.random.SeedSequence([seed, 1]).generate_state(1)[0])
    generator = torch.Generator(device=env.device).manual_seed(strategy_seed)
    cumulative = strategies.to(env.device).cumsum(dim=2).reshape(count * num_states, num_actions)
    offset = torch.arange(count, device=env.device).repeat_interleave(plays) * num_states
    state = env.reset()
    seen_inf = torch.zeros(env.num_envs, fin.shape[1], dtype=torch.bool, device=env.device)
    seen_fin = torch.zeros_like(seen_inf)  # [C * plays, k]
    for t in range(burn_in + window):
        u = torch.rand(env.num_envs, 1, generator=generator, device=env.device,
                       dtype=cumulative.dtype)
        rows = cumulative.index_select(0, offset + state)  # [C * plays, A*]
        action = torch.searchsorted(rows, u, right=True)[:, 0].clamp(max=num_actions - 1)
        step = env.step(action, check=False)  # (the clamp: round-off past the last action)
        state = step.state
        if t >= burn_in:
            seen_inf |= inf.index_select(0, state)
            seen_fin |= fin.index_select(0, state)
    accepted = (seen_inf & ~seen_fin).any(dim=1).reshape(count, plays).double().mean(dim=1)
    return [float(share) for share in accepted]


def check_final_strategy(learner, env: BatchedProductEnv, product, tolerances, plays: int = 1024,
                         burn_in: int = 1000, window: int = 1000, seed: int = 0) -> FinalCheck:
    """Simulate ``learner``'s greedy strategy from the start; where it accepts clearly less than
    half of its value at the start, also each tolerance-mixed strategy (``tolerances``, each in
    (0, 1)), and choose as the module docstring says. ``env``: the run's environment (its tie
    rule and device); ``product``: its product game."""
    started = time.perf_counter()
    check = _check(learner, env, product, tolerances, plays, burn_in, window, seed)
    check.seconds = time.perf_counter() - started
    return check


def _check(learner, env, product, tolerances, plays, burn_in, window, seed) -> FinalCheck:
    value = state_value(learner.q_values, env, product.start)
    check = FinalCheck(value, plays, burn_in, window)
    greedy = torch.as_tensor(learner.strategy(env), device=env.device)
    pure = torch.nn.functional.one_hot(greedy, env.num_actions).double()[None]  # [1, P, A*]
    shares = accepting_shares(product, pure, plays, burn_in, window, env.device, seed)
    check.accepting[0.0] = shares[0]
    if not math.isfinite(value) or plays_as_valued(shares[0], plays, value):
        return check
    check.greedy_consistent = False
    taus = sorted(float(t) for t in tolerances)
    if not taus:
        return check
    mixed = torch.stack([torch.as_tensor(learner.strategy(env, tau), device=env.device)
                         for tau in taus])  # [C, P, A*]
    check.accepting.update(zip(taus, accepting_shares(product, mixed, plays, burn_in, window,
                                                      env.device, seed + 1)))
    best = max(check.accepting.values())
    margin = SAMPLING_ERRORS * standard_error(best, plays)
    # a candidate that also plays far below the values is no better founded than the greedy one
    # (against a weak learned environment it can simulate better and certify worse)
    if best - shares[0] > margin and plays_as_valued(best, plays, value):
        # the smallest tolerance within sampling error of the best
        check.tolerance = min(tau for tau, s in check.accepting.items() if s >= best - margin)
    return check
