"""``deepcsrl-train`` (``python scripts/train.py`` in a checkout): learn a controller.

    deepcsrl-train +exp=adversary                 # the paper's case study, deep minimax-Q
    deepcsrl-train +exp=robust agent=tabular      # the paper's Algorithm 1
    deepcsrl-train -m seed=0,1,2 +exp=adversary   # a sweep (hydra/launcher=joblib: in parallel)

Writes TensorBoard logs, checkpoints, train_result.json, curve.png and strategy.png into the Hydra
run directory (hydra.run.dir=DIR moves it; train.resume=true continues the run found there).
"""

import json
import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from deepcsrl.configs import CONFIG_MODULE
from deepcsrl.experiment import run_or_exit
from deepcsrl.processes import starting_worker
from deepcsrl.training import train


def main() -> None:
    """The command. In a worker process that the run spawned (the certification process, the
    process actor), which imports the launching script first, it does nothing but warn: a
    script that calls this at import, without an ``if __name__ == "__main__":`` guard, would
    otherwise start the run again inside its own worker."""
    if starting_worker():
        print("deepcsrl-train: not run inside a worker process of the run, which imports the "
              "launching script first; call main() under `if __name__ == \"__main__\":` there",
              file=sys.stderr)
        return
    _main()


@hydra.main(version_base=None, config_path=CONFIG_MODULE, config_name="config")
def _main(cfg: DictConfig) -> None:
    out_dir = HydraConfig.get().runtime.output_dir
    result = run_or_exit("train", train, cfg, out_dir)
    summary = {k: result[k] for k in ("agent", "env_steps", "seconds", "sps", "start", "best")}
    print(json.dumps(summary, indent=2, default=str))
    print(f"wrote {out_dir}/train_result.json, curve.png, strategy.png, tensorboard/")
    if result["diverged"]:
        print(f"train: {result['diverged']}", file=sys.stderr)
        sys.exit(1)
    if result["signal"] is not None:  # the shell's convention for a run a signal stopped
        sys.exit(128 + int(result["signal"]))


if __name__ == "__main__":
    main()
