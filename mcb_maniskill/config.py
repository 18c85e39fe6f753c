"""Typed training configuration (the Hydra schema) and the method presets."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from .errors import UserError
from .sac import ReciprocalLidar, SACConfig
from .vec_env import GPU_SIM_BACKENDS

METHODS: dict[str, tuple[int, float | None]] = {
    "scr": (1, None),
    "mcb_k2": (2, None),
    "mcb_k2_pf3": (2, 3.0),
}
"""Method presets: name -> (collision budget K, pose-filter threshold tau in degrees)."""

ENV_PAIRS: dict[str, tuple[str, str]] = {
    "MCBNav": ("MCBNav-v0", "MCBNavUnseen-v0"),
    "MCBNavHard": ("MCBNavHard-v0", "MCBNavHardUnseen-v0"),
    "MCBNavHardV1": ("MCBNavHard-v1", "MCBNavHardUnseen-v1"),
    "MCBNavHardV2": ("MCBNavHard-v2", "MCBNavHardUnseen-v2"),
    "MCBNavHardV3": ("MCBNavHard-v3", "MCBNavHardUnseen-v3"),
    "MCBNavHardV4": ("MCBNavHard-v4", "MCBNavHardUnseen-v4"),
    "MCBNavHardV5": ("MCBNavHard-v5", "MCBNavHardUnseen-v5"),
    "MCBNavHardV6": ("MCBNavHard-v6", "MCBNavHardUnseen-v6"),
}
"""Task pairs: name -> (training family, unseen family). A run trains on one env id and
is evaluated on env ids of the same pair (by default both)."""
ENV_IDS = tuple(env_id for pair in ENV_PAIRS.values() for env_id in pair)
CONTACT_MODELS = ("slide", "stall")
"""The tasks' ``contact_model`` values (``tasks.MCBNavEnv.CONTACT_MODELS``)."""
MAX_SEED = 2**32 - 1
"""The largest seed that an env reset takes (ManiSkill seeds numpy's ``RandomState``)."""
RESET_SEED_STRIDE = 1_000_003
"""A training run seeds its env resets with ``seed * RESET_SEED_STRIDE + step`` (CPU
worker ``i`` of several adds ``i``)."""


def env_pair(env_id: str) -> str:
    """The name of the task pair that ``env_id`` belongs to."""
    for name, pair in ENV_PAIRS.items():
        if env_id in pair:
            return name
    raise UserError(f"unknown env id {env_id!r}; use one of {list(ENV_IDS)}")


def check_same_pair(eval_env_id: str, train_env_id: str) -> None:
    """Reject evaluating a policy trained on ``train_env_id`` on an env of another task pair."""
    pair = env_pair(train_env_id)
    if env_pair(eval_env_id) != pair:
        raise UserError(
            f"eval env {eval_env_id!r} is not of the task pair {list(ENV_PAIRS[pair])} of the "
            f"training env {train_env_id!r}: a run never mixes task pairs"
        )


LENGTH_AND_LOGGING_FIELDS = frozenset(
    {
        "resume",
        "total_steps",
        "log_every",
        "torch_threads",
        "record_eval_episodes",
        "record_train_episodes",
    }
)
""":class:`TrainConfig` fields that set how long a run goes and what it logs or records,
not what it learns from: a resumed run may change them (every other field must be the
checkpoint's), and a report compares runs that differ in them."""


