"""Benchmark SAC: gradient updates/s against Stable-Baselines3, and whole-loop training throughput.

    python scripts/bench_sac.py                 # updates/s, ours vs SB3, then a short train()
    python scripts/bench_sac.py --skip-loop     # updates only

Both agents use the paper's network (4 x 100 ReLU, twin critics), batch 256, the same device
and thread count, and sample from a pre-filled replay buffer of random transitions; each
timing includes sampling the batch. The two sides alternate in every repeat, so both see the
same load on a shared machine; the ratio is computed per repeat. Needs the ``bench`` extra
(``pip install -e '.[bench]'``) for SB3.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from mcb_maniskill.config import check_device
from mcb_maniskill.replay import ReplayBuffer
from mcb_maniskill.sac import SAC, SACConfig

OBS_DIM, ACT_DIM, LIDAR_DIM, MAX_RANGE = 40, 2, 36, 4.0
"""The MCBNav-v0 default sizes: 36 beams + goal distance, bearing, v, w; 2 actions."""


def random_transitions(n: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    obs = rng.uniform(0.0, MAX_RANGE, (n + 1, OBS_DIM)).astype(np.float32)
    return dict(
        obs=obs[:-1],
        next_obs=obs[1:],
        action=rng.uniform(-1.0, 1.0, (n, ACT_DIM)).astype(np.float32),
        reward=rng.normal(size=n).astype(np.float32),
        terminal=(rng.uniform(size=n) < 0.05).astype(np.float32),
    )


class Ours:
    """Our SAC and device replay buffer; one step = sample + ``SAC.update``."""

    def __init__(self, data: dict[str, np.ndarray], batch_size: int, device: str):
        cfg = SACConfig(batch_size=batch_size)
        self.agent = SAC(OBS_DIM, ACT_DIM, LIDAR_DIM, MAX_RANGE, cfg, device)
        n = len(data["reward"])
        self.buffer = ReplayBuffer(n, OBS_DIM, ACT_DIM, device)
        t = {k: torch.from_numpy(v) for k, v in data.items()}
        mask = torch.ones(n, dtype=torch.bool)
        self.buffer.add(t["obs"], t["action"], t["reward"], t["next_obs"], t["terminal"], mask)
        self.rng = torch.Generator(device=device).manual_seed(0)
        self.batch_size = batch_size

    def run(self, updates: int) -> None:
        for _ in range(updates):
            self.agent.update(self.buffer.sample(self.batch_size, self.rng))


class _DummyEnv(gym.Env):
    """A gymnasium env with MCBNav-v0's observation and action sizes (never stepped)."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (OBS_DIM,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (ACT_DIM,), np.float32)

    def reset(self, *, seed=None, options=None):
        return np.zeros(OBS_DIM, np.float32), {}

    def step(self, action):
        return np.zeros(OBS_DIM, np.float32), 0.0, False, False, {}


class StableBaselines3:
    """SB3's SAC with the same sizes; one step of ``train(gradient_steps, batch_size)``."""

    def __init__(self, data: dict[str, np.ndarray], batch_size: int, device: str):
        from stable_baselines3 import SAC as SB3SAC
        from stable_baselines3.common.logger import configure

        n = len(data["reward"])
        self.model = SB3SAC(
            "MlpPolicy",
            _DummyEnv(),
            buffer_size=n,
            batch_size=batch_size,
            policy_kwargs=dict(net_arch=[100] * 4),
            device=device,
            seed=0,
        )
        self.model.set_logger(configure(folder=None, format_strings=[]))
        rb = self.model.replay_buffer
        rb.observations[:, 0] = data["obs"]
        rb.next_observations[:, 0] = data["next_obs"]
        rb.actions[:, 0] = data["action"]
        rb.rewards[:, 0] = data["reward"]
        rb.dones[:, 0] = data["terminal"]
        rb.full = True
        self.batch_size = batch_size

    def run(self, updates: int) -> None:
        self.model.train(gradient_steps=updates, batch_size=self.batch_size)


