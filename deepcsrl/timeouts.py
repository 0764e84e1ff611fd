"""Calling C++ code that Python cannot interrupt (Spot's translation, Storm's solvers) under a
time limit: the call runs in a forked child, which is killed when the time is up."""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


class ChildFailed(RuntimeError):
    """The child ended without an answer: it raised (the message says what) or it died."""


MAX_TIMEOUT_S = 2e6
"""Limits above this (~23 days, infinity included) are taken as this."""


def call_with_timeout(work: Callable[[], T], timeout_s: float) -> tuple[bool, T | None]:
    """``(True, work())``, computed in a forked child process (it sees this process's memory as
    it is now; its answer is pickled back), or ``(False, None)`` when it took longer than
    ``timeout_s`` seconds (the child is then killed).

    Raises:
        ChildFailed: the child raised or died before answering.
    """
    # poll takes at most 2^31 ms (~24 days): longer limits, infinity included, mean no limit
    timeout_s = min(timeout_s, MAX_TIMEOUT_S)
    context = multiprocessing.get_context("fork")
    receive, send = context.Pipe(duplex=False)

    def run() -> None:
        try:
            answer = (True, work())
        except BaseException as error:  # noqa: BLE001 - reported to the parent, not swallowed
            answer = (False, f"{type(error).__name__}: {error}")
        send.send(answer)

    child = context.Process(target=run, daemon=True)
    child.start()
    send.close()
    try:
        if not receive.poll(timeout_s):
            child.kill()
            return False, None
        try:
            finished, value = receive.recv()
        except EOFError:
            child.join()
            raise ChildFailed(f"the child process died without an answer (exit code "
                              f"{child.exitcode})") from None
        if not finished:
            raise ChildFailed(value)
        return True, value
    finally:  # the child may still block on a pipe nobody reads (poll raised): never wait on it
        if child.is_alive():
            child.kill()
        child.join()
