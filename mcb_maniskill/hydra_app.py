"""Hydra wiring shared by the CLIs: the structured schema and config composition."""

from __future__ import annotations

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import MissingMandatoryValue

from .config import EvalConfig, ExportConfig, TrainConfig
from .errors import UserError

CONFIG_MODULE = "mcb_maniskill.conf"


def register_schema() -> None:
    """Make the typed schemas available to the config defaults lists, and the resolver
    ``${mcb.or_else:VALUE,FALLBACK}`` (VALUE, or FALLBACK where VALUE is null) to them."""
    OmegaConf.register_new_resolver(
        "mcb.or_else", lambda value, fallback: fallback if value is None else value, replace=True
    )
    ConfigStore.instance().store(name="train_schema", node=TrainConfig)
    ConfigStore.instance().store(name="eval_schema", node=EvalConfig)
    ConfigStore.instance().store(name="export_schema", node=ExportConfig)


def to_object(cfg: DictConfig) -> TrainConfig | EvalConfig | ExportConfig:
    """The typed dataclass of a composed Hydra config; a required field left unset (``???``)
    is a :class:`UserError` that names it."""
    try:
        return OmegaConf.to_object(cfg)
    except MissingMandatoryValue as err:
        raise UserError(f"{err.full_key} is required: pass {err.full_key}=...") from None