def bench_updates(args) -> None:
    data = random_transitions(args.buffer, seed=0)
    sides = {"ours": Ours(data, args.batch_size, args.device)}
    if not args.skip_sb3:
        sides["sb3"] = StableBaselines3(data, args.batch_size, args.device)
    for side in sides.values():
        side.run(args.warmup)
    rates: dict[str, list[float]] = {name: [] for name in sides}
    for _ in range(args.repeats):
        for name, side in sides.items():
            start = time.perf_counter()
            side.run(args.updates)
            rates[name].append(args.updates / (time.perf_counter() - start))
    print(
        f"SAC updates/s (net 4x100, batch {args.batch_size}, device {args.device}, "
        f"{torch.get_num_threads()} threads, {args.repeats} x {args.updates} updates, sampling "
        "included):"
    )
    for name, values in rates.items():
        print(f"  {name:5s} median {statistics.median(values):8.1f}   all {_fmt(values)}")
    if "sb3" in rates:
        ratios = [a / b for a, b in zip(rates["ours"], rates["sb3"], strict=True)]
        print(f"  ours / sb3: median {statistics.median(ratios):.2f}x   all {_fmt(ratios, 2)}")


def bench_loop(args) -> None:
    """A short ``train()`` run; times the loop between the first env step and the final
    evaluation (there is only one, at the end) and the share of updates and env steps."""
    from mcb_maniskill import trainer
    from mcb_maniskill.config import TrainConfig
    from mcb_maniskill.evaluation import Evaluator

    clock: dict[str, float] = {"update": 0.0, "step": 0.0, "steps": 0, "updates": 0}

    def timed(cls, name, key):
        original = getattr(cls, name)

        def wrapper(self, *a, **kw):
            start = time.perf_counter()
            clock.setdefault("first_" + key, start)
            try:
                return original(self, *a, **kw)
            finally:
                clock[key] += time.perf_counter() - start
                clock[key + "s"] += 1

        setattr(cls, name, wrapper)

    def mark_eval(self, *a, **kw):
        clock.setdefault("eval_start", time.perf_counter())
        return original_eval(self, *a, **kw)

    original_eval = Evaluator.evaluate
    Evaluator.evaluate = mark_eval
    timed(SAC, "update", "update")
    for cls in _vec_env_classes():
        timed(cls, "step", "step")
    cfg = TrainConfig(
        total_steps=args.loop_steps,
        eval_every=args.loop_steps,
        eval_episodes=1,
        eval_env_ids=["MCBNav-v0"],
        learning_starts=args.learning_starts,
        torch_threads=args.threads,
        device=args.device,
    )
    with tempfile.TemporaryDirectory() as run_dir:
        trainer.train(cfg, Path(run_dir))
    loop = clock["eval_start"] - clock["first_step"]
    rest = loop - clock["update"] - clock["step"]
    print(
        f"Whole loop (train() on the CPU default: 1 env, {args.loop_steps} steps, "
        f"learning_starts {args.learning_starts}, 1 update per step after it; timed from the "
        "first env step to the final evaluation):"
    )
    print(f"  env steps/s {clock['steps'] / loop:8.1f}   updates/s {clock['updates'] / loop:8.1f}")
    print(
        f"  time: env step {clock['step']:.1f} s ({clock['steps'] / clock['step']:.0f}/s), "
        f"SAC update {clock['update']:.1f} s ({clock['updates'] / clock['update']:.0f}/s), "
        f"the rest (act, transitions, replay, logging) {rest:.1f} s, of {loop:.1f} s"
    )


def _vec_env_classes():
    from mcb_maniskill.vec_env import CpuVecEnv, GpuVecEnv

    return [CpuVecEnv, GpuVecEnv]


def _fmt(values: list[float], digits: int = 1) -> str:
    return " ".join(f"{v:.{digits}f}" for v in values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=1, help="torch.set_num_threads")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--buffer", type=int, default=50_000, help="pre-filled transitions")
    parser.add_argument("--updates", type=int, default=100, help="updates per timed repeat")
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--warmup", type=int, default=50)
    parser.add_argument("--skip-sb3", action="store_true")
    parser.add_argument("--skip-loop", action="store_true")
    parser.add_argument("--loop-steps", type=int, default=3_000)
    parser.add_argument("--learning-starts", type=int, default=1_000)
    args = parser.parse_args()
    try:
        check_device(args.device)
    except ValueError as err:
        parser.error(str(err))
    if not args.skip_loop and args.learning_starts >= args.loop_steps:
        parser.error("--learning-starts must be below --loop-steps (the loop times SAC updates)")
    torch.set_num_threads(args.threads)
    bench_updates(args)
    if not args.skip_loop:
        bench_loop(args)


if __name__ == "__main__":
    main()
