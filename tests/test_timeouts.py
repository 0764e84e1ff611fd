"""call_with_timeout: the child's answer, a child killed when its time is up, a child's failure
reported."""

import os
import time

import numpy as np
import pytest

from deepcsrl.timeouts import ChildFailed, call_with_timeout


def test_the_answer_comes_back_from_the_child():
    array = np.arange(10.0)
    finished, answer = call_with_timeout(lambda: (os.getpid(), array * 2), timeout_s=30)
    assert finished
    child, doubled = answer
    assert child != os.getpid()  # it ran elsewhere, on this process's memory
    np.testing.assert_array_equal(doubled, array * 2)


def test_a_child_past_its_time_is_killed_and_nothing_comes_back():
    started = time.perf_counter()
    assert call_with_timeout(lambda: time.sleep(60), timeout_s=0.5) == (False, None)
    assert time.perf_counter() - started < 10


def test_what_the_child_raised_is_reported():
    def fail():
        raise ValueError("no such state")

    with pytest.raises(ChildFailed, match="ValueError: no such state"):
        call_with_timeout(fail, timeout_s=30)


def test_a_child_that_dies_is_reported():
    with pytest.raises(ChildFailed, match="died without an answer"):
        call_with_timeout(lambda: os._exit(3), timeout_s=30)


def test_no_limit_still_brings_back_a_large_answer():
    # a limit too large for poll (it raised, and the parent then waited on a child blocked on
    # writing its answer to a pipe nobody read: a hang) is taken as no limit
    finished, answer = call_with_timeout(lambda: np.ones(10**6), timeout_s=float("inf"))
    assert finished and answer.sum() == 10**6
