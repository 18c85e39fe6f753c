"""One batched torch interface over both simulation backends.

- ``physx_cuda``: one ManiSkill env with many sub-scenes behind ``ManiSkillVectorEnv``
  (auto partial reset on the GPU).
- ``physx_cpu``: ManiSkill allows one env per CPU process, so ``num_envs`` envs run in
  worker processes (one env runs in-process, without IPC). Each worker gets its own
  layout (``layout_offset = i``) and auto-resets its env when it is done.

Either way :meth:`VecEnv.step` returns the step's own info (never the info of the
reset that followed it) and the true final observation of each env, so timeouts can
bootstrap from the real next state.
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import warnings

import gymnasium as gym
import numpy as np
import torch

from .errors import UserError

INFO_KEYS = (
    "success",
    "collision",
    "collision_count",
    "local_termination",
    "budget_exhausted",
    "heading",
    "pose",
)
"""Per-step info keys that :class:`StepResult` carries (the env contract of docs/architecture.md,
with the planar pose ``[N, 3]`` after the step, for recordings)."""

GPU_SIM_BACKENDS = ("physx_cuda", "gpu", "cuda")
"""``sim_backend`` names of ManiSkill's GPU simulation."""


@dataclasses.dataclass
class StepResult:
    """One batched step: ``obs`` is the observation to act on next (reset where done);
    ``final_obs`` the true observation after the step for every env."""

    obs: torch.Tensor
    reward: torch.Tensor
    terminated: torch.Tensor
    truncated: torch.Tensor
    info: dict[str, torch.Tensor]
    final_obs: torch.Tensor

    @property
    def done(self) -> torch.Tensor:
        return self.terminated | self.truncated


def check_env_id(env_id: str) -> None:
    """Raise a clear error for an env id that the task package does not register."""
    import tasks  # noqa: F401  (registers the env ids)

    if env_id not in gym.registry:
        known = sorted(k for k in gym.registry if k.startswith("MCBNav"))
        raise ValueError(f"unknown env id {env_id!r}; known: {known}")


def make_single_env(
    env_id: str, sim_backend: str = "physx_cpu", num_envs: int = 1, **env_kwargs
) -> gym.Env:
    """``gym.make`` of a navigation task with state observations and no rendering."""
    check_env_id(env_id)
    with warnings.catch_warnings():
        # The versions of a task id are separate tasks (MCBNavHard-v3 is not an upgrade of
        # MCBNavHard-v0), so gymnasium's "out of date, consider upgrading" is wrong here.
        warnings.filterwarnings("ignore", message=".*is out of date", category=DeprecationWarning)
        return gym.make(
            env_id,
            num_envs=num_envs,
            obs_mode="state",
            sim_backend=sim_backend,
            render_backend="none",
            **env_kwargs,
        )


class VecEnv:
    """Batched navigation envs: ``reset(seed) -> obs [N, D]``, ``step(a) -> StepResult``."""

    num_envs: int
    device: torch.device
    obs_dim: int
    act_dim: int = 2

    def reset(self, seed: int | None = None) -> torch.Tensor:
        raise NotImplementedError

    def step(self, action: torch.Tensor) -> StepResult:
        raise NotImplementedError

    def close(self) -> None:
        """Release the simulator and workers."""

    def recordable_env(self) -> gym.Env:
        """The in-process env whose sub-env 0 recordings read (layout, goal)."""
        raise UserError(
            f"{type(self).__name__} with {self.num_envs} worker processes cannot record "
            "training episodes; use num_envs=1 on the CPU or the GPU backend"
        )


class GpuVecEnv(VecEnv):
    """Many envs in one GPU simulation, partially auto-reset by ManiSkill's wrapper."""

    def __init__(self, env_id: str, num_envs: int, sim_backend: str, **env_kwargs):
        from mani_skill.vector.wrappers.gymnasium import ManiSkillVectorEnv

        self._env = ManiSkillVectorEnv(
            make_single_env(env_id, sim_backend, num_envs, **env_kwargs), auto_reset=True
        )
        self.num_envs = num_envs
        self.device = self._env.device
        self.obs_dim = int(self._env.single_observation_space.shape[0])

    def reset(self, seed: int | None = None) -> torch.Tensor:
        return self._env.reset(seed=seed)[0]

    def recordable_env(self) -> gym.Env:
        return self._env

    def step(self, action: torch.Tensor) -> StepResult:
        obs, reward, terminated, truncated, info = self._env.step(action)
        final_obs = info.get("final_observation", obs)
        step_info = info.get("final_info", info)
        return StepResult(
            obs, reward, terminated, truncated, {k: step_info[k] for k in INFO_KEYS}, final_obs
        )

    def close(self) -> None:
        self._env.close()


_ARRAY_FIELDS = tuple(f.name for f in dataclasses.fields(StepResult) if f.name != "info")
"""The :class:`StepResult` fields other than ``info``."""


