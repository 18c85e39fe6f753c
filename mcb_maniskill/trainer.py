"""SAC training with the multi-collision reset budget (paper, Algorithm 1), batched over envs.

Each epoch collects ``steps_per_epoch`` steps from every env, feeds the step events to
the :class:`TransitionBuilder` (terminal flags, bridge and pose-filter masks), inserts
the kept transitions (with the true final observation) into the device replay buffer,
then runs ``updates_per_epoch`` SAC updates.

Every ``eval_every`` env steps is a checkpoint boundary: all episodes are truncated
(bootstrapped, never terminal), the policy is evaluated with the strict protocol, the
run directory is updated, a checkpoint is written atomically, and the envs are reseeded
from ``(seed, step)``. Because the next epoch starts from that seeded state, a run
resumed from the checkpoint continues exactly like an uninterrupted one.
"""

from __future__ import annotations

import contextlib
import csv
import json
import logging
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf
from torch.utils.tensorboard import SummaryWriter
from tqdm import tqdm

from .checkpoint import CHECKPOINT, atomic_write, make_agent, read_checkpoint, stored_config
from .config import (
    LENGTH_AND_LOGGING_FIELDS,
    RESET_SEED_STRIDE,
    TrainConfig,
    flat_fields,
    resolve,
)
from .episode_recording import SubEnvRecorder
from .errors import UserError
from .evaluation import Evaluator
from .replay import ReplayBuffer
from .transitions import TransitionBuilder
from .vec_env import make_vec_env

log = logging.getLogger(__name__)

EVAL_COLUMNS = ["step", "env_id", "sr", "av", "ael", "ans"]


def write_eval_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=EVAL_COLUMNS)
            writer.writeheader()
            writer.writerows(rows)

    atomic_write(path, write)


