"""Self-check of the GPU path on one NVIDIA GPU (about 5 minutes, at most 8):
`python scripts/gpu_check.py`.

Asserts and prints, on ``physx_cuda`` with 64 envs of ``MCBNav-v0``:

1. the build time per env (layouts, spawn tables, actors, GPU initialisation, first reset);
2. the footprint gap right after the build, before the script's first ``reset()`` (above 0
   for every env);
3. the observation's shape, device and finiteness, and LiDAR ranges within range;
4. the footprint gap after a reset (above 0.05 m for every env);
5. the drive response: action [1, 0] gives about 0.5 m/s, [-1, 1] about 0 m/s and 1.57 rad/s;
6. over 150 random steps with K = 2 (partial resets of done envs): collisions occur and at
   least 90 % of them are flagged by the contact force; no collision on the first step after
   a reset; ``collision_count`` is 0 in the reset info; then over 60 random steps through
   the trainer's ``make_vec_env``: ``final_obs`` differs from ``obs`` for done envs;
7. over 100 random steps with ``contact_model="stall"`` and K = 2: collisions occur; on each
   collision step the base's pose (``info["pose"]`` and the simulator's) is its pre-step
   pose within 1e-4 m and 1e-4 rad, the measured velocity in the observation is 0 (within
   1e-6), and no step ends with the footprint more than 5 mm inside an obstacle;
8. on 8 envs of ``MCBNavHard-v3`` (its layouts take about a second each to draw, on the
   host), after a reset and after a partial reset of every other env: every start's
   footprint gap lies within ``[SPAWN_MARGIN, START_GAP_MAX]`` (1 cm tolerance), and the
   envs not reset keep their poses; the build time per env is printed;
9. the peak GPU memory;

then trains 64 envs for 16,384 steps, resumes the run to 24,576 steps and evaluates its
checkpoint with ``eval.py`` on ``device=cuda`` and on ``device=cpu``; the four runs' time
limits (``TIMEOUTS``) sum to 6.5 minutes, which leaves 1.5 for the env checks. The run
directories go to ``--out`` (default: a new temporary directory). Exits non-zero on the
first failed check, or at once without CUDA.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

ENV_ID = "MCBNav-v0"
TIGHT_ENV_ID = "MCBNavHard-v3"
TIGHT_ENVS = 8
NUM_ENVS = 64
ROOT = Path(__file__).resolve().parent.parent
TRAIN = ["protocol=gpu", f"num_envs={NUM_ENVS}", "eval_every=8192", "eval_episodes=10"]
TIMEOUTS = {"train": 150, "resume": 120, "eval": 60}  # seconds; eval runs twice: 390 in all
STALL_STEPS = 100
POSE_TOLERANCE = 1e-4  # m and rad


class CheckFailed(Exception):
    """A check of this script did not hold."""


def check(condition: bool, message: str) -> None:
    if not condition:
        raise CheckFailed(message)


def report(name: str, value: str) -> None:
    print(f"  {name:48s} {value}", flush=True)


def timed_build(env_id: str, num_envs: int, label: str, **env_kwargs):
    """A ``physx_cuda`` env of ``num_envs`` sub-scenes, its build time per env reported."""
    from mcb_maniskill.vec_env import make_single_env

    start = time.perf_counter()
    env = make_single_env(env_id, "physx_cuda", num_envs, **env_kwargs)
    per_env = (time.perf_counter() - start) / num_envs
    report(f"build ({num_envs} envs{label})", f"{per_env:.3f} s per env")
    return env, per_env


def env_checks() -> None:
    from mcb_maniskill import make_vec_env

    env, per_env = timed_build(ENV_ID, NUM_ENVS, ", incl. GPU init and reset", collision_budget=2)
    check(per_env < 1.0, f"build took {per_env:.2f} s per env (limit 1 s)")
    u = env.unwrapped
    gap = u.footprint_gap().min().item()
    report("smallest footprint gap before the first reset", f"{gap:.3f} m")
    check(gap > 0, f"a base is {-gap:.3f} m inside the layout after the build")
    obs, _ = env.reset(seed=0)
    lidar = obs[:, : u.num_beams]
    report("observation", f"{tuple(obs.shape)} on {obs.device}")
    check(obs.shape == (NUM_ENVS, u.num_beams + 4), f"observation shape {tuple(obs.shape)}")
    check(obs.device.type == "cuda", f"observation on {obs.device}, not on the GPU")
    check(bool(torch.isfinite(obs).all()), "observation has NaN or inf")
    check(bool(((lidar >= 0) & (lidar <= u.lidar_range)).all()), "LiDAR outside [0, range]")
    gap = u.footprint_gap().min().item()
    report("smallest footprint gap after reset", f"{gap:.3f} m")
    check(gap > 0.05, f"a base starts {gap:.3f} m from the layout (need > 0.05 m)")

    for action, expect in (([1.0, 0.0], (0.5, 0.0)), ([-1.0, 1.0], (0.0, torch.pi / 2))):
        env.reset(seed=1)
        for _ in range(3):
            obs, *_ = env.step(torch.tensor([action], device=u.device).expand(NUM_ENVS, 2))
        v, w = obs[:, -2].median().item(), obs[:, -1].median().item()
        report(f"drive response to {action}", f"v {v:.3f} m/s, w {w:.3f} rad/s (median)")
        check(abs(v - expect[0]) < 0.05 and abs(w - expect[1]) < 0.05, f"expected {expect}")

    collisions, flagged, fresh = 0, 0, torch.zeros(NUM_ENVS, dtype=torch.bool, device=u.device)
    env.reset(seed=2)
    generator = torch.Generator(device=u.device).manual_seed(0)
    for _ in range(150):
        action = torch.rand(NUM_ENVS, 2, generator=generator, device=u.device) * 2 - 1
        _, _, terminated, truncated, info = env.step(action)
        collision = info["collision"]
        contact = u.agent.contact_force() > u.CONTACT_FORCE_THRESHOLD
        check(not bool((collision & fresh).any()), "a collision on the first step after reset")
        collisions += int(collision.sum())
        flagged += int((collision & contact).sum())
        done = terminated | truncated
        fresh = done.clone()
        if done.any():
            idx = done.nonzero().squeeze(1)
            _, reset_info = env.reset(options=dict(env_idx=idx))
            check(bool((reset_info["collision_count"][idx] == 0).all()), "count kept on reset")
    share = flagged / max(collisions, 1)
    report("collisions in 150 random steps", f"{collisions}, {share:.1%} by the contact force")
    check(collisions > 0, "no collision in 150 random steps")
    check(share >= 0.9, f"only {share:.1%} of the collisions had a contact force")
    env.close()

    vec = make_vec_env(ENV_ID, NUM_ENVS, "physx_cuda", collision_budget=2)
    vec.reset(seed=3)
    done_rows, differ = 0, 0
    for _ in range(60):
        res = vec.step(torch.rand(NUM_ENVS, 2, generator=generator, device=vec.device) * 2 - 1)
        done = res.done
        done_rows += int(done.sum())
        differ += int((res.final_obs[done] != res.obs[done]).any(dim=1).sum())
    report("done envs with final_obs != obs (make_vec_env)", f"{differ} of {done_rows}")
    check(done_rows > 0 and differ == done_rows, "final_obs equals obs for a done env")
    vec.close()


def stall_checks() -> None:
    """``contact_model="stall"``: a collision step leaves the base where it was, at rest."""
    from mcb_maniskill.vec_env import make_single_env
    from tasks.mcb_nav import wrap_angle

    env = make_single_env(ENV_ID, "physx_cuda", NUM_ENVS, collision_budget=2, contact_model="stall")
    u = env.unwrapped
    env.reset(seed=4)
    generator = torch.Generator(device=u.device).manual_seed(1)
    stalls, moved, turned, speed, gap = 0, 0.0, 0.0, 0.0, float("inf")
    for _ in range(STALL_STEPS):
        before = u.agent.pose2d.clone()
        action = torch.rand(NUM_ENVS, 2, generator=generator, device=u.device) * 2 - 1
        obs, _, terminated, truncated, info = env.step(action)
        hit = info["collision"]
        gap = min(gap, u.footprint_gap().min().item())
        if hit.any():
            stalls += int(hit.sum())
            for pose in (info["pose"][hit], u.agent.pose2d[hit]):
                moved = max(moved, (pose[:, :2] - before[hit, :2]).abs().max().item())
                turned = max(turned, wrap_angle(pose[:, 2] - before[hit, 2]).abs().max().item())
            speed = max(speed, obs[hit, -2:].abs().max().item())
        done = terminated | truncated
        if done.any():
            env.reset(options=dict(env_idx=done.nonzero().squeeze(1)))
    env.close()
    report(
        f"stall: collision steps in {STALL_STEPS} random steps",
        f"{stalls}, moved {moved:.1e} m, turned {turned:.1e} rad, |v|, |w| {speed:.1e}",
    )
    report("stall: smallest footprint gap after a step", f"{1000 * gap:.1f} mm")
    check(stalls > 0, f"no collision in {STALL_STEPS} random steps under stall")
    check(moved <= POSE_TOLERANCE, f"a stalled base moved {moved:.2e} m")
    check(turned <= POSE_TOLERANCE, f"a stalled base turned {turned:.2e} rad")
    check(speed <= 1e-6, f"a stalled base reads a velocity of {speed:.2e}")
    check(gap >= -0.005, f"a base ended a step {-1000 * gap:.1f} mm inside an obstacle")


def tight_start_checks() -> None:
    """``MCBNavHard-v3``: every start, after full and partial resets, is near an edge."""
    env, _ = timed_build(TIGHT_ENV_ID, TIGHT_ENVS, f" of {TIGHT_ENV_ID}")
    u = env.unwrapped
    low, high = u.SPAWN_MARGIN - 0.01, u.START_GAP_MAX + 0.01
    env.reset(seed=0)
    first_gap, first_pose = u.footprint_gap(), u.agent.pose2d.clone()
    half = torch.arange(0, TIGHT_ENVS, 2, device=u.device)
    env.reset(options=dict(env_idx=half))
    gap, pose = u.footprint_gap(), u.agent.pose2d
    both = torch.cat([first_gap, gap[half]])
    report(f"{TIGHT_ENV_ID} start gaps", f"{both.min().item():.3f}-{both.max().item():.3f} m")
    check(bool(((both >= low) & (both <= high)).all()), f"a start gap outside [{low}, {high}] m")
    kept = torch.ones(TIGHT_ENVS, dtype=torch.bool, device=u.device)
    kept[half] = False
    check(torch.equal(pose[kept], first_pose[kept]), "a partial reset moved an env not reset")
    env.close()


def report_memory() -> None:
    free, total = torch.cuda.mem_get_info()
    report(
        "peak GPU memory",
        f"{torch.cuda.max_memory_allocated() / 2**20:.0f} MiB by torch, "
        f"{(total - free) / 2**20:.0f} of {total / 2**20:.0f} MiB in use on the device",
    )


def run(args: list[str], timeout: float) -> None:
    start = time.perf_counter()
    result = subprocess.run(
        [sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout
    )
    tail = (result.stdout + result.stderr)[-1500:]
    check(result.returncode == 0, f"{' '.join(args)} exited with {result.returncode}:\n{tail}")
    report(" ".join(args[:1] + args[-2:])[:48], f"ok in {time.perf_counter() - start:.0f} s")


def training_checks(out: Path) -> None:
    run_dir = out / "train"
    train = ["scripts/train.py", *TRAIN, f"hydra.run.dir={run_dir}"]
    run([*train, "total_steps=16384"], timeout=TIMEOUTS["train"])
    run([*train, "total_steps=24576", "resume=true"], timeout=TIMEOUTS["resume"])
    with (run_dir / "eval.csv").open() as f:
        steps = sorted({int(row["step"]) for row in csv.DictReader(f)})
    check(steps == [8192, 16384, 24576], f"eval.csv has the steps {steps}")
    for device in ("cuda", "cpu"):
        eval_dir = out / f"eval_{device}"
        run(
            [
                "scripts/eval.py",
                f"checkpoint={run_dir / 'checkpoint.pt'}",
                "episodes=10",
                f"device={device}",
                f"hydra.run.dir={eval_dir}",
            ],
            timeout=TIMEOUTS["eval"],
        )
        metrics = json.loads((eval_dir / "metrics.json").read_text())
        report(f"eval.py device={device}", f"SR {metrics['sr']:.2f}, AEL {metrics['ael']:.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="run directories (default: a temporary one)")
    args = parser.parse_args()
    if not torch.cuda.is_available():
        sys.exit("gpu_check: no CUDA device is available; this check needs an NVIDIA GPU")
    out = args.out or Path(tempfile.mkdtemp(prefix="mcb_gpu_check_"))
    start = time.perf_counter()
    print(f"gpu_check on {torch.cuda.get_device_name()}, runs in {out}", flush=True)
    try:
        env_checks()
        stall_checks()
        tight_start_checks()
        report_memory()
        training_checks(out)
    except (CheckFailed, subprocess.TimeoutExpired) as err:
        sys.exit(f"gpu_check FAILED: {err}")
    print(f"gpu_check passed in {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
