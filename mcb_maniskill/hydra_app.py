"""Hydra wiring shared by the CLIs: the structured schema and config composition."""

from __future__ import annotations

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from .config import TrainConfig

CONFIG_MODULE = "mcb_maniskill.conf"


def register_schema() -> None:
    """Make ``train_schema`` (the typed TrainConfig) available to config defaults lists."""
    ConfigStore.instance().store(name="train_schema", node=TrainConfig)


def to_train_config(cfg: DictConfig) -> TrainConfig:
    """The typed config of a composed Hydra config (the ``hydra`` node dropped)."""
    return OmegaConf.to_object(cfg)
