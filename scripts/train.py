"""Learn a controller: python scripts/train.py +exp=adversary (or +exp=robust).

Writes TensorBoard logs, checkpoints, train_result.json and strategy.png into the Hydra run
directory (hydra.run.dir=DIR moves it; train.resume=true continues the run found there).
"""

import json
import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from deepcsrl.experiment import run_or_exit
from deepcsrl.training import train


@hydra.main(version_base=None, config_path="../configs", config_name="config")
def main(cfg: DictConfig) -> None:
    out_dir = HydraConfig.get().runtime.output_dir
    result = run_or_exit("train.py", train, cfg, out_dir)
    summary = {k: result[k] for k in ("agent", "env_steps", "seconds", "sps", "start", "best")}
    print(json.dumps(summary, indent=2, default=str))
    print(f"wrote {out_dir}/train_result.json, strategy.png, tensorboard/")
    if result["diverged"]:
        print(f"train.py: {result['diverged']}", file=sys.stderr)
        sys.exit(1)
    if result["signal"] is not None:  # the shell's convention for a run a signal stopped
        sys.exit(128 + int(result["signal"]))


if __name__ == "__main__":
    main()
