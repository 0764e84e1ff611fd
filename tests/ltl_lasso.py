"""LTL semantics on lasso words, written from the definitions and independent of Spot.

Formulas are tuples: ``("ap", name)``, ``("true",)``, ``("false",)``, ``(op, child)`` for
``! X F G``, ``(op, left, right)`` for ``& | -> <-> xor U R W M``. A lasso word ``u · v^ω`` of
length ``n = |u| + |v|`` has positions ``0..n-1``; the successor of ``n-1`` is ``|u|``.
Everything is evaluated on a batch of lassos of the same shape at once.
"""

from __future__ import annotations

import numpy as np
import spot

UNARY = {"!": "!", "X": "X", "F": "F", "G": "G"}
BINARY = {"&": "&", "|": "|", "->": "->", "<->": "<->", "xor": "xor",
          "U": "U", "R": "R", "W": "W", "M": "M"}


def to_text(f) -> str:
    """Spot syntax, fully parenthesised."""
    kind = f[0]
    if kind == "ap":
        return f[1]
    if kind in ("true", "false"):
        return kind
    if kind in UNARY:
        return f"{kind}({to_text(f[1])})"
    return f"({to_text(f[1])}) {kind} ({to_text(f[2])})"


_SPOT_KINDS = {"Not": "!", "X": "X", "F": "F", "G": "G", "Implies": "->", "Equiv": "<->",
               "Xor": "xor", "U": "U", "R": "R", "W": "W", "M": "M"}


def from_spot(f: spot.formula):
    """Our tuple form of a parsed Spot formula (Spot is trusted for parsing only)."""
    kind = f.kindstr()
    children = [from_spot(c) for c in f]
    if kind == "ap":
        return ("ap", f.ap_name())
    if kind == "tt":
        return ("true",)
    if kind == "ff":
        return ("false",)
    if kind in ("And", "Or"):
        op = "&" if kind == "And" else "|"
        result = children[0]
        for c in children[1:]:
            result = (op, result, c)
        return result
    if kind in _SPOT_KINDS:
        return (_SPOT_KINDS[kind], *children)
    raise ValueError(f"unsupported operator {kind}")


def propositions_of(f) -> set[str]:
    if f[0] == "ap":
        return {f[1]}
    return set().union(*(propositions_of(c) for c in f[1:] if isinstance(c, tuple)))


def random_formula(rng: np.random.Generator, aps: list[str], depth: int):
    if depth == 0 or rng.random() < 0.2:
        r = rng.random()
        if r < 0.05:
            return ("true",)
        if r < 0.1:
            return ("false",)
        return ("ap", aps[rng.integers(len(aps))])
    ops = ["!", "X", "F", "G", "&", "|", "->", "<->", "xor", "U", "R", "W", "M", "F", "G", "&", "|"]
    op = ops[rng.integers(len(ops))]
    if op in UNARY:
        return (op, random_formula(rng, aps, depth - 1))
    return (op, random_formula(rng, aps, depth - 1), random_formula(rng, aps, depth - 1))


def evaluate(f, words: np.ndarray, aps: list[str], prefix_length: int) -> np.ndarray:
    """Truth of ``f`` at position 0 of each lasso.

    Args:
        words: ``int [B, n]`` letters (bit j: ``aps[j]``); positions ``prefix_length..n-1`` loop.
    Returns:
        ``bool [B]``.
    """
    n = words.shape[1]
    successor = np.append(np.arange(1, n), prefix_length)

    def fixpoint(step, start: bool) -> np.ndarray:
        value = np.full(words.shape, start)
        while True:
            new = step(value)
            if np.array_equal(new, value):
                return value
            value = new

    def ev(g) -> np.ndarray:  # bool [B, n]
        kind = g[0]
        if kind == "ap":
            return (words >> aps.index(g[1]) & 1).astype(bool)
        if kind == "true":
            return np.ones(words.shape, bool)
        if kind == "false":
            return np.zeros(words.shape, bool)
        a = ev(g[1])
        if kind == "!":
            return ~a
        if kind == "X":
            return a[:, successor]
        if kind == "F":
            return fixpoint(lambda z: a | z[:, successor], False)
        if kind == "G":
            return fixpoint(lambda z: a & z[:, successor], True)
        b = ev(g[2])
        if kind == "&":
            return a & b
        if kind == "|":
            return a | b
        if kind == "->":
            return ~a | b
        if kind == "<->":
            return a == b
        if kind == "xor":
            return a != b
        if kind == "U":  # least: b now, or a now and U next
            return fixpoint(lambda z: b | (a & z[:, successor]), False)
        if kind == "W":  # greatest
            return fixpoint(lambda z: b | (a & z[:, successor]), True)
        if kind == "R":  # greatest: b now, and (a now or R next)
            return fixpoint(lambda z: b & (a | z[:, successor]), True)
        if kind == "M":  # least
            return fixpoint(lambda z: b & (a | z[:, successor]), False)
        raise ValueError(kind)

    return ev(f)[:, 0]


def check_language(automaton, f, rng: np.random.Generator, lassos_per_shape: int = 60,
                   max_prefix: int = 4, max_loop: int = 4) -> int:
    """Compare automaton and semantics on random lassos; returns how many were checked.

    Raises AssertionError naming the first lasso on which they disagree.
    """
    # Spot may drop propositions while parsing (e.g. "b xor b" is false): draw words over the
    # union and project them onto the automaton's alphabet.
    aps = sorted(set(automaton.aps) | propositions_of(f))
    projection = np.zeros(2 ** len(aps), dtype=np.int64)
    for letter in range(2 ** len(aps)):
        held = {ap for j, ap in enumerate(aps) if letter >> j & 1}
        projection[letter] = automaton.letter(held, ignore_unknown=True)
    checked = 0
    for p in range(max_prefix + 1):
        for l in range(1, max_loop + 1):
            words = rng.integers(2 ** len(aps), size=(lassos_per_shape, p + l))
            expected = evaluate(f, words, aps, p)
            letters = projection[words]
            got = automaton.accepts_lassos(letters[:, :p], letters[:, p:])
            bad = np.flatnonzero(expected != got)
            if bad.size:
                w = words[bad[0]]
                raise AssertionError(
                    f"{to_text(f)}: lasso prefix={w[:p].tolist()} loop={w[p:].tolist()} "
                    f"(aps {aps}) semantics={bool(expected[bad[0]])} automaton={bool(got[bad[0]])}"
                )
            checked += len(words)
    return checked
