"""The project's exceptions.

Every error that a user can cause with bad input (a formula, an HOA file, a map, a config) is a
subclass of :class:`DeepCSRLError`, so entry points can print its message and exit cleanly instead
of showing a traceback from deep inside.
"""


class DeepCSRLError(Exception):
    """Base class of all errors caused by bad input to deepcsrl."""


class FormulaError(DeepCSRLError, ValueError):
    """An LTL formula that does not parse or uses something unsupported."""


class AutomatonError(DeepCSRLError, ValueError):
    """An automaton that cannot be used: not deterministic, not Rabin-expressible, too large."""


class HOAError(AutomatonError):
    """An HOA file or text that does not parse."""


class SolverError(RuntimeError):
    """The exact module could not compute a result (a linear solve or an iteration that does
    not converge). Not caused by bad input; a training run logs it and goes on."""
