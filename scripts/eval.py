"""Evaluate a checkpoint with the strict protocol (any collision ends the episode):
`python scripts/eval.py checkpoint=runs/.../checkpoint.pt env_id=MCBNavUnseen-v0 record=3`.

Writes `metrics.json` (SR, AV, AEL, ANS) and the first `record` episodes as rerun
`.rrd` files into the Hydra run directory (`hydra.run.dir=...` moves it).
"""

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from mcb_maniskill.cli import user_errors
from mcb_maniskill.evaluation import evaluate_checkpoint
from mcb_maniskill.hydra_app import CONFIG_MODULE, register_schema, to_object

register_schema()


@hydra.main(version_base="1.3", config_path=f"pkg://{CONFIG_MODULE}", config_name="eval")
def main(cfg: DictConfig) -> None:
    with user_errors():
        eval_cfg = to_object(cfg)
        result = evaluate_checkpoint(eval_cfg, Path(HydraConfig.get().runtime.output_dir))
    print({k: result[k] for k in ("env_id", "episodes", "sr", "av", "ael", "ans")})


if __name__ == "__main__":
    main()
