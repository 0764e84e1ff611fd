"""Random text fed to the formula, map and HOA parsers: each either parses or raises one of the
project's errors (never another exception), within hypothesis' deadline (never a hang)."""

import string

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from deepcsrl.errors import DeepCSRLError
from deepcsrl.games import parse_map
from deepcsrl.logic import read_hoa, translate, write_hoa

FORMULA_PIECES = ["a", "b", "c", "G", "F", "X", "U", "R", "&", "|", "!", "->", "(", ")", " ",
                  "true", "1", "{", "@", "GF", "\"x y\""]
HOA = write_hoa(translate("GF b & FG c"))
MAP = "name: m\nlayout: |\n  ..#\n  .T.\nlabels: |\n  {b} {} {}\n  {} {c,d} {}\n"

SETTINGS = dict(max_examples=120, deadline=5000, suppress_health_check=[HealthCheck.too_slow])


def parses_or_refuses(parse, text) -> None:
    try:
        parse(text)
    except DeepCSRLError:
        pass


@settings(**SETTINGS)
@given(st.lists(st.sampled_from(FORMULA_PIECES), max_size=12).map("".join))
def test_formulas(text):
    parses_or_refuses(translate, text)


def mutations(text: str):
    """The text with a random slice replaced by random printable characters, or cut short."""
    return st.tuples(st.integers(0, len(text)), st.integers(0, 40),
                     st.text(string.printable, max_size=8)).map(
        lambda t: text[:t[0]] + t[2] + text[t[0] + t[1]:])


@settings(**SETTINGS)
@given(mutations(HOA))
def test_hoa_texts(text):
    parses_or_refuses(read_hoa, text)


@settings(**SETTINGS)
@given(mutations(MAP))
def test_map_texts(text):
    parses_or_refuses(parse_map, text)