class _AutoResetEnv:
    """A single CPU env that resets itself when done; batched tensors of one env."""

    def __init__(self, env_id: str, sim_backend: str, env_kwargs: dict):
        self.env = make_single_env(env_id, sim_backend, 1, **env_kwargs)

    def reset(self, seed: int | None) -> torch.Tensor:
        """A seeded reset also seeds torch's RNG in this process, which the env's later
        unseeded (auto) resets draw from, so they repeat in and out of worker processes."""
        if seed is not None:
            torch.manual_seed(seed)
        return self.env.reset(seed=seed)[0]

    def step(self, action: torch.Tensor) -> StepResult:
        """Step with ``action`` [1, 2]. The info tensors are the step's own: the task
        replaces its event tensors rather than writing them in place, so the reset that
        follows a done step leaves them alone."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        done = bool(terminated[0] or truncated[0])
        next_obs = self.env.reset()[0] if done else obs
        return StepResult(
            next_obs, reward.float(), terminated, truncated, {k: info[k] for k in INFO_KEYS}, obs
        )


class _NumpyAutoResetEnv(_AutoResetEnv):
    """:class:`_AutoResetEnv` speaking numpy, for the pipe of a worker process."""

    def reset(self, seed: int | None) -> np.ndarray:
        return super().reset(seed).numpy()

    def step(self, action: np.ndarray) -> dict:
        """The :class:`StepResult` fields as numpy arrays, ``info`` a dict of them."""
        result = super().step(torch.from_numpy(action))
        fields = {f: getattr(result, f).numpy() for f in _ARRAY_FIELDS}
        return dict(fields, info={k: v.numpy() for k, v in result.info.items()})


def _worker(conn, env_id: str, sim_backend: str, env_kwargs: dict) -> None:
    torch.set_num_threads(1)
    try:
        env = _NumpyAutoResetEnv(env_id, sim_backend, env_kwargs)
        conn.send(("ok", None))
    except Exception as err:  # report construction errors to the parent
        conn.send(("error", err))
        return
    while True:
        cmd, arg = conn.recv()
        if cmd == "close":
            env.env.close()
            return
        try:
            conn.send(("ok", getattr(env, cmd)(arg)))
        except Exception as err:
            conn.send(("error", err))


class CpuVecEnv(VecEnv):
    """``num_envs`` single CPU envs, in worker processes when there is more than one."""

    close_timeout_s = 10.0
    """How long :meth:`close` waits for a worker to exit before it terminates it."""

    def __init__(self, env_id: str, num_envs: int, sim_backend: str, **env_kwargs):
        self.num_envs = num_envs
        self.device = torch.device("cpu")
        base_offset = env_kwargs.pop("layout_offset", 0)
        kwargs = [dict(env_kwargs, layout_offset=base_offset + i) for i in range(num_envs)]
        self._local: _AutoResetEnv | None = None
        self._conns = []
        self._procs = []
        if num_envs == 1:
            self._local = _AutoResetEnv(env_id, sim_backend, kwargs[0])
        else:
            ctx = mp.get_context("spawn")
            for kw in kwargs:
                parent, child = ctx.Pipe()
                proc = ctx.Process(
                    target=_worker, args=(child, env_id, sim_backend, kw), daemon=True
                )
                proc.start()
                self._conns.append(parent)
                self._procs.append(proc)
            try:
                for conn in self._conns:
                    self._unpack(conn.recv())
            except Exception:
                self.close()
                raise
        self.obs_dim = int(self.reset(seed=None).shape[1])

    def recordable_env(self) -> gym.Env:
        if self._local is None:
            return super().recordable_env()
        return self._local.env

    @staticmethod
    def _unpack(reply: tuple):
        status, payload = reply
        if status == "error":
            raise payload
        return payload

    def _call(self, cmd: str, args: list) -> list:
        """Send one command to every worker and collect every reply (all of them, so that
        the pipes stay in step), then raise the first worker error, if any."""
        for conn, arg in zip(self._conns, args, strict=True):
            conn.send((cmd, arg))
        replies = [conn.recv() for conn in self._conns]
        return [self._unpack(reply) for reply in replies]

    def reset(self, seed: int | None = None) -> torch.Tensor:
        if self._local is not None:
            return self._local.reset(seed)
        seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        return torch.from_numpy(np.concatenate(self._call("reset", seeds)))

    def step(self, action: torch.Tensor) -> StepResult:
        if action.shape != (self.num_envs, self.act_dim):
            raise ValueError(
                f"expected actions of shape ({self.num_envs}, {self.act_dim}), "
                f"got {tuple(action.shape)}"
            )
        action = action.detach().cpu()
        if self._local is not None:
            return self._local.step(action)
        results = self._call("step", list(action.numpy()[:, None]))

        def cat(arrays: list[np.ndarray]) -> torch.Tensor:
            return torch.from_numpy(np.concatenate(arrays))

        fields = {f: cat([r[f] for r in results]) for f in _ARRAY_FIELDS}
        info = {k: cat([r["info"][k] for r in results]) for k in INFO_KEYS}
        return StepResult(**fields, info=info)

    def close(self) -> None:
        if self._local is not None:
            self._local.env.close()
        for conn, proc in zip(self._conns, self._procs, strict=True):
            if proc.is_alive():
                conn.send(("close", None))
        for proc in self._procs:
            proc.join(timeout=self.close_timeout_s)
            if proc.is_alive():  # slow to exit, e.g. on a loaded machine: no worker outlives close
                proc.terminate()
                proc.join()


def make_vec_env(
    env_id: str, num_envs: int = 1, sim_backend: str = "physx_cpu", **env_kwargs
) -> VecEnv:
    """Batched envs for ``sim_backend`` (``physx_cpu`` or ``physx_cuda``); ``env_kwargs``
    go to the task (``collision_budget``, ``layout_seed``, ...)."""
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    check_env_id(env_id)
    if sim_backend in GPU_SIM_BACKENDS:
        return GpuVecEnv(env_id, num_envs, "physx_cuda", **env_kwargs)
    if sim_backend in ("physx_cpu", "cpu"):
        return CpuVecEnv(env_id, num_envs, "physx_cpu", **env_kwargs)
    raise UserError(f"unknown sim_backend {sim_backend!r}; use 'physx_cpu' or 'physx_cuda'")
