"""Export a trained policy for deployment: the deterministic actor as ONNX or ``torch.export``.

The exported program maps ``obs`` [B, obs_dim], the raw observation exactly as the env
produces it (LiDAR ranges in metres first; the actor's reciprocal LiDAR transform is part
of the program), to two outputs:

- ``action`` [B, 2] in [-1, 1], equal to ``SAC.act(obs, deterministic=True)``;
- ``cmd_vel`` [B, 2], the same action as ``(v [m/s], w [rad/s])`` for the run's robot,
  mapped linearly onto its action bounds as the env's controller does.

Next to the file ``FILE`` goes ``FILE.json`` (:func:`deployment_metadata`): the observation
layout, the action bounds, the robot, the control rate and a hash of the training config,
everything :func:`mcb_maniskill.deploy.scan_to_obs` needs to build observations on a robot.
"""

from __future__ import annotations

import copy
import hashlib
import json
import logging
from dataclasses import asdict
from pathlib import Path
from typing import Any

import torch
from torch import Tensor, nn

from .checkpoint import policy_from_state, read_checkpoint
from .config import (
    LENGTH_AND_LOGGING_FIELDS,
    ExportConfig,
    TrainConfig,
    check_export,
    flat_fields,
)
from .errors import UserError
from .sac import SAC, Actor
from .vec_env import make_single_env

log = logging.getLogger(__name__)

INPUT_NAME = "obs"
OUTPUT_NAMES = ("action", "cmd_vel")
OBSERVATION_ORDER = ("lidar", "goal_distance", "goal_bearing", "v", "w")
"""The entries of an observation in order; all but the LiDAR are one number each."""
UNITS = {"lidar": "m", "goal_distance": "m", "goal_bearing": "rad", "v": "m/s", "w": "rad/s"}


class DeployedActor(nn.Module):
    """The deterministic actor of a trained SAC: ``obs -> (action, cmd_vel)``.

    ``low`` and ``high`` are the robot's command bounds ``(v, w)``; ``cmd_vel`` is
    ``centre + action * half_range``, the env controller's affine map.
    """

    def __init__(self, actor: Actor, low: list[float], high: list[float]):
        super().__init__()
        self.actor = copy.deepcopy(actor).requires_grad_(False)
        low_t, high_t = torch.tensor(low), torch.tensor(high)
        self.register_buffer("centre", (high_t + low_t) * 0.5)
        self.register_buffer("half_range", (high_t - low_t) * 0.5)

    def forward(self, obs: Tensor) -> tuple[Tensor, Tensor]:
        action = torch.tanh(self.actor(obs)[0])
        return action, action * self.half_range + self.centre


def config_hash(cfg: TrainConfig) -> str:
    """SHA-256 of what a training config learns from: its flat fields but
    :data:`~mcb_maniskill.config.LENGTH_AND_LOGGING_FIELDS`, as sorted-key JSON (a resumed,
    extended run keeps the hash)."""
    fields = {k: v for k, v in flat_fields(cfg).items() if k not in LENGTH_AND_LOGGING_FIELDS}
    text = json.dumps(fields, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def deployment_metadata(env, cfg: TrainConfig, fmt: str, step: int | None) -> dict[str, Any]:
    """What a robot needs besides the program, read from a built env of the run (the
    truth for beams, range, bounds and rate) and the run's config."""
    u = env.unwrapped
    low, high = u.agent.action_bounds()
    footprint = u.agent.footprint
    sizes = [u.num_beams, 1, 1, 1, 1]
    starts = [sum(sizes[:i]) for i in range(len(sizes))]
    return {
        "format": fmt,
        "input": {"name": INPUT_NAME, "shape": ["batch", sum(sizes)], "dtype": "float32"},
        "outputs": {
            "action": "[batch, 2] in [-1, 1] (forward, turn)",
            "cmd_vel": "[batch, 2]: forward velocity v [m/s], yaw rate w [rad/s]",
        },
        "observation": {
            "obs_dim": sum(sizes),
            "layout": [
                {"name": name, "start": start, "stop": start + size, "unit": UNITS[name]}
                for name, start, size in zip(OBSERVATION_ORDER, starts, sizes, strict=True)
            ],
            "num_beams": u.num_beams,
            "beam_angles_rad": u.beam_angles.tolist(),
            "beam_frame": "base frame at the base centre, x forward, angles counter-clockwise",
            "lidar_range_m": u.lidar_range,
            "lidar_clipping": "ranges clipped to [0, lidar_range_m]; a beam without a hit "
            "reads lidar_range_m",
            "goal": "distance and bearing of the goal in the base frame, bearing in (-pi, pi]",
            "velocity": "measured forward velocity v and yaw rate w",
        },
        "action_bounds": {"low": low, "high": high, "names": ["v [m/s]", "w [rad/s]"]},
        "robot": {
            "uid": u.agent.uid,
            "footprint": {"kind": type(footprint).__name__, **asdict(footprint)},
        },
        "control_rate_hz": u.control_freq,
        "training": {
            "config_sha256": config_hash(cfg),
            "env_id": cfg.env_id,
            "method": cfg.method,
            "seed": cfg.seed,
            "step": step,
        },
    }


def export_actor(model: DeployedActor, obs_dim: int, fmt: str, out: Path) -> None:
    """Write ``model`` to ``out`` as ONNX (``torch.onnx``'s dynamo exporter) or as a
    ``torch.export`` program (``torch.export.save``), with a dynamic batch size."""
    example = (torch.zeros(2, obs_dim),)
    dynamic = {INPUT_NAME: {0: torch.export.Dim("batch")}}
    if fmt == "onnx":
        program = torch.onnx.export(
            model,
            example,
            dynamo=True,
            input_names=[INPUT_NAME],
            output_names=list(OUTPUT_NAMES),
            dynamic_shapes=dynamic,
            verbose=False,
        )
        program.save(str(out))
    else:
        torch.export.save(torch.export.export(model, example, dynamic_shapes=dynamic), out)


def export_policy(
    agent: SAC, cfg: TrainConfig, env, fmt: str, out: Path, step: int | None = None
) -> Path:
    """Write the deterministic actor of ``agent`` (trained as ``cfg``; ``env`` a built env
    of the run) to ``out`` and its metadata to ``out.json``; returns the metadata path."""
    out = Path(out)
    meta = deployment_metadata(env, cfg, fmt, step)
    obs_dim = env.unwrapped.single_observation_space.shape[0]
    if agent.actor.net[0].in_features != obs_dim:
        raise UserError(
            f"the policy takes {agent.actor.net[0].in_features} inputs, the env of its run "
            f"gives {obs_dim}"
        )
    bounds = meta["action_bounds"]
    model = DeployedActor(agent.actor, bounds["low"], bounds["high"]).cpu().eval()
    out.parent.mkdir(parents=True, exist_ok=True)
    export_actor(model, obs_dim, fmt, out)
    meta_path = out.with_name(out.name + ".json")
    meta_path.write_text(json.dumps(meta, indent=2))
    log.info("wrote %s and %s", out, meta_path)
    return meta_path


def export_checkpoint(cfg: ExportConfig) -> Path:
    """``scripts/export.py``: export the policy of ``cfg.checkpoint``; returns the
    metadata path."""
    cfg = check_export(cfg)
    path = Path(cfg.checkpoint)
    state = read_checkpoint(path)
    agent, train_cfg = policy_from_state(state, path)
    step = state["step"]
    env = make_single_env(train_cfg.env_id, **train_cfg.env_kwargs())
    try:
        return export_policy(agent, train_cfg, env, cfg.format, Path(cfg.out), step)
    finally:
        env.close()