def train(cfg: TrainConfig, run_dir: Path) -> list[dict[str, Any]]:
    """Train one run into ``run_dir``; returns the rows of ``eval.csv``."""
    cfg = resolve(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    state = _resume_state(cfg, run_dir / CHECKPOINT)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.structured(cfg)))
    torch.set_num_threads(cfg.torch_threads)
    torch.manual_seed(cfg.seed)
    device = torch.device(cfg.device)

    with contextlib.ExitStack() as cleanup:  # closes whatever was built, also on errors
        envs = make_vec_env(
            cfg.env_id,
            cfg.num_envs,
            cfg.sim_backend,
            collision_budget=cfg.collision_budget,
            **cfg.env_kwargs(),
        )
        cleanup.callback(envs.close)
        n = envs.num_envs
        agent = make_agent(envs.obs_dim, cfg, device)
        buffer = ReplayBuffer(cfg.buffer_size, envs.obs_dim, 2, device)
        builder = TransitionBuilder(n, device, cfg.pf_tau_deg)
        rng = torch.Generator(device=device)
        rng.manual_seed(cfg.seed)
        evaluator = Evaluator(
            cfg.eval_env_ids, cfg.eval_episodes, cfg.eval_seed, cfg.eval_layouts, **cfg.env_kwargs()
        )
        cleanup.callback(evaluator.close)
        step, eval_rows = 0, []
        if state is not None:
            agent.load_state_dict(state["agent"])
            buffer.load_state_dict(state["buffer"])
            builder.load_state_dict(state["builder"])
            rng.set_state(state["rng"])
            torch.set_rng_state(state["torch_rng"])
            if state["cuda_rng"] is not None:
                torch.cuda.set_rng_state_all(state["cuda_rng"])
            step, eval_rows = state["step"], state["eval_rows"]
            log.info("resumed %s at step %d", run_dir, step)

        writer = SummaryWriter(str(run_dir / "tb"), purge_step=step if cfg.resume else None)
        cleanup.callback(writer.close)
        episode_return = torch.zeros(n, device=device)
        episode_collisions = torch.zeros(n, device=device)
        finished = torch.zeros(3, device=device)  # episodes, return sum, collision sum
        obs = envs.reset(seed=cfg.seed * RESET_SEED_STRIDE + step).to(device)
        recorder = _TrainingRecorder(envs, run_dir, cfg.record_train_episodes, step)
        bar = tqdm(total=cfg.total_steps, initial=step, unit="step", disable=None, desc=cfg.method)
        cleanup.callback(bar.close)
        postfix: dict[str, str] = {}  # progress-bar fields: last SR, collisions per episode
        while step < cfg.total_steps:
            for _ in range(cfg.steps_per_epoch):
                if step < cfg.learning_starts:
                    action = torch.rand(n, 2, generator=rng, device=device) * 2 - 1
                else:
                    action = agent.act(obs)
                res = envs.step(action)
                step += n
                boundary = step % cfg.eval_every == 0
                done = (res.done | boundary).to(device)
                info = {k: v.to(device) for k, v in res.info.items()}
                terminal, store = builder.step(
                    info["success"], info["collision"], info["heading"], done
                )
                reward = res.reward.to(device)
                buffer.add(obs, action, reward, res.final_obs.to(device), terminal, store)
                recorder.log(step, res, action, boundary)
                episode_return += reward
                episode_collisions += info["collision"].float()
                finished += torch.stack(
                    [done.sum(), (episode_return * done).sum(), (episode_collisions * done).sum()]
                )
                episode_return *= ~done
                episode_collisions *= ~done
                obs = res.obs.to(device)
            losses = {}
            if step >= cfg.learning_starts:
                for _ in range(cfg.updates_per_epoch):
                    losses = agent.update(buffer.sample(cfg.sac.batch_size, rng))
            bar.update(n * cfg.steps_per_epoch)
            if step % cfg.log_every < n * cfg.steps_per_epoch:
                _log_training(writer, step, losses, finished, bar, postfix)
            if step % cfg.eval_every == 0:
                eval_rows += _evaluate(
                    cfg, evaluator, agent, device, step, run_dir, writer, bar, postfix
                )
                _write_outputs(
                    cfg, run_dir, step, envs.obs_dim, n, agent, buffer, builder, rng, eval_rows
                )
                obs = envs.reset(seed=cfg.seed * RESET_SEED_STRIDE + step).to(device)
                recorder = _TrainingRecorder(envs, run_dir, cfg.record_train_episodes, step)
    return eval_rows


RESUME_KEYS = frozenset(
    "step obs_dim config agent buffer builder rng torch_rng cuda_rng eval_rows".split()
)
"""The entries of a resumable ``checkpoint.pt`` (a policy snapshot in ``checkpoints/`` has
only the first four)."""


def _resume_state(cfg: TrainConfig, ckpt_path: Path) -> dict[str, Any] | None:
    """The checkpoint to continue from with ``resume=true``, once it is known to be this
    run's (fields outside :data:`LENGTH_AND_LOGGING_FIELDS` equal); None for a new run."""
    if not cfg.resume:
        if ckpt_path.is_file():
            raise FileExistsError(
                f"{ckpt_path.parent} already holds a run; pass resume=true to continue it, or "
                "choose another directory with hydra.run.dir=..."
            )
        return None
    if not ckpt_path.is_file():
        raise FileNotFoundError(f"resume=true but no checkpoint at {ckpt_path}")
    state = read_checkpoint(ckpt_path)
    missing = sorted(RESUME_KEYS - set(state)) if isinstance(state, dict) else ["everything"]
    if missing:
        raise UserError(
            f"{ckpt_path} is no resumable training state (a policy snapshot or another file; "
            f"it lacks {', '.join(missing)})"
        )
    if cfg.total_steps < state["step"]:
        raise UserError(
            f"total_steps={cfg.total_steps} is below the step of checkpoint {ckpt_path} "
            f"({state['step']}): a resumed run can only be extended"
        )
    stored, current = (flat_fields(c) for c in (stored_config(state), cfg))
    changed = [
        f"{key}: {stored.get(key)!r} -> {value!r}"
        for key, value in current.items()
        if key not in LENGTH_AND_LOGGING_FIELDS and stored.get(key) != value
    ]
    if changed:
        raise UserError(
            f"checkpoint {ckpt_path} is a run with other settings ({'; '.join(changed)}); a "
            f"resumed run may change only {sorted(LENGTH_AND_LOGGING_FIELDS)}: start a new run in "
            "another directory with hydra.run.dir=..."
        )
    return state


