"""A certification that the exact module cannot compute never ends a run: it is logged, marked in
``history`` and the run goes on; nor does a bound end a solve for the optimum (the solver failure
is simulated; real ones happen on large products, e.g. an ill-conditioned linear solve or values
that cannot be proven)."""

import json
import logging

import numpy as np

import deepcsrl.run.evaluation as evaluation
from deepcsrl.configs import compose
from deepcsrl.errors import SolverError
from deepcsrl.training import train

TINY = ["+exp=robust", "agent=tabular", "agent.total_steps=120000", "agent.num_envs=256",
        "train.log_every=10", "train.eval_every=50000", "seed=3",
        "train.report_tolerances=[0.001]", "train.final_check=false"]


def test_a_failed_certification_is_marked_and_the_run_goes_on(tmp_path, monkeypatch, caplog):
    certify = evaluation.certified_probability
    calls, refused = [], []

    def flaky(product, strategy, sources=None, backend="auto"):
        calls.append(np.ndim(strategy))
        if len([c for c in calls if c == 1]) == 2 and np.ndim(strategy) == 1:
            refused.append(strategy)
            raise SolverError("sparse solve of 7 unknowns did not converge (simulated)")
        return certify(product, strategy, sources, backend)

    monkeypatch.setattr(evaluation, "certified_probability", flaky)
    with caplog.at_level(logging.ERROR):
        result = train(compose(TINY), tmp_path)
    history = result["history"]
    assert len(history) == 3 and result["finished"]
    failed = history[1]
    assert failed["error"] == "SolverError: sparse solve of 7 unknowns did not converge " \
                              "(simulated)"
    assert np.isnan(failed["certified_probability"]) and failed["mixed_certified_probability"] == {}
    assert "error" not in history[0] and "error" not in history[2]
    assert history[2]["certified_probability"] == result["start"]["certified_probability"] >= 0
    assert "could not certify the strategy at" in caplog.text
    written = json.loads((tmp_path / "train_result.json").read_text())
    assert written["history"][1]["certified_probability"] is None  # JSON has no nan
    assert (tmp_path / "curve.png").stat().st_size > 0
    # the strategy that could not be certified is kept for reproducing the failure
    kept = np.load(tmp_path / f"uncertified_strategy_{failed['env_steps']}.npy")
    np.testing.assert_array_equal(kept, refused[0])
    assert sorted(p.name for p in tmp_path.glob("uncertified_strategy_*")) == \
        [f"uncertified_strategy_{failed['env_steps']}.npy"]


def test_a_bound_the_solver_cannot_compute_becomes_the_trivial_one(monkeypatch, caplog):
    """The optimum's bounds survive a solver failure too: a best response that cannot be solved
    leaves the upper bound at 1 (still sound), logged and marked ``failed``, with the lower
    bound the certified one; the run's other settings are unaffected."""
    import deepcsrl.exact.certify as certify_module
    from deepcsrl.exact import optimum_bounds
    from deepcsrl.experiment import build_setup

    setup = build_setup(compose(["+exp=adversary"]))

    def fails(product, strategy, backend="native", controller_strategy=None):
        raise SolverError("values could not be proven (simulated)")

    monkeypatch.setattr(certify_module, "best_response_probability", fails)
    with caplog.at_level(logging.WARNING):
        # the experiment's discounts alone: their lower bound is not the optimum everywhere,
        # so the best response must be solved
        bounds = optimum_bounds(setup.game, setup.automaton, [setup.discounts])
    (attempt,) = bounds.attempts
    real_states = ~bounds.product.is_dummy
    assert attempt.upper_by == "failed" and (attempt.upper[real_states] == 1.0).all()
    assert "the upper bound at" in caplog.text and "trivial bound" in caplog.text
    lower, upper = bounds.at(bounds.product.start)
    assert abs(lower - 0.2) < 1e-9 and upper == 1.0
