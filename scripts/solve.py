"""Solve an experiment exactly: python scripts/solve.py +exp=robust (or adversary, adversary20).

Prints sizes, times, the value at the start and the certified interval; writes solution.json and
strategy.png into the Hydra run directory (move it with hydra.run.dir=DIR).
"""

import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from deepcsrl.errors import DeepCSRLError
from deepcsrl.experiment import describe_solution, solve


@hydra.main(version_base=None, config_path="../configs", config_name="config")
def main(cfg: DictConfig) -> None:
    out_dir = HydraConfig.get().runtime.output_dir
    try:
        summary = solve(cfg, out_dir)
    except DeepCSRLError as error:
        print(f"solve.py: {error}", file=sys.stderr)
        sys.exit(2)
    print(describe_solution(summary))
    print(f"wrote {out_dir}/solution.json and {out_dir}/strategy.png")


if __name__ == "__main__":
    main()