@dataclass
class TrainConfig:
    """Everything a training run reads; Hydra overrides use these flat names.

    ``robot`` is the base of the training and evaluation envs (``turtlebot2``,
    ``rect_base``, ``scout_mini``, ``go2``; see :mod:`agents.mobile_base`).

    ``method`` is a preset (``scr``, ``mcb_k2``, ``mcb_k2_pf3``) that fixes
    ``collision_budget`` and ``pf_tau_deg`` when they are left at null, or ``custom``
    with an explicit ``collision_budget`` (``pf_tau_deg`` null = no filter).

    One *epoch* collects ``steps_per_epoch`` steps from each of the ``num_envs`` envs,
    then runs ``updates_per_epoch`` SAC updates. ``total_steps`` and ``eval_every``
    count env steps summed over envs.
    """

    env_id: str = "MCBNav-v0"
    robot: str = "turtlebot2"
    seed: int = 0
    method: str = "scr"
    collision_budget: int | None = None
    pf_tau_deg: float | None = None
    num_envs: int = 1
    sim_backend: str = "physx_cpu"
    device: str = "cpu"
    total_steps: int = 50_000
    eval_every: int = 2_500
    eval_episodes: int = 50
    eval_layouts: int = 1  # episodes go round-robin over the first N layouts of each env id
    eval_env_ids: list[str] | None = None  # null: both env ids of env_id's pair
    contact_model: str = "slide"
    eval_seed: int = 10_000
    layout_seed: int = 0
    num_beams: int = 36
    lidar_range: float = 4.0
    steps_per_epoch: int = 1
    updates_per_epoch: int = 1
    learning_starts: int = 1_000
    buffer_size: int = 200_000
    torch_threads: int = 1
    log_every: int = 1_000
    resume: bool = False
    record_eval_episodes: int = 0
    record_train_episodes: int = 0
    sac: SACConfig = field(default_factory=SACConfig)

    def env_kwargs(self) -> dict[str, Any]:
        """Task kwargs that the training and the evaluation envs share: the robot, the
        layouts, the LiDAR (the policy's input size and range) and the contact model."""
        return dict(
            robot_uids=self.robot,
            layout_seed=self.layout_seed,
            num_beams=self.num_beams,
            lidar_range=self.lidar_range,
            contact_model=self.contact_model,
        )


def flat_fields(cfg: TrainConfig | DictConfig) -> dict[str, Any]:
    """A config's values by dotted name: ``{"seed": 0, ..., "sac.gamma": 0.99, ...}``."""

    def flatten(node: dict[str, Any], prefix: str) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in node.items():
            if isinstance(value, dict):
                out.update(flatten(value, f"{prefix}{key}."))
            else:
                out[f"{prefix}{key}"] = value
        return out

    return flatten(OmegaConf.to_container(OmegaConf.structured(cfg), resolve=True), "")


