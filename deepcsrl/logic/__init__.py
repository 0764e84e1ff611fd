"""LTL formulas and deterministic Rabin automata (knows nothing about games)."""

from deepcsrl.logic.automaton import RabinAutomaton
from deepcsrl.logic.formula import atomic_propositions, parse_formula
from deepcsrl.logic.hoa import read_hoa, write_hoa
from deepcsrl.logic.translate import Translation, translate, translate_with_candidates

__all__ = [
    "RabinAutomaton",
    "Translation",
    "atomic_propositions",
    "parse_formula",
    "read_hoa",
    "translate",
    "translate_with_candidates",
    "write_hoa",
]
