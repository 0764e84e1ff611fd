"""Diagnostics of deep minimax-Q on an experiment, model-based where it says so (for diagnosis
only; no learner reads the model):

    python scripts/study_deep.py fit --exp adversary      # regress the network on the exact Q*
    python scripts/study_deep.py sweeps --exp adversary   # sweeps of value iteration vs certified
    python scripts/study_deep.py curriculum --exp adversary  # the same under a discount curriculum
    python scripts/study_deep.py horizons --exp adversary # optimal strategies at shorter horizons
    python scripts/study_deep.py nstep --exp adversary    # mean n-step length of the learner's runs
    python scripts/study_deep.py expected --exp adversary # the learner's updates on exact targets
    python scripts/study_deep.py noise --exp adversary    # how precise Q must be to certify
    python scripts/study_deep.py critical --run DIR       # which wrong actions of a run cost it
    python scripts/study_deep.py check --run DIR          # the final check, candidates certified
    python scripts/study_deep.py environment --run DIR    # how close the learned environment is
                                                          # to the worst case
    python scripts/study_deep.py dead --exp adversary     # steps spent in dead states
    python scripts/study_deep.py values --run DIR         # how far learned values have caught
                                                          # up with the exact ones
    python scripts/study_deep.py differ --run DIR         # which of the states where two
                                                          # checkpoints differ matter

``fit``: how well the experiment's network (its ``agent.encoding``, ``hidden``, ``layers``;
overrides change them) can represent the exact discounted Q* (Adam on uniformly drawn states,
step size falling to 0), and whether its greedy strategy certifies: the network's capacity,
apart from learning.
``sweeps``: Shapley value-iteration sweeps from 0 (each a one-step backup of every state), the
certified probability of the greedy strategy after each count: how far one-step backups must
carry values before the ranking of actions is right. ``curriculum``: the same sweeps, but the
first ``--curriculum-sweeps`` of them under the learners' discount curriculum
(:func:`~deepcsrl.learn.rollout.learning_discounts` with ``--shortening``), the rest under the
product's discounts; certified under the product's. ``horizons``: the discounted game's optimal
strategy when every horizon of the experiment's discounts is shortened S-fold (``--shortenings``,
:meth:`~deepcsrl.product.Discounts.shortened`), certified: whether learning with shorter
discounts could still end at the optimum. ``nstep``: the mean number of steps a
transition of :func:`~deepcsrl.learn.deep.n_step_transitions` spans, with and without consistent
loop cuts, for an untrained network at several ε and rollout shapes. ``expected``: the deep
learner's network, Adam, Polyak target (τ = 0.05 per step) and clipping, but each minibatch
regresses the exact *expected* one-step double-Q target computed from the model (refreshed
every 32 gradient steps, as one iteration of the learner): how fast values would grow without
sampling noise, to compare with ``sweeps`` (``--encoding product``: one embedding per product
state instead of per game state); with ``--sampled`` each refresh draws one successor
per state-action instead (sampling noise, no replay, no exploration). ``noise``: the exact Q*
plus independent Gaussian noise per state-action (absolute, and relative to |Q*|), three seeds
each: how precise learned Q-values must be before their greedy strategy certifies.
``critical``: a train run's checkpoint (``--checkpoint``, in the run dir ``--run``): its greedy
strategy's wrong controller states (greedy action not optimal in the exact discounted game),
what the strategy certifies when those with a relative exact gap ≥ r are corrected, for several
r, and a minimal set of them whose correction alone reaches the optimum at the start (``--target
grid``: the grid mean reached with all of them corrected), each with
its exact and learned Q-values: whether a run fails for want of precision or of learning.
Overrides after it apply on top of the run's (``exact.backend=native`` where Storm keeps
giving up: at N = 10 each such certification first waits for Storm's 3 s limit).
``check``: the final check (``train.final_check``, :mod:`deepcsrl.learn.final_check`) on a
run's checkpoint as the run's end does it (the same seed: the same shares), and each simulated
strategy's certified probability at the start and grid mean beside its accepting share.
``environment``: a run's learned environment strategy (the environment's greedy actions) against
the worst case its values assume: the controller's best response to it (exact, at the start)
beside the optimum and what its greedy controller strategy certifies, and the environment
states (reachable from the start and the grid's cells) whose greedy action is not optimal in
the exact discounted game. A learned environment far weaker than the worst case overrates the
controller's values and trains it against the wrong opponent (the final check's simulation
plays it too).
``dead``: the share of env steps spent in dead states (:meth:`~deepcsrl.logic.RabinAutomaton.
dead_states`: worth 0 whatever is played) by the exact optimal strategy of both players played
ε-greedily from random starts (4,096 plays, 1,000-step episodes, the last 2,000 of 3,000 steps),
with and without ``restart_dead``: what share of a learner's samples teaches a known 0.
``values``: a run's learned value of its strategy's action against the exact discounted value
(at the run's discounts) at the live controller states (exact value above 10^-3): the median
and quartiles of learned / exact, and both at the start. Learned values far below the exact
ones leave the order of moves with close exact values to chance.
``differ``: two checkpoints of a run (``--checkpoint``, ``--against``: by default the final one
and ``best_checkpoint.pt``): what each certifies (``--target``: at the start or the grid mean),
and a minimal set of the controller states where their strategies differ whose switch to
``--against``'s actions alone gives the first at least what the second certifies, each with both
checkpoints' learned Q-values and the exact ones.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from deepcsrl.configs import compose
from deepcsrl.envs import BatchedProductEnv
from deepcsrl.envs.batched import tie_rank_table
from deepcsrl.exact import best_response_probability, certified_probability, solve_discounted
from deepcsrl.exact import q_values as exact_q_values
from deepcsrl.exact.diagnose import diagnose_strategy, minimal_corrections, value_ratios
from deepcsrl.exact.discounted import value_iteration
from deepcsrl.experiment import build_setup, evaluated_states, grid_mean, grid_table, optimum
from deepcsrl.games import CONTROLLER, ENVIRONMENT
from deepcsrl.learn.deep import n_step_transitions
from deepcsrl.learn.networks import (
    QNetwork,
    one_hot_game_features,
    product_features,
    product_state_features,
)
from deepcsrl.learn.rollout import (
    epsilon_greedy_rollout,
    greedy_actions,
    greedy_strategy,
    learning_discounts,
    state_value,
)
from deepcsrl.product import build_product
from deepcsrl.run.config import (
    agent_config,
    configured_final_check,
    network_features,
    new_learner,
)


def _greedy(product, q: torch.Tensor, tie_break: str) -> np.ndarray:
    """The greedy strategy of ``q [P, A*]`` on ``product``, exact ties broken as a learner with
    ``agent.tie_break=tie_break`` breaks them."""
    return greedy_actions(q, torch.as_tensor(product.action_mask.copy()),
                          torch.as_tensor(product.owner.copy()),
                          tie_rank_table(product.num_states, product.num_actions,
                                         tie_break)).numpy()


def _certified(setup, product, strategy) -> str:
    c = certified_probability(product, strategy)
    return f"certified {c[product.start]:.4f} at the start, grid mean " \
           f"{grid_mean(grid_table(setup.grid, product, c)):.4f}"


def fit(cfg, setup, product, steps: int) -> None:
    solution = solve_discounted(product)
    q_star = exact_q_values(product, solution.values)
    env = BatchedProductEnv(product, 8, 10)
    scale = 1.0 / (1.0 - setup.discounts.gamma_b)
    torch.manual_seed(0)
    config = agent_config(cfg.agent)  # the experiment's network: hidden, layers, layer_norm
    network = QNetwork(network_features(cfg, env, setup), env.num_actions, config.hidden,
                       config.layers, config.layer_norm)
    print(f"network: {cfg.agent.get('encoding', 'one_hot')} encoding, "
          f"{config.hidden} x {config.layers}")
    mask = env.action_mask
    target = torch.tensor(np.where(mask.numpy(), q_star, 0.0), dtype=torch.float32) * scale
    optimizer = torch.optim.Adam(network.parameters(), lr=1e-3)
    for i in range(steps):
        for group in optimizer.param_groups:
            group["lr"] = 1e-3 * (1 - i / steps)
        batch = torch.randint(env.num_states, (2048,))
        error = (network(batch) - target[batch]) * mask[batch]
        loss = (error ** 2).sum() / mask[batch].sum()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        error = ((network(torch.arange(env.num_states)) - target) * mask).abs() / scale
    greedy = greedy_strategy(lambda s: network(s).detach().double() / scale, env)
    print(f"fit {steps} Adam steps: max |Q - Q*| {float(error.max()):.2e}, mean "
          f"{float(error.sum() / mask.sum()):.2e} (unscaled); greedy "
          f"{_certified(setup, product, greedy)}; Q*'s own greedy "
          f"{_certified(setup, product, solution.strategy)}")


def sweeps(setup, product, counts: list[int], tie_break: str) -> None:
    values, done = np.zeros(product.num_states), 0
    for count in counts:
        values = value_iteration(product, count - done, values)
        done = count
        q = torch.as_tensor(np.nan_to_num(exact_q_values(product, values), nan=0.0))
        greedy = _greedy(product, q, tie_break)
        print(f"{count:>6} sweeps: V at the start {values[product.start]:.4f}; greedy "
              f"{_certified(setup, product, greedy)}")


def curriculum(setup, product, counts: list[int], shortening: float, span: int,
               tie_break: str) -> None:
    env = BatchedProductEnv(product, 1)  # only for its discounts
    values, stage_product = np.zeros(product.num_states), product
    for sweep in range(1, max(counts) + 1):
        discounts = learning_discounts(env, shortening, (sweep - 1) / span)
        if discounts != stage_product.discounts:
            stage_product = product.with_discounts(discounts)
        values = value_iteration(stage_product, 1, values)
        if sweep in counts:
            q = torch.as_tensor(np.nan_to_num(exact_q_values(stage_product, values), nan=0.0))
            greedy = _greedy(product, q, tie_break)
            factor = (1 - discounts.gamma_c) / (1 - product.discounts.gamma_c)
            print(f"{sweep:>6} sweeps (horizons shortened {factor:.3g}-fold): V at the start "
                  f"{values[product.start]:.4f}; greedy {_certified(setup, product, greedy)}")


def horizons(setup, product, shortenings: list[float]) -> None:
    for factor in shortenings:
        discounts = product.discounts.shortened(factor)
        solution = solve_discounted(product.with_discounts(discounts))
        rounded = tuple(round(g, 9) for g in discounts.as_tuple())
        print(f"horizons shortened {factor:g}-fold, {rounded}: optimal strategy "
              f"{_certified(setup, product, solution.strategy)}", flush=True)


def nstep(setup, product) -> None:
    for num_envs, length in ((256, 32), (64, 128)):
        for epsilon in (0.2, 0.05, 0.01):
            means = []
            for consistent, loop_steps in ((False, 0), (True, 0), (True, 2)):
                env = BatchedProductEnv(product, num_envs, 1000, random_start=True, seed=0)
                env.reset()
                torch.manual_seed(0)
                network = QNetwork(product_features(env, one_hot_game_features(
                    setup.game.num_states)), env.num_actions)
                spans = []
                for _ in range(20):
                    played = epsilon_greedy_rollout(env, network, epsilon, length, torch.float32)
                    ones = torch.ones_like(played.reward)
                    span, _, _, _ = n_step_transitions(ones, ones, played.state,
                                                       played.next_state, played.greedy,
                                                       played.truncated, consistent,
                                                       loop_steps=loop_steps)
                    spans.append(float(span.mean()))
                means.append(np.mean(spans))
            print(f"{num_envs} plays x {length} steps, ε={epsilon}: mean n-step span "
                  f"{means[0]:.1f} (consistent off), {means[1]:.1f} (on), {means[2]:.1f} (on, "
                  "loop_steps=2)")


def dead(setup, product) -> None:
    solution = solve_discounted(product)
    strategy = torch.as_tensor(solution.strategy)
    print(f"{int(product.is_dead.sum())} of {product.num_states} product states are dead")
    for epsilon in (0.05, 0.2):
        for restart in (False, True):
            env = BatchedProductEnv(product, 4096, 1000, random_start=True, seed=0,
                                    restart_dead=restart)
            env.reset()
            steps = in_dead = 0
            for t in range(3000):
                state = env.state
                random = torch.multinomial(env.action_mask[state].double(), 1,
                                           generator=env.generator)[:, 0]
                explore = torch.rand(len(state), generator=env.generator,
                                     dtype=torch.float64) < epsilon
                env.step(torch.where(explore, random, strategy[state]))
                if t >= 1000:
                    steps += len(state)
                    in_dead += int(env.dead[env.state].sum())
            print(f"optimal play, ε = {epsilon}, restart_dead={restart}: "
                  f"{in_dead / steps:.1%} of the steps in dead states", flush=True)


def expected(setup, product, steps: int, sampled: bool = False,
             encoding: str = "one_hot") -> None:
    import copy

    env = BatchedProductEnv(product, 8, 10)
    P, A = env.num_states, env.num_actions
    successors = torch.as_tensor(product.successors.copy())
    probabilities = torch.as_tensor(product.probabilities.copy(), dtype=torch.float32)
    states_grid, actions_grid = np.meshgrid(np.arange(P), np.arange(A), indexing="ij")
    reward, discount = product.reward_discount(states_grid, actions_grid)
    scale = 1.0 / (1.0 - setup.discounts.gamma_b)
    reward = torch.tensor(reward, dtype=torch.float32) * scale
    discount = torch.tensor(discount, dtype=torch.float32)
    torch.manual_seed(0)
    features = (product_state_features(env) if encoding == "product"
                else product_features(env, one_hot_game_features(setup.game.num_states)))
    network = QNetwork(features, A)
    target = copy.deepcopy(network).requires_grad_(False)
    optimizer = torch.optim.Adam(network.parameters(), lr=1e-3)
    states, start = torch.arange(P), torch.tensor([product.start])
    for i in range(steps):
        for group in optimizer.param_groups:
            group["lr"] = 1e-3 * (1 - i / steps)
        with torch.no_grad():
            if i % 32 == 0:  # one learner iteration: the targets of the current networks
                best = greedy_actions(network(states), env.action_mask, env.owner, env.tie_rank)
                value = target(states).gather(1, best[:, None])[:, 0].clamp(0, scale)
                if sampled:  # one sampled successor per (state, action), fresh per refresh
                    flat = probabilities.view(P * A, -1).clamp(min=0)
                    flat = torch.where(flat.sum(-1, keepdim=True) > 0, flat, 1.0)
                    pick = torch.multinomial(flat, 1).view(P, A, 1)
                    y = reward + discount * value[successors.gather(2, pick)[..., 0]]
                else:
                    y = reward + discount * (probabilities * value[successors]).sum(-1)
        batch, action = torch.randint(P, (2048,)), torch.randint(A, (2048,))
        available = env.action_mask[batch, action]
        batch, action = batch[available], action[available]
        q = network(batch).gather(1, action[:, None])[:, 0]
        loss = ((q - y[batch, action]) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        with torch.no_grad():
            for p_target, p in zip(target.parameters(), network.parameters()):
                p_target.lerp_(p, 0.05)
        if (i + 1) % (steps // 5) == 0:
            with torch.no_grad():
                q_start = float(network(start)[0][env.action_mask[product.start]].max()) / scale
            greedy = greedy_strategy(lambda s: network(s).detach().double() / scale, env)
            print(f"{i + 1:>6} gradient steps ({(i + 1) // 32} target refreshes): Q at the start "
                  f"{q_start:.4f}; greedy {_certified(setup, product, greedy)}")


def noise(setup, product, tie_break: str) -> None:
    q_star = np.nan_to_num(solve_discounted(product).q_values, nan=0.0)
    for relative in (False, True):
        for sigma in (1e-4, 3e-4, 1e-3, 3e-3, 1e-2):
            results = []
            for seed in range(3):
                scale = sigma * (np.abs(q_star) if relative else 1.0)
                noisy = q_star + np.random.default_rng(seed).normal(size=q_star.shape) * scale
                greedy = _greedy(product, torch.as_tensor(noisy), tie_break)
                results.append(_certified(setup, product, greedy).replace("certified ", ""))
            print(f"{'relative' if relative else 'absolute'} noise {sigma:g}: "
                  + "; ".join(results))


def load_run(run_dir: Path, checkpoint: str, extra: list[str]):
    """A train run's config (its overrides, then ``extra``), setup, product, agent config,
    environment and the learner restored from ``checkpoint``."""
    overrides = [o for o in OmegaConf.load(run_dir / ".hydra" / "overrides.yaml")
                 if not o.startswith("hydra")]
    cfg = compose([*overrides, *extra])  # extra: e.g. exact.backend=native
    setup = build_setup(cfg)
    product = build_product(setup.game, setup.automaton, setup.discounts)
    config = agent_config(cfg.agent)
    env = BatchedProductEnv(product, config.num_envs, config.episode_length,
                            tie_break=config.tie_break)
    learner = new_learner(cfg, config, env, setup)
    learner.load_state_dict(torch.load(run_dir / checkpoint, weights_only=False)["learner"])
    return cfg, setup, product, config, env, learner


def check(run_dir: Path, checkpoint: str, extra: list[str]) -> None:
    """The final check (``train.final_check``) on a run's checkpoint, as the run's end does it,
    and each simulated strategy's certified probability (start, grid mean) beside its share."""
    cfg, setup, product, config, env, learner = load_run(run_dir, checkpoint, extra)
    found = configured_final_check(cfg, learner, env, product, config.episode_length)
    print(f"{run_dir / checkpoint} at {learner.env_steps:,} env steps: value at the start "
          f"{found.value_at_start:.4f}, {found.plays} plays of {found.burn_in} + {found.window} "
          f"steps ({found.seconds:.1f} s)")
    sources = evaluated_states(setup.grid, product)  # the start and the grid's cells
    for tau, share in found.accepting.items():
        strategy = learner.strategy(env, tau) if tau > 0 else learner.strategy(env)
        certified = certified_probability(product, strategy, sources=sources,
                                          backend=cfg.exact.backend)
        name = "greedy" if tau == 0 else f"tolerance {tau:g}"
        print(f"  {name}: accepting share {share:.4f}, certified {certified[product.start]:.4f}"
              f" (grid mean {grid_mean(grid_table(setup.grid, product, certified)):.4f})"
              + ("  <- the run's strategy" if tau == found.tolerance else ""))