def resolve(cfg: TrainConfig) -> TrainConfig:
    """Fill K and tau from the method preset and reject bad input before any work starts."""
    if cfg.method == "custom":
        if cfg.collision_budget is None:
            raise UserError("method=custom needs an explicit collision_budget")
    elif cfg.method in METHODS:
        budget, tau = METHODS[cfg.method]
        if cfg.collision_budget not in (None, budget) or cfg.pf_tau_deg not in (None, tau):
            raise UserError(
                f"method={cfg.method} fixes collision_budget={budget}, pf_tau_deg={tau}; "
                "use method=custom to set them freely"
            )
        cfg.collision_budget, cfg.pf_tau_deg = budget, tau
    else:
        raise UserError(f"unknown method {cfg.method!r}; use one of {[*METHODS, 'custom']}")
    if cfg.collision_budget < 1:
        raise UserError(f"collision_budget must be >= 1, got {cfg.collision_budget}")
    if cfg.pf_tau_deg is not None and not (cfg.pf_tau_deg >= 0 and math.isfinite(cfg.pf_tau_deg)):
        raise UserError(f"pf_tau_deg must be a finite angle >= 0 or null, got {cfg.pf_tau_deg}")
    pair = env_pair(cfg.env_id)
    if cfg.eval_env_ids is None:
        cfg.eval_env_ids = list(ENV_PAIRS[pair])
    for env_id in cfg.eval_env_ids:
        check_same_pair(env_id, cfg.env_id)
    if cfg.contact_model not in CONTACT_MODELS:
        raise UserError(
            f"unknown contact_model {cfg.contact_model!r}; use one of {list(CONTACT_MODELS)}"
        )
    check_robot(cfg.robot)
    positive = (
        "num_envs",
        "total_steps",
        "eval_every",
        "eval_episodes",
        "steps_per_epoch",
        "log_every",
        "buffer_size",
        "torch_threads",
    )
    for name in positive:
        if getattr(cfg, name) < 1:
            raise UserError(f"{name} must be >= 1, got {getattr(cfg, name)}")
    for name in ("batch_size", "hidden_dim", "num_layers"):
        if getattr(cfg.sac, name) < 1:
            raise UserError(f"sac.{name} must be >= 1, got {getattr(cfg.sac, name)}")
    if cfg.learning_starts < 0 or cfg.updates_per_epoch < 0:
        raise UserError("learning_starts and updates_per_epoch must be >= 0")
    if cfg.buffer_size < cfg.num_envs:
        raise UserError(
            f"buffer_size ({cfg.buffer_size}) must hold one step of every env "
            f"(num_envs={cfg.num_envs})"
        )
    check_seeds_and_sensor(cfg)
    check_sac(cfg.sac)
    if not cfg.eval_env_ids:
        raise UserError("eval_env_ids must name at least one env id")
    if cfg.total_steps % cfg.eval_every:
        raise UserError(
            f"total_steps ({cfg.total_steps}) must be a multiple of eval_every "
            f"({cfg.eval_every}): a run ends with an evaluation and its checkpoint"
        )
    epoch = cfg.num_envs * cfg.steps_per_epoch
    if cfg.eval_every % epoch:
        raise UserError(
            f"eval_every ({cfg.eval_every}) must be a multiple of "
            f"num_envs * steps_per_epoch ({epoch})"
        )
    if not 1 <= cfg.eval_layouts <= cfg.eval_episodes:
        raise UserError(
            f"eval_layouts must be in [1, eval_episodes={cfg.eval_episodes}], "
            f"got {cfg.eval_layouts}"
        )
    if cfg.record_eval_episodes < 0 or cfg.record_train_episodes < 0:
        raise UserError("record_eval_episodes and record_train_episodes must be >= 0")
    check_device(cfg.device)
    if cfg.sim_backend in GPU_SIM_BACKENDS and not torch.cuda.is_available():
        raise UserError(f"sim_backend={cfg.sim_backend} needs CUDA, which is not available here")
    return cfg


def check_seed(name: str, seed: int, largest: int) -> None:
    """Reject a seed outside ``[0, largest]``."""
    if not 0 <= seed <= largest:
        raise UserError(f"{name} must be in [0, {largest}], got {seed}")


