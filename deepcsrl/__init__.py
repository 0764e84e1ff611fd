"""deepcsrl: model-free (deep) minimax-Q for stochastic games with LTL objectives.

Pipeline: formula → :mod:`deepcsrl.logic` (Rabin automaton) → product game → learners, with every
learned strategy certified exactly.
"""

from deepcsrl.errors import AutomatonError, DeepCSRLError, FormulaError, HOAError

__version__ = "0.1.0"

__all__ = ["AutomatonError", "DeepCSRLError", "FormulaError", "HOAError", "__version__"]
