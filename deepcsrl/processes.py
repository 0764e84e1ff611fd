"""Child processes started by ``spawn`` (the certification worker, the process actor), safely.

A spawned child first imports the script that started the run (as ``__mp_main__``). A launcher
script without an ``if __name__ == "__main__":`` guard therefore starts the run again inside the
child: :func:`starting_worker` lets the entry points notice and skip it there, so the child goes
on to do its own work.

Worse, CPython's ``spawn`` writes the child's arguments through a pipe whose reading end the
parent keeps open until the write is done (``popen_spawn_posix``), so a child that dies before
reading them leaves the parent blocked in that write forever once they exceed the pipe's buffer
(64 KiB) — a run that hangs, deaf to Ctrl-C. Large arguments therefore travel as a
:class:`Parcel`: pickled into a temporary file, of which only the path goes through the pipe.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import pickle
import tempfile


def starting_worker() -> bool:
    """Whether this process is a spawned child still importing its parent's main script (so a
    call to an entry point now comes from an unguarded launcher, not from the user)."""
    return bool(getattr(multiprocessing.current_process(), "_inheriting", False))


class Parcel:
    """A value handed to a spawned child through a temporary file: the child calls
    :meth:`open` (which also removes the file); the parent calls :meth:`remove` when the child
    is gone, in case it died before opening it."""

    def __init__(self, value) -> None:
        descriptor, self.path = tempfile.mkstemp(prefix="deepcsrl-parcel-", suffix=".pkl")
        with os.fdopen(descriptor, "wb") as file:
            pickle.dump(value, file, protocol=pickle.HIGHEST_PROTOCOL)

    def open(self):
        """The value (once: the file is removed)."""
        with open(self.path, "rb") as file:
            value = pickle.load(file)
        self.remove()
        return value

    def remove(self) -> None:
        with contextlib.suppress(FileNotFoundError):
            os.remove(self.path)
