"""``deepcsrl-solve`` (``python scripts/solve.py`` in a checkout): solve an experiment exactly.

    deepcsrl-solve +exp=robust        # or adversary, adversary10, adversary20

Prints sizes, times, the value at the start and the certified interval; writes solution.json and
strategy.png into the Hydra run directory (move it with hydra.run.dir=DIR).
"""

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from deepcsrl.configs import CONFIG_MODULE
from deepcsrl.experiment import describe_solution, run_or_exit, solve


@hydra.main(version_base=None, config_path=CONFIG_MODULE, config_name="config")
def main(cfg: DictConfig) -> None:
    out_dir = HydraConfig.get().runtime.output_dir
    summary = run_or_exit("solve", solve, cfg, out_dir)
    print(describe_solution(summary))
    print(f"wrote {out_dir}/solution.json and {out_dir}/strategy.png")


if __name__ == "__main__":
    main()
