"""Train SAC with a collision budget: `python scripts/train.py env_id=MCBNav-v0 method=mcb_k2`.

Hydra overrides (`key=value`, `-m` for multirun sweeps) set any TrainConfig field; the run
directory is Hydra's (`hydra.run.dir=...` moves it); `resume=true` continues a stopped run.
"""

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from mcb_maniskill.cli import user_errors
from mcb_maniskill.hydra_app import CONFIG_MODULE, register_schema, to_object
from mcb_maniskill.trainer import train

register_schema()


@hydra.main(version_base="1.3", config_path=f"pkg://{CONFIG_MODULE}", config_name="train")
def main(cfg: DictConfig) -> None:
    with user_errors():
        train_cfg = to_object(cfg)
        train(train_cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()
