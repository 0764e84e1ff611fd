"""The command-line entry points (``deepcsrl-train``, ``deepcsrl-solve``, ``deepcsrl-summarize``);
``scripts/*.py`` in a checkout call the same functions."""
