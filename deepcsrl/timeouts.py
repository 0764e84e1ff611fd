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


class ChildCall:
    """``work()`` started now in a forked child process (it sees this process's memory as it is
    now; its answer is pickled back), while this process goes on; :meth:`result` waits for it.

    ``daemon=False`` lets the child fork children of its own (e.g. Storm's time-limited call);
    it is killed all the same when its result is not waited for to the end.
    """

    def __init__(self, work: Callable[[], T], daemon: bool = True) -> None:
        context = multiprocessing.get_context("fork")
        self._receive, send = context.Pipe(duplex=False)

        def run() -> None:
            try:
                answer = (True, work())
            except BaseException as error:  # noqa: BLE001 - reported to the parent
                answer = (False, f"{type(error).__name__}: {error}")
            send.send(answer)

        self._child = context.Process(target=run, daemon=daemon)
        self._child.start()
        send.close()

    def result(self, timeout_s: float = float("inf")) -> tuple[bool, T | None]:
        """``(True, work())``, or ``(False, None)`` when it took longer than ``timeout_s``
        seconds from now (the child is then killed).

        Raises:
            ChildFailed: the child raised or died before answering.
        """
        # poll takes at most 2^31 ms (~24 days): longer limits, infinity included, mean no limit
        timeout_s = min(timeout_s, MAX_TIMEOUT_S)
        child = self._child
        try:
            if not self._receive.poll(timeout_s):
                return False, None
            try:
                finished, value = self._receive.recv()
            except EOFError:
                child.join()
                raise ChildFailed(f"the child process died without an answer (exit code "
                                  f"{child.exitcode})") from None
            if not finished:
                raise ChildFailed(value)
            return True, value
        finally:  # the child may still block on a pipe nobody reads: never wait on it
            self.cancel()

    def cancel(self) -> None:
        """Kill the child if it is still running."""
        if self._child.is_alive():
            self._child.kill()
        self._child.join()


def call_with_timeout(work: Callable[[], T], timeout_s: float) -> tuple[bool, T | None]:
    """``(True, work())``, computed in a forked child process (it sees this process's memory as
    it is now; its answer is pickled back), or ``(False, None)`` when it took longer than
    ``timeout_s`` seconds (the child is then killed).

    Raises:
        ChildFailed: the child raised or died before answering.
    """
    return ChildCall(work).result(timeout_s)