def environment(run_dir: Path, checkpoint: str, extra: list[str]) -> None:
    """How close a run's learned environment strategy is to the worst case (module docstring)."""
    cfg, setup, product, config, env, learner = load_run(run_dir, checkpoint, extra)
    strategy = learner.strategy(env)  # [P]: both players' greedy actions
    start = product.start
    sources = evaluated_states(setup.grid, product)
    response = best_response_probability(product, strategy, cfg.exact.backend)[start]
    certified = certified_probability(product, strategy, sources=np.array([start]),
                                      backend=cfg.exact.backend)[start]
    bounds = optimum(cfg, setup)
    exact_q = exact_q_values(product, solve_discounted(product).values)
    value = state_value(learner.q_values, env, start)
    print(f"{run_dir / checkpoint} at {learner.env_steps:,} env steps, at the start: optimum "
          f"{bounds.at(start)[0]:.4f}; against the learned environment the controller can reach "
          f"{response:.4f}; the greedy controller strategy certifies {certified:.4f} (learned "
          f"value {value:.4f})")
    for player, name in ((ENVIRONMENT, "environment"), (CONTROLLER, "controller")):
        found = diagnose_strategy(product, strategy, exact_q, starts=sources, player=player)
        print(f"  {name}: {found.wrong_states} of {found.reachable_states} reachable states "
              f"play a non-optimal action (exact discounted game), the largest loss "
              f"{found.worst_gap:.4g}")


