"""Independent verification with Storm: the MDP a controller strategy induces, in DRN, and
Storm's ``Pmin=? [φ]`` on it."""

from __future__ import annotations

import numpy as np
from ltl_lasso import from_spot

from deepcsrl.games import CONTROLLER

STUCK = "stuckforever"


def storm_formula(f) -> str:
    """Storm syntax, fully parenthesised (Storm gives G and F lower precedence than &)."""
    kind = f[0]
    if kind == "ap":
        return f'"{f[1]}"'
    if kind in ("true", "false"):
        return kind
    a = storm_formula(f[1])
    if kind == "!":
        return f"(!{a})"
    if kind in ("X", "F", "G"):
        return f"({kind} {a})"
    b = storm_formula(f[2])
    return {
        "&": f"({a} & {b})", "|": f"({a} | {b})", "->": f"((!{a}) | {b})",
        "<->": f"(({a} & {b}) | ((!{a}) & (!{b})))", "xor": f"(({a} & (!{b})) | ((!{a}) & {b}))",
        "U": f"({a} U {b})", "R": f"(!((!{a}) U (!{b})))", "W": f"(({a} U {b}) | (G {a}))",
        "M": f"({b} U ({a} & {b}))",
    }[kind]


def induced_mdp(product, strategy):
    """DRN text of the environment's MDP under a controller strategy (pure ``[P]`` or randomized
    ``[P, A*]``, whose ε-switches are pure), over the states where the game takes a step (ε-chains
    are followed; a chain that switches forever goes to a sink labeled STUCK), and the MDP state of
    each product state."""
    P, A = product.num_states, product.num_game_actions
    controller = product.owner == CONTROLLER
    if strategy.ndim == 2:  # randomized: the controller's one action mixes its support
        weights = strategy
        strategy = strategy.argmax(axis=1)
    else:
        weights = np.eye(product.num_actions)[strategy]
    switching = controller & (strategy >= A)
    resolved = np.full(P, -2)
    for p in range(P):
        seen, current = [], p
        while product.is_dummy[current] or switching[current]:
            if current in seen:
                current = -1
                break
            seen.append(current)
            action = 0 if product.is_dummy[current] else strategy[current]
            current = int(product.successors[current, action, 0])
        resolved[p] = current
    steps = np.flatnonzero(~product.is_dummy & ~switching)
    number = {int(p): i for i, p in enumerate(steps)}
    sink = len(steps)

    def state_of(p):
        r = resolved[p]
        return sink if r < 0 else number[int(r)]

    lines = []
    choices = 0
    start = state_of(product.start)
    for i, p in enumerate(steps):
        props = sorted(product.game.label_set(int(product.game_state[p])))
        labels = " ".join(props + (["init"] if i == start else []))
        lines.append(f"state {i} {labels}".rstrip())
        actions = [int(strategy[p])] if controller[p] else np.flatnonzero(product.action_mask[p])
        for a in actions:
            choices += 1
            lines.append(f"\taction {a}")
            merged = {}
            mix = np.flatnonzero(weights[p] > 0) if controller[p] else [a]
            for b in mix:
                w = weights[p, b] if controller[p] else 1.0
                for t, prob in zip(product.successors[p, b], product.probabilities[p, b]):
                    if prob > 0:
                        merged[state_of(t)] = merged.get(state_of(t), 0) + w * prob
            lines += [f"\t\t{t} : {float(prob)!r}" for t, prob in sorted(merged.items())]
    lines += [f"state {sink} {STUCK}" + (" init" if start == sink else ""), "\taction 0",
              f"\t\t{sink} : 1"]
    # an unreachable state that carries every proposition, so Storm knows all their names
    lines += [f"state {sink + 1} {' '.join(product.game.aps)}", "\taction 0",
              f"\t\t{sink + 1} : 1"]
    header = ["@type: MDP", "@parameters", "", "@reward_models", "", "@nr_states",
              str(sink + 2), "@nr_choices", str(choices + 2), "@model"]
    return "\n".join(header + lines) + "\n", np.array([state_of(p) for p in range(P)])


def storm_pmin(product, strategy, formula: str, tmp_path) -> np.ndarray:
    """Storm's Pmin of the formula from every product state whose DRA state is initial (nan
    elsewhere: Storm starts the formula afresh, we continue the automaton run)."""
    import spot
    import stormpy

    text, state_of = induced_mdp(product, np.asarray(strategy))
    path = tmp_path / "induced.drn"
    path.write_text(text)
    model = stormpy.build_model_from_drn(str(path))
    phi = storm_formula(from_spot(spot.formula(formula)))
    prop = stormpy.parse_properties(f'Pmin=? [ {phi} & (G (!"{STUCK}")) ]')[0]
    values = np.array(model_check(model, prop))
    fresh = (product.dra_state == product.automaton.initial) & ~product.is_dummy
    return np.where(fresh, values[state_of], np.nan)


def model_check(model, prop):
    import stormpy

    return stormpy.model_checking(model, prop).get_value_vector()
