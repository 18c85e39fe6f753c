"""Checkpoint files: atomic writes, agent construction and loading a stored policy."""

from __future__ import annotations

import os
import pickle
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf

from .config import TrainConfig
from .errors import UserError
from .sac import SAC

CHECKPOINT = "checkpoint.pt"
"""File name of the resumable training state in a run directory."""


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """Call ``write(tmp_path)`` and move the result over ``path`` in one rename."""
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    os.replace(tmp, path)


def make_agent(obs_dim: int, cfg: TrainConfig, device: torch.device) -> SAC:
    """The SAC agent of a run: 2-D actions, the first ``cfg.num_beams`` inputs are LiDAR
    ranges."""
    return SAC(obs_dim, 2, cfg.num_beams, cfg.lidar_range, cfg.sac, device)


def stored_config(state: dict) -> TrainConfig:
    """The resolved config of the run that wrote the checkpoint ``state``; fields that the
    file predates take their defaults."""
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(TrainConfig), state["config"]))


def read_checkpoint(path: Path) -> dict[str, Any]:
    """The contents of a checkpoint file, on the CPU (the random-number generator states
    must stay there; ``load_state_dict`` moves the rest to its module's device); a clear
    error for a missing or unreadable file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint not found: {path}")
    try:
        return torch.load(path, map_location="cpu", weights_only=False)
    except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError) as err:
        raise UserError(f"{path} is not a valid mcb-maniskill checkpoint: {err}") from err


def load_policy(path: Path, device: torch.device | str = "cpu") -> tuple[SAC, TrainConfig]:
    """The agent and config stored in a training checkpoint (``checkpoint.pt`` or a policy
    snapshot), on ``device`` of any type (a GPU run's policy loads onto the CPU and back;
    :meth:`SAC.load_state_dict` re-seeds the action noise then); raises a clear error for a
    missing or unreadable file."""
    return policy_from_state(read_checkpoint(path), path, device)


def policy_from_state(
    state: dict[str, Any], path: Path, device: torch.device | str = "cpu"
) -> tuple[SAC, TrainConfig]:
    """:func:`load_policy` of the contents ``state`` already read from the file ``path``."""
    try:
        cfg = stored_config(state)
        agent = make_agent(state["obs_dim"], cfg, torch.device(device))
        agent.load_state_dict(state["agent"])
    except (KeyError, TypeError, RuntimeError, ValueError) as err:  # a file of other contents
        raise UserError(f"{path} is not a valid mcb-maniskill checkpoint: {err}") from err
    return agent, cfg