class _TrainingRecorder:
    """Records the first ``episodes`` training episodes of env 0 after a checkpoint boundary
    (these show the multi-collision episodes a budget K > 1 allows)."""

    def __init__(self, envs, run_dir: Path, episodes: int, step: int):
        self.env = envs.recordable_env() if episodes else None
        self.dir = run_dir / "recordings" / "train"
        self.left = episodes
        self.current = self._start(step)

    def _start(self, step: int) -> SubEnvRecorder | None:
        if not self.left:
            return None
        self.left -= 1
        return SubEnvRecorder(self.env, self.dir / f"step{step:07d}.rrd", f"train/step{step:07d}")

    def log(self, step: int, res, action: torch.Tensor, boundary: bool) -> None:
        if self.current is None:
            return
        self.current.log(res.final_obs, action, res.reward, res.terminated, res.truncated, res.info)
        if res.done[0] or boundary:
            self.current.close()
            self.current = None if boundary else self._start(step)


def _log_training(writer, step, losses, finished, bar, postfix) -> None:
    for key, value in losses.items():
        writer.add_scalar(f"train/{key}", float(value), step)
    episodes, return_sum, collision_sum = finished.tolist()
    if episodes:
        writer.add_scalar("episode/return", return_sum / episodes, step)
        writer.add_scalar("episode/collisions", collision_sum / episodes, step)
        postfix["collisions/ep"] = f"{collision_sum / episodes:.2f}"
        bar.set_postfix(postfix, refresh=False)
    finished.zero_()


def _evaluate(
    cfg, evaluator, agent, device, step, run_dir, writer, bar, postfix
) -> list[dict[str, Any]]:
    record_dir = run_dir / "recordings" / f"step{step:07d}" if cfg.record_eval_episodes else None
    results = evaluator.evaluate(
        lambda o: agent.act(o, deterministic=True), device, record_dir, cfg.record_eval_episodes
    )
    rows = []
    for env_id, metrics in results.items():
        rows.append({"step": step, "env_id": env_id, **metrics.as_dict()})
        for key, value in metrics.as_dict().items():
            writer.add_scalar(f"eval/{env_id}/{key}", value, step)
    train_metrics = results.get(cfg.env_id, next(iter(results.values())))
    postfix["sr"] = train_metrics.formatted()["sr"]
    bar.set_postfix(postfix, refresh=False)
    log.info("step %d: %s", step, "; ".join(f"{k} {v}" for k, v in results.items()))
    return rows


def _write_outputs(cfg, run_dir, step, obs_dim, n, agent, buffer, builder, rng, eval_rows):
    write_eval_csv(run_dir / "eval.csv", eval_rows)
    stats = builder.stats.to_dict()
    atomic_write(run_dir / "replay_stats.json", lambda p: p.write_text(json.dumps(stats, indent=2)))
    config = OmegaConf.to_container(OmegaConf.structured(cfg))
    policy = {"step": step, "obs_dim": obs_dim, "config": config, "agent": agent.state_dict()}
    snapshots = run_dir / "checkpoints"
    snapshots.mkdir(exist_ok=True)
    atomic_write(snapshots / f"policy_step{step:07d}.pt", lambda p: torch.save(policy, p))
    state = dict(
        policy,
        num_envs=n,
        buffer=buffer.state_dict(),
        builder=builder.state_dict(),
        rng=rng.get_state(),
        torch_rng=torch.get_rng_state(),
        cuda_rng=torch.cuda.get_rng_state_all() if torch.cuda.is_available() else None,
        eval_rows=eval_rows,
    )
    atomic_write(run_dir / CHECKPOINT, lambda p: torch.save(state, p))
