"""The optimum cache: keyed by content, reused by solve and train, never trusted when unreadable."""

import dataclasses
import logging

import numpy as np
import pytest

from deepcsrl.configs import compose
from deepcsrl.exact import optimum_bounds
from deepcsrl.exact.cache import OptimumCache, bounds_key, load_bounds, save_bounds
from deepcsrl.experiment import build_setup, discount_schedule, optimum
from deepcsrl.product import Discounts

SCHEDULE = [Discounts(0.9, 0.99, 0.9999), Discounts(0.999, 0.999999, 0.999999999)]


@pytest.fixture(scope="module")
def setup():
    return build_setup(compose(["+exp=robust"]))


@pytest.fixture(scope="module")
def bounds(setup):
    return optimum_bounds(setup.game, setup.automaton, SCHEDULE)


def test_key_is_the_content(setup):
    game, automaton = setup.game, setup.automaton
    key = bounds_key(game, automaton, SCHEDULE, 1e-9)
    assert key == bounds_key(dataclasses.replace(game, state_names=None), automaton, SCHEDULE,
                             1e-9)  # names are not content
    probabilities = game.probabilities.copy()
    s, a = np.argwhere(game.action_mask & (probabilities.max(axis=2) < 1))[0]
    k = np.flatnonzero(probabilities[s, a] > 0)[:2]
    probabilities[s, a, k] += [1e-3, -1e-3]  # one transition's probabilities move a little
    changed = [
        bounds_key(dataclasses.replace(game, probabilities=probabilities), automaton, SCHEDULE,
                   1e-9),
        bounds_key(dataclasses.replace(game, start=(game.start + 1) % game.num_states),
                   automaton, SCHEDULE, 1e-9),
        bounds_key(game, dataclasses.replace(automaton, initial=1), SCHEDULE, 1e-9),
        bounds_key(game, automaton, SCHEDULE[:1], 1e-9),
        bounds_key(game, automaton, [Discounts(0.9, 0.99, 0.99999)] + SCHEDULE[1:], 1e-9),
        bounds_key(game, automaton, SCHEDULE, 1e-8),
    ]
    assert key not in changed and len(set(changed)) == len(changed)


def test_save_and_load_give_the_same_bounds(tmp_path, bounds):
    path = save_bounds(tmp_path / "b.npz", bounds)
    loaded = load_bounds(path, bounds.product)
    np.testing.assert_array_equal(loaded.lower, bounds.lower)
    np.testing.assert_array_equal(loaded.upper, bounds.upper)
    assert loaded.certified_by == bounds.certified_by and loaded.cached_from == str(path)
    assert len(loaded.attempts) == len(bounds.attempts)
    for mine, theirs in zip(loaded.attempts, bounds.attempts):
        assert mine.discounts == theirs.discounts and mine.seconds == theirs.seconds
        assert mine.upper_by == theirs.upper_by
        np.testing.assert_array_equal(mine.solution.strategy, theirs.solution.strategy)
        np.testing.assert_array_equal(mine.solution.q_values, theirs.solution.q_values)
        assert mine.solution.iterations == theirs.solution.iterations
        assert isinstance(mine.solution.iterations, int)


def test_load_refuses_a_file_of_another_product(tmp_path, setup, bounds):
    path = save_bounds(tmp_path / "b.npz", bounds)
    other = optimum_bounds(setup.game, setup.automaton, SCHEDULE[1:])
    with pytest.raises(ValueError, match="discounts"):
        load_bounds(path, other.product)


def test_second_optimum_is_read_from_the_cache(tmp_path):
    cfg = compose(["+exp=robust", f"solve.cache_dir={tmp_path}"])
    setup = build_setup(cfg)
    first = optimum(cfg, setup)
    assert first.cached_from is None
    files = list((tmp_path / "optimum").glob("*.npz"))
    assert len(files) == 1
    second = optimum(cfg, setup)
    assert second.cached_from == str(files[0])
    np.testing.assert_array_equal(second.lower, first.lower)
    # another input, another file; the first stays
    other = compose(["+exp=robust", f"solve.cache_dir={tmp_path}", "solve.tolerance=1e-8"])
    assert optimum(other, build_setup(other)).cached_from is None
    assert len(list((tmp_path / "optimum").glob("*.npz"))) == 2


def test_unreadable_cache_file_is_solved_again(tmp_path, caplog):
    cfg = compose(["+exp=robust", f"solve.cache_dir={tmp_path}"])
    setup = build_setup(cfg)
    path = OptimumCache(tmp_path).path(setup.game, setup.automaton, discount_schedule(cfg),
                                       float(cfg.solve.tolerance))
    path.parent.mkdir(parents=True)
    path.write_bytes(b"not an npz file")
    with caplog.at_level(logging.WARNING):
        bounds = optimum(cfg, setup)
    assert bounds.cached_from is None and "unreadable" in caplog.text
    assert optimum(cfg, setup).cached_from == str(path)  # rewritten with the good bounds


def test_null_cache_dir_always_solves(tmp_path, monkeypatch):
    monkeypatch.setenv("DEEPCSRL_CACHE_DIR", str(tmp_path))
    cfg = compose(["+exp=robust", "solve.cache_dir=null"])
    setup = build_setup(cfg)
    assert optimum(cfg, setup).cached_from is None
    assert optimum(cfg, setup).cached_from is None
    assert not (tmp_path / "optimum").exists()


def test_default_cache_dir_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("DEEPCSRL_CACHE_DIR", str(tmp_path / "mine"))
    assert compose([]).solve.cache_dir == str(tmp_path / "mine")
    monkeypatch.delenv("DEEPCSRL_CACHE_DIR")
    assert compose([]).solve.cache_dir == "~/.cache/deepcsrl"
