"""Export the deterministic actor of a checkpoint for deployment:
`python scripts/export.py checkpoint=runs/.../checkpoint.pt format=onnx out=policy.onnx`.

`format=onnx` writes an ONNX model (run it with onnxruntime), `format=pt2` a
`torch.export` program (`torch.export.load(FILE).module()`). Both take `obs` [B, obs_dim],
the raw env observation, and return `action` [B, 2] in [-1, 1] and `cmd_vel` [B, 2]
(m/s, rad/s). `FILE.json` beside it holds the observation layout, action bounds, robot,
control rate and training-config hash (see README, "Deploying a policy"). Bad input is one
line, `error: <message>`, with exit code 2.
"""

import hydra
from omegaconf import DictConfig

from mcb_maniskill.cli import user_errors
from mcb_maniskill.export import export_checkpoint
from mcb_maniskill.hydra_app import CONFIG_MODULE, register_schema, to_object

register_schema()


@hydra.main(version_base="1.3", config_path=f"pkg://{CONFIG_MODULE}", config_name="export")
def main(cfg: DictConfig) -> None:
    with user_errors():
        export_cfg = to_object(cfg)
        export_checkpoint(export_cfg)  # logs the paths it wrote


if __name__ == "__main__":
    main()
