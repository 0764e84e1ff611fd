"""The parts of a training run beside the learner (see :mod:`deepcsrl.training`)."""
