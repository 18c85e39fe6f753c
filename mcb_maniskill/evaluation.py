"""Strict evaluation: any collision ends the episode (K = 1), deterministic actions,
the same seeded start/goal tasks at every checkpoint.

Metrics (paper, "Evaluation Metrics"):

- SR: fraction of episodes that reach the goal without collision or timeout;
- AV: mean measured forward velocity over all evaluation steps of all episodes;
- AEL: mean episode length in steps;
- ANS: mean navigation score, ``1 - 2 T_s / T_max`` on success, else ``-1``.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch

from tasks import MAX_EPISODE_STEPS

from .checkpoint import atomic_write, load_policy
from .config import MAX_SEED, EvalConfig, check_eval, check_seed, eval_env_id
from .episode_recording import SubEnvRecorder
from .errors import writable_dir
from .vec_env import make_single_env

log = logging.getLogger(__name__)

Policy = Callable[[torch.Tensor], torch.Tensor]


LOG_FORMATS = {"sr": ".2f", "av": ".3f", "ael": ".1f", "ans": ".3f"}
"""Decimals of each metric in logs and on the progress bar; files keep full precision."""


@dataclass
class EvalMetrics:
    sr: float
    av: float
    ael: float
    ans: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def formatted(self) -> dict[str, str]:
        """The metrics rounded as :data:`LOG_FORMATS` says, as strings."""
        return {key: format(value, LOG_FORMATS[key]) for key, value in self.as_dict().items()}

    def __str__(self) -> str:
        """``sr=0.60 av=0.231 ael=122.6 ans=-0.350``: the log form."""
        return " ".join(f"{key}={value}" for key, value in self.formatted().items())


class Evaluator:
    """Runs the strict protocol on CPU envs kept for the whole run: per env id, one env for
    each of its first ``layouts`` layouts (``layout_offset`` 0, 1, ...; on the GPU backend
    these are training envs 0, 1, ...), which take the episodes in turn, episode ``e``
    (task seed ``seed + e``) on layout ``e % layouts``. ``env_kwargs`` go to the task
    (``layout_seed``, ``num_beams``, ``lidar_range``, ...: those of the policy's run)."""

    def __init__(
        self, env_ids: list[str], episodes: int, seed: int, layouts: int = 1, **env_kwargs
    ):
        self.episodes = episodes
        self.seed = seed
        self.envs = {
            env_id: [
                make_single_env(env_id, collision_budget=1, layout_offset=offset, **env_kwargs)
                for offset in range(layouts)
            ]
            for env_id in env_ids
        }

    def evaluate(
        self, policy: Policy, device: torch.device, record_dir: Path | None = None, record: int = 0
    ) -> dict[str, EvalMetrics]:
        """Metrics per env id; records the first ``record`` episodes into ``record_dir``."""
        return {
            env_id: self._run(envs, env_id, policy, device, record_dir, record)
            for env_id, envs in self.envs.items()
        }

    def _run(self, envs, env_id, policy, device, record_dir, record) -> EvalMetrics:
        max_steps = MAX_EPISODE_STEPS
        successes, lengths, scores, velocity_sum = 0, 0, 0.0, 0.0
        for episode in range(self.episodes):
            env = envs[episode % len(envs)]
            obs, _ = env.reset(seed=self.seed + episode)
            rec = None
            if episode < record and record_dir is not None:
                name = f"{env_id}_ep{episode:03d}"
                rec = SubEnvRecorder(env, record_dir / f"{name}.rrd", name)
            for length in range(1, max_steps + 1):  # noqa: B007 (length is used below)
                action = policy(obs.to(device)).cpu()
                obs, reward, terminated, truncated, info = env.step(action)
                velocity_sum += float(obs[0, -2])
                if rec is not None:
                    rec.log(obs, action, reward, terminated, truncated, info)
                if terminated[0] or truncated[0]:
                    break
            if rec is not None:
                rec.close()
            lengths += length
            success = bool(info["success"][0])
            successes += success
            scores += 1.0 - 2.0 * length / max_steps if success else -1.0
        return EvalMetrics(
            sr=successes / self.episodes,
            av=velocity_sum / lengths,
            ael=lengths / self.episodes,
            ans=scores / self.episodes,
        )

    def close(self) -> None:
        for envs in self.envs.values():
            for env in envs:
                env.close()


def evaluate_checkpoint(cfg: EvalConfig, out_dir: Path) -> dict[str, Any]:
    """Evaluate ``cfg.checkpoint`` with the strict protocol on ``cfg.env_id`` (by default
    the run's training env id); writes ``metrics.json`` (and recordings under
    ``recordings/``) into ``out_dir`` and returns its contents: the checkpoint, env id,
    episodes, task seed and layouts, and the metrics (sr, av, ael, ans)."""
    cfg = check_eval(cfg)
    out_dir = writable_dir(Path(out_dir))
    device = torch.device(cfg.device)
    agent, train_cfg = load_policy(Path(cfg.checkpoint), device)
    env_id = eval_env_id(cfg, train_cfg)
    env_kwargs = train_cfg.env_kwargs()
    if cfg.layout_seed is not None:
        env_kwargs["layout_seed"] = cfg.layout_seed
    seed = cfg.seed
    if seed is None:  # the run's own, checked for its episodes; an explicit one by check_eval
        seed = train_cfg.eval_seed
        check_seed("seed", seed, MAX_SEED + 1 - cfg.episodes)
    layouts = cfg.eval_layouts or min(train_cfg.eval_layouts, cfg.episodes)
    evaluator = Evaluator([env_id], cfg.episodes, seed, layouts, **env_kwargs)
    try:
        metrics = evaluator.evaluate(
            lambda o: agent.act(o, deterministic=True),
            device,
            out_dir / "recordings",
            cfg.record,
        )[env_id]
    finally:
        evaluator.close()
    result = dict(
        checkpoint=str(cfg.checkpoint),
        env_id=env_id,
        episodes=cfg.episodes,
        seed=seed,
        eval_layouts=layouts,
        **metrics.as_dict(),
    )
    atomic_write(out_dir / "metrics.json", lambda p: p.write_text(json.dumps(result, indent=2)))
    log.info("%s on %s: %s", cfg.checkpoint, env_id, metrics)
    return result