def move(product, state: int, action: int, q_star: np.ndarray, *learned: np.ndarray) -> str:
    """``action`` at ``state`` with its exact Q and its Q in each learned ``[P, A*]`` table."""
    values = ", then ".join(f"{q[state, action]:.4f}" for q in learned)
    return (f"{product.action_name(state, action)} (exact {q_star[state, action]:.4f}, "
            f"learned {values})")


def certified_score(cfg, setup, product, strategy: np.ndarray, target: str) -> float:
    """What the pure strategy ``int [P]`` certifies at the start (``target="start"``) or as the
    grid mean (``"grid"``), certified from those states only."""
    sources = (np.array([product.start]) if target == "start"
               else evaluated_states(setup.grid, product))
    certified = certified_probability(product, strategy, sources=sources,
                                      backend=cfg.exact.backend)
    return (certified[product.start] if target == "start"
            else grid_mean(grid_table(setup.grid, product, certified)))


def critical(run_dir: Path, checkpoint: str, target: str, extra: list[str]) -> None:
    cfg, setup, product, config, env, learner = load_run(run_dir, checkpoint, extra)
    strategy = learner.strategy(env)
    learned = learner.q_values(torch.arange(product.num_states)).numpy()
    solution = solve_discounted(product)
    q_star, v_star = solution.q_values, solution.values
    best = solution.strategy

    def score(corrected) -> float:
        """What the strategy certifies with ``corrected`` states playing the exact optimum."""
        fixed = strategy.copy()
        fixed[corrected] = best[corrected]
        return certified_score(cfg, setup, product, fixed, target)

    states = np.arange(product.num_states)
    gap = v_star - q_star[states, strategy]
    relative = gap / np.maximum(np.abs(v_star), 1e-12)
    wrong = np.flatnonzero((product.owner == CONTROLLER) & (gap > 1e-9))
    optimum = score(wrong)
    where = "at the start" if target == "start" else "as the grid mean"
    print(f"{run_dir / checkpoint} at {learner.env_steps:,} env steps: certified "
          f"{score([]):.4f} {where}, {optimum:.4f} with all {len(wrong)} wrong "
          f"controller states corrected")
    for r in (1e-1, 3e-2, 1e-2, 3e-3, 1e-3):
        some = wrong[relative[wrong] >= r]
        print(f"  correcting the {len(some)} with relative gap >= {r:g}: {score(some):.4f}")
    # drop the smallest gaps first while the optimum holds
    needed, calls = minimal_corrections(sorted(wrong, key=lambda s: relative[s]),
                                        lambda trial: score(trial) >= optimum - 1e-9)
    print(f"  {len(needed)} corrections alone reach {optimum:.4f} ({calls} certifications "
          f"to find them):")
    for s in needed:
        print(f"    {product.describe(s)}: plays {move(product, s, strategy[s], q_star, learned)}"
              f", best {move(product, s, best[s], q_star, learned)}; relative gap "
              f"{relative[s]:.3g}")