def check_seeds_and_sensor(cfg: TrainConfig) -> None:
    """Reject seeds whose env resets would leave the range an env reset takes, a negative
    layout seed, and a LiDAR without beams or range."""
    largest_offset = cfg.total_steps + cfg.num_envs - 1
    check_seed("seed", cfg.seed, (MAX_SEED - largest_offset) // RESET_SEED_STRIDE)
    check_seed("eval_seed", cfg.eval_seed, MAX_SEED + 1 - cfg.eval_episodes)
    if cfg.layout_seed < 0:
        raise UserError(f"layout_seed must be >= 0, got {cfg.layout_seed}")
    if cfg.num_beams < 1:
        raise UserError(f"num_beams must be >= 1, got {cfg.num_beams}")
    if not (cfg.lidar_range > 0 and math.isfinite(cfg.lidar_range)):
        raise UserError(f"lidar_range must be a finite distance > 0, got {cfg.lidar_range}")


def check_sac(sac: SACConfig) -> None:
    """Reject SAC settings that would fail inside the networks or the optimisers."""
    for name in ("actor_lr", "critic_lr", "alpha_lr", "init_alpha"):
        value = getattr(sac, name)
        if not (value > 0 and math.isfinite(value)):
            raise UserError(f"sac.{name} must be finite and > 0, got {value}")
    for name in ("tau", "gamma"):
        if not 0 <= getattr(sac, name) <= 1:
            raise UserError(f"sac.{name} must be in [0, 1], got {getattr(sac, name)}")
    eps = ReciprocalLidar.BETA_EPS
    if not sac.init_beta < -eps:
        raise UserError(f"sac.init_beta must be < {-eps}, got {sac.init_beta}")


def check_robot(robot: str) -> None:
    """Reject a robot that the navigation tasks do not support, listing those they do."""
    from tasks import MCBNavEnv  # the tasks import ManiSkill: only when a config is checked

    if robot not in MCBNavEnv.SUPPORTED_ROBOTS:
        raise UserError(f"unknown robot {robot!r}; use one of {MCBNavEnv.SUPPORTED_ROBOTS}")


def check_device(device: str) -> None:
    """Reject a device that torch does not know, or CUDA where none is available."""
    try:
        kind = torch.device(device).type
    except RuntimeError as err:
        raise UserError(f"unknown device {device!r}: {err}") from err
    if kind == "cuda" and not torch.cuda.is_available():
        raise UserError(f"device={device} needs CUDA, which is not available here; use device=cpu")


@dataclass
class EvalConfig:
    """``scripts/eval.py``: strict evaluation of one checkpoint on one env id.

    ``env_id`` null is the checkpoint's training env id; any env id must be of the
    checkpoint's task pair. Writes ``metrics.json`` and the first ``record`` episodes as
    rerun ``.rrd`` files into the Hydra run directory.
    """

    checkpoint: str = "???"
    env_id: str | None = None
    episodes: int = 50
    seed: int | None = None  # null: the first task seed of the run's own evaluations
    layout_seed: int | None = None  # null: the checkpoint's training layout seed
    eval_layouts: int | None = None  # null: the run's own, at most episodes
    record: int = 0
    device: str = "cpu"


def check_eval(cfg: EvalConfig) -> EvalConfig:
    """Reject bad evaluation input before the checkpoint is read (:func:`eval_env_id` checks
    the env id against the checkpoint's)."""
    if cfg.env_id is not None:
        env_pair(cfg.env_id)  # a known env id
    if cfg.episodes < 1:
        raise UserError(f"episodes must be >= 1, got {cfg.episodes}")
    if cfg.seed is not None:
        check_seed("seed", cfg.seed, MAX_SEED + 1 - cfg.episodes)
    if cfg.layout_seed is not None and cfg.layout_seed < 0:
        raise UserError(f"layout_seed must be >= 0, got {cfg.layout_seed}")
    if not 0 <= cfg.record <= cfg.episodes:
        raise UserError(f"record must be in [0, episodes={cfg.episodes}], got {cfg.record}")
    if cfg.eval_layouts is not None and not 1 <= cfg.eval_layouts <= cfg.episodes:
        raise UserError(
            f"eval_layouts must be in [1, episodes={cfg.episodes}], got {cfg.eval_layouts}"
        )
    check_device(cfg.device)
    return cfg


def eval_env_id(cfg: EvalConfig, train_cfg: TrainConfig) -> str:
    """The env id that ``cfg`` evaluates the policy of the run ``train_cfg`` on."""
    env_id = train_cfg.env_id if cfg.env_id is None else cfg.env_id
    check_same_pair(env_id, train_cfg.env_id)
    return env_id


EXPORT_FORMATS = ("onnx", "pt2")


@dataclass
class ExportConfig:
    """``scripts/export.py``: the deterministic actor of ``checkpoint`` as ONNX (``onnx``)
    or as a ``torch.export`` program (``pt2``) at ``out``, its metadata at ``out``.json."""

    checkpoint: str = "???"
    format: str = "onnx"
    out: str = "???"


def check_export(cfg: ExportConfig) -> ExportConfig:
    """Reject an unknown export format before the checkpoint is read."""
    if cfg.format not in EXPORT_FORMATS:
        raise UserError(f"unknown format {cfg.format!r}; use one of {list(EXPORT_FORMATS)}")
    return cfg