def values(run_dir: Path, checkpoint: str, extra: list[str]) -> None:
    cfg, setup, product, config, env, learner = load_run(run_dir, checkpoint, extra)
    strategy = learner.strategy(env)  # [P]
    learned = learner.q_values(torch.arange(product.num_states)).numpy()  # [P, A*], unscaled
    chosen = learned[np.arange(product.num_states), strategy]  # [P]
    exact = solve_discounted(product).values  # [P]
    ratios = value_ratios(product, chosen, exact)
    low, median, high = np.quantile(ratios, [0.25, 0.5, 0.75])
    print(f"{run_dir / checkpoint} at {learner.env_steps:,} env steps: at the start learned "
          f"{chosen[product.start]:.4f}, exact {exact[product.start]:.4f}; learned / exact at "
          f"{len(ratios)} live controller states: median {median:.3f}, quartiles {low:.3f} "
          f"{high:.3f}")


def differ(run_dir: Path, checkpoint: str, against: str, target: str, extra: list[str]) -> None:
    cfg, setup, product, config, env, first = load_run(run_dir, checkpoint, extra)
    other = load_run(run_dir, against, extra)[-1]
    every = torch.arange(product.num_states)
    strategy, other_strategy = first.strategy(env), other.strategy(env)  # [P] each
    learned, other_learned = first.q_values(every).numpy(), other.q_values(every).numpy()
    q_star = solve_discounted(product).q_values

    def score(played) -> float:
        return certified_score(cfg, setup, product, played, target)

    def switched(states) -> np.ndarray:
        played = strategy.copy()
        played[states] = other_strategy[states]
        return played

    differing = np.flatnonzero((strategy != other_strategy) & (product.owner == CONTROLLER))
    goal = score(other_strategy)
    where = "at the start" if target == "start" else "as the grid mean"
    print(f"{run_dir / checkpoint} ({first.env_steps:,} env steps) certifies "
          f"{score(strategy):.4f} {where}, {run_dir / against} ({other.env_steps:,}) "
          f"{goal:.4f}; their strategies differ at {len(differing)} controller states")
    if score(switched(differing)) < goal - 1e-9:
        return print("  (switching all of them does not give the second's: environment states "
                     "differ too)")
    needed, calls = minimal_corrections(list(differing),
                                        lambda trial: score(switched(trial)) >= goal - 1e-9)
    print(f"  {len(needed)} of them alone give at least {goal:.4f} ({calls} certifications):")
    for s in needed:
        both = (learned, other_learned)
        print(f"    {product.describe(s)}: {move(product, s, strategy[s], q_star, *both)} "
              f"instead of {move(product, s, other_strategy[s], q_star, *both)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", choices=("fit", "sweeps", "curriculum", "horizons", "nstep",
                                          "expected", "noise", "critical", "check",
                                          "environment", "dead", "values", "differ"))
    parser.add_argument("--run", type=Path,
                        help="critical, check, environment, values, differ: a train run's dir")
    parser.add_argument("--checkpoint", default="checkpoint.pt",
                        help="critical, check, environment, values, differ: its file")
    parser.add_argument("--against", default="best_checkpoint.pt",
                        help="differ: the run's other checkpoint")
    parser.add_argument("--target", choices=("start", "grid"), default="start",
                        help="critical: what the corrections must reach, the optimum at the "
                             "start or the grid mean with every wrong state corrected; "
                             "differ: what is compared")
    parser.add_argument("--exp", default="adversary")
    parser.add_argument("--steps", type=int, default=20_000, help="fit, expected: Adam steps")
    parser.add_argument("--counts", type=int, nargs="+",
                        default=[100, 500, 1000, 2000, 4000],
                        help="sweeps, curriculum: counts to report")
    parser.add_argument("--shortening", type=float, default=10.0,
                        help="curriculum: horizons shortened this many times at the start")
    parser.add_argument("--shortenings", type=float, nargs="+", default=[1, 3, 10, 30, 90],
                        help="horizons: factors to shorten every horizon by")
    parser.add_argument("--curriculum-sweeps", type=int, default=500,
                        help="curriculum: sweeps over which the horizons grow back")
    parser.add_argument("--encoding", choices=("one_hot", "product"), default="one_hot",
                        help="expected: one embedding per game state (the default) or per "
                             "product state")
    parser.add_argument("--sampled", action="store_true",
                        help="expected: one sampled successor instead of the expectation")
    parser.add_argument("overrides", nargs="*",
                        help="Hydra overrides, e.g. discounts.gamma_b=0.995")
    args = parser.parse_intermixed_args()  # overrides before or after options
    torch.set_num_threads(1)
    if args.study in ("critical", "check", "environment", "values", "differ") and args.run is None:
        parser.error(f"{args.study} needs --run DIR")
    if args.study == "check":
        return check(args.run, args.checkpoint, args.overrides)
    if args.study == "environment":
        return environment(args.run, args.checkpoint, args.overrides)
    if args.study == "differ":
        return differ(args.run, args.checkpoint, args.against, args.target, args.overrides)
    if args.study == "values":
        return values(args.run, args.checkpoint, args.overrides)
    if args.study == "critical":
        return critical(args.run, args.checkpoint, args.target, args.overrides)
    cfg = compose([f"+exp={args.exp}", *args.overrides])
    setup = build_setup(cfg)
    product = build_product(setup.game, setup.automaton, setup.discounts)
    started = time.perf_counter()
    tie_break = cfg.agent.tie_break  # exact ties of the exact values broken as the agent would
    {"fit": lambda: fit(cfg, setup, product, args.steps),
     "sweeps": lambda: sweeps(setup, product, sorted(args.counts), tie_break),
     "curriculum": lambda: curriculum(setup, product, sorted(args.counts), args.shortening,
                                      args.curriculum_sweeps, tie_break),
     "horizons": lambda: horizons(setup, product, args.shortenings),
     "nstep": lambda: nstep(setup, product),
     "noise": lambda: noise(setup, product, tie_break),
     "dead": lambda: dead(setup, product),
     "expected": lambda: expected(setup, product, args.steps, args.sampled,
                                  args.encoding)}[args.study]()
    print(f"({time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main()
