"""Benchmark the MCBNav env: env vs physics floor, the LiDAR kernel, IR-SIM, a GPU sweep, builds.

    python scripts/bench_env.py                            # CPU: (a) floor, (b) LiDAR, (c) IR-SIM
    python scripts/bench_env.py --sim-backend physx_cuda   # GPU: steps/s over num_envs 64..4096
    python scripts/bench_env.py --build-only --num-envs 64 # (e) layouts + spawn tables, CPU

(a) one CPU env of ``MCBNav-v0`` stepped through ``gym.make`` (random actions, reset when
done; only ``step`` is timed) against the physics floor: the same env's scene and physics
settings stepped with the controller alone (``agent.set_action``, then
``agent.before_simulation_step`` and ``scene.step`` ``sim_steps_per_control`` times), i.e.
no LiDAR, observation, reward, collision or budget logic; and the trainer's path
(``make_vec_env`` with one in-process env, auto-reset). (b) ``tasks.lidar.cast_rays`` on
the CPU for 1, 64 and 1,024 envs x the env's beams against a plain per-ray, per-segment
Python loop.
(c) IR-SIM (``ir-sim``, from the ``bench`` extra) on the same layout: one diff-drive disk
robot, the same beams and range, the layout's convex pieces as polygon obstacles, the same
control period, headless; a collided robot is moved to a free point (not timed).
(d) one process per point, each with a timeout, printing as it goes (the build logs
progress from 64 envs on). (e) the layouts and spawn tables of ``--num-envs`` training envs
as ``MCBNavEnv._load_scene`` computes them, with no simulation, against the spawn tables of
commit ``BASELINE_COMMIT`` (its ``tasks/geometry.py``, read with git) on the first
``--baseline-envs`` of them, checked equal; the last line is ``build_s_per_env=<seconds>``
(layouts plus spawn tables, current code).
Every comparison alternates its sides in each repeat and prints the ratio per repeat.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import logging
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import gymnasium as gym
import numpy as np
import torch

import tasks  # noqa: F401  (registers the env ids)
from agents import TurtleBot2
from tasks.geometry import has_distant_partner
from tasks.lidar import SegmentPlanes, cast_rays
from tasks.mcb_nav import MCBNavEnv
from tasks.scenes import FAMILIES

ENV_ID = "MCBNav-v0"
GPU_SWEEP = (64, 256, 1024, 4096)
BASELINE_COMMIT = "f41d79a"
"""The spawn tables' dense float64 computation, before the windowed one."""


def make_env(**kwargs) -> gym.Env:
    return gym.make(
        ENV_ID, num_envs=1, obs_mode="state", sim_backend="physx_cpu", render_backend="none",
        **kwargs,
    )  # fmt: skip


def random_actions(n: int, num_envs: int = 1, seed: int = 0) -> torch.Tensor:
    return torch.rand(n, num_envs, 2, generator=torch.Generator().manual_seed(seed)) * 2 - 1


def alternate(sides: dict, repeats: int) -> dict[str, list[float]]:
    """Call each side (returns a rate) once per repeat, in turn; rates per side."""
    rates: dict[str, list[float]] = {name: [] for name in sides}
    for _ in range(repeats):
        for name, run in sides.items():
            rates[name].append(run())
    return rates


# ---------------------------------------------------------------- (a) env vs physics floor


def env_side(env: gym.Env, actions: torch.Tensor):
    state = {"i": 0}

    def run() -> float:
        elapsed = 0.0
        for _ in range(len(actions)):
            action = actions[state["i"] % len(actions)]
            state["i"] += 1
            start = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(action)
            elapsed += time.perf_counter() - start
            if terminated.any() or truncated.any():
                env.reset()
        return len(actions) / elapsed

    return run


def floor_side(env: gym.Env, actions: torch.Tensor):
    """Controller + physics substeps of the same env, nothing else."""
    u = env.unwrapped
    substeps = u._sim_steps_per_control

    def run() -> float:
        start = time.perf_counter()
        for action in actions:
            u.agent.set_action(action)
            for _ in range(substeps):
                u.agent.before_simulation_step()
                u.scene.step()
        return len(actions) / (time.perf_counter() - start)

    return run


def vec_side(vec, actions: torch.Tensor):
    def run() -> float:
        start = time.perf_counter()
        for action in actions:
            vec.step(action)
        return len(actions) / (time.perf_counter() - start)

    return run


# ---------------------------------------------------------------- (b) LiDAR kernel


def layout_segments(num_envs: int, distinct: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Padded segments [N, S, 4] and validity [N, S] of ``distinct`` training layouts, tiled."""
    rows = [
        FAMILIES[MCBNavEnv.LAYOUT_FAMILY](
            np.random.default_rng([0, i]), MCBNavEnv.ARENA_HALF_SIZE
        ).segments()
        for i in range(min(num_envs, distinct))
    ]
    longest = max(len(r) for r in rows)
    segments = np.zeros((len(rows), longest, 4), np.float32)
    valid = np.zeros((len(rows), longest), bool)
    for i, r in enumerate(rows):
        segments[i, : len(r)], valid[i, : len(r)] = r, True
    tile = [i % len(rows) for i in range(num_envs)]
    return torch.from_numpy(segments[tile]), torch.from_numpy(valid[tile])


def python_ray(ox, oy, angle, segments, max_range) -> float:
    """Nearest hit of one ray: a plain loop over the segments (the reference)."""
    dx, dy = math.cos(angle), math.sin(angle)
    best = max_range
    for x0, y0, x1, y1 in segments:
        ex, ey = x1 - x0, y1 - y0
        denom = dx * ey - dy * ex
        if abs(denom) <= 1e-9:
            continue
        wx, wy = x0 - ox, y0 - oy
        t = (wx * ey - wy * ex) / denom
        u = (wx * dy - wy * dx) / denom
        if t >= 0 and 0 <= u <= 1 and t < best:
            best = t
    return best


def bench_lidar(args) -> None:
    print(
        f"(b) LiDAR kernel, CPU, {args.beams} beams, {args.lidar_range} m, "
        f"{torch.get_num_threads()} threads"
    )
    for n in (1, 64, 1024):
        lidar_case(n, args)


def lidar_case(n: int, args) -> None:
    """Rays/s of ``cast_rays`` and of :func:`python_ray` for ``n`` envs, alternated."""
    beams, max_range = args.beams, args.lidar_range
    segments, valid = layout_segments(n, args.distinct_layouts)
    planes = SegmentPlanes.from_rows(segments, valid)  # once per layout, as in the env
    g = torch.Generator().manual_seed(n)
    origins = (torch.rand(n, 2, generator=g) * 2 - 1) * MCBNavEnv.ARENA_HALF_SIZE
    angles = torch.rand(n, 1, generator=g) * 2 * math.pi
    angles = angles + torch.arange(beams) * (2 * math.pi / beams)
    rays = n * beams
    subset = min(rays, args.python_rays)
    seg_lists = [segments[i][valid[i]].tolist() for i in range(n)]
    picks = torch.randperm(rays, generator=g)[:subset].tolist()
    ranges = {}

    def torch_rate() -> float:
        calls, start = 0, time.perf_counter()
        while calls < 3 or time.perf_counter() - start < args.min_time:
            ranges["torch"] = cast_rays(origins, angles, planes, max_range)
            calls += 1
        return calls * rays / (time.perf_counter() - start)

    def python_rate() -> float:
        start = time.perf_counter()
        out = []
        for k in picks:
            i, b = divmod(k, beams)
            ox, oy = origins[i].tolist()
            out.append(python_ray(ox, oy, angles[i, b].item(), seg_lists[i], max_range))
        ranges["python"] = torch.tensor(out)
        return subset / (time.perf_counter() - start)

    rates = alternate({"torch": torch_rate, "python": python_rate}, args.lidar_repeats)
    error = (ranges["torch"].reshape(-1)[picks] - ranges["python"]).abs().max().item()
    speedups = [a / b for a, b in zip(rates["torch"], rates["python"], strict=True)]
    extrapolated = " (a random subset; rate per ray)" if subset < rays else ""
    print(
        f"  {n:5d} envs x {beams} beams = {rays:6d} rays, {segments.shape[1]} segments/env: "
        f"torch {statistics.median(rates['torch']):9.0f} rays/s, "
        f"Python {statistics.median(rates['python']):7.0f} rays/s on {subset} rays{extrapolated}; "
        f"speedup {statistics.median(speedups):.0f}x ({_fmt(speedups, 0)}); "
        f"max |torch - Python| {error:.1e} m"
    )


# ---------------------------------------------------------------- (c) IR-SIM


class IrSim:
    """IR-SIM headless on one MCBNav layout; ``step`` drives the robot with one action."""

    def __init__(self, layout, free: np.ndarray, beams: int, max_range: float, dt: float):
        import yaml

        with contextlib.redirect_stdout(io.StringIO()):  # its import reports GUI backends
            import irsim

        self.free = free
        self.rng = np.random.default_rng(0)
        h = layout.half_size + layout.wall_thickness
        start, goal = free[0], free[-1]
        world = {
            "world": {
                "height": 2 * h, "width": 2 * h, "offset": [-h, -h],
                "step_time": dt, "sample_time": dt, "collision_mode": "stop",
                "control_mode": "auto",
            },
            "robot": [{
                "kinematics": {"name": "diff"},
                "shape": {"name": "circle", "radius": TurtleBot2.footprint.radius},
                "state": [float(start[0]), float(start[1]), 0.0],
                "goal": [float(goal[0]), float(goal[1]), 0.0],
                "vel_min": [0.0, -TurtleBot2.MAX_ANGULAR],
                "vel_max": [TurtleBot2.MAX_LINEAR, TurtleBot2.MAX_ANGULAR],
                "sensors": [{
                    "name": "lidar2d", "range_min": 0.0, "range_max": max_range,
                    # IR-SIM spaces beams over the closed interval: B distinct directions
                    "angle_range": 2 * math.pi * (beams - 1) / beams, "number": beams,
                }],
            }],
            "obstacle": [
                {"shape": {"name": "polygon", "vertices": p.tolist()}, "state": [0.0, 0.0, 0.0]}
                for p in layout.polygons()
            ],
        }  # fmt: skip
        self.obstacles = len(world["obstacle"])
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "mcbnav_world.yaml")
            with open(path, "w") as f:
                yaml.safe_dump(world, f)
            self.env = irsim.make(path, headless=True, log_level="ERROR", seed=0)
        self.scale = np.array([TurtleBot2.MAX_LINEAR / 2, TurtleBot2.MAX_ANGULAR])

    def side(self, actions: torch.Tensor):
        commands = [(a[0].numpy() + [1.0, 0.0]) * self.scale for a in actions]

        def run() -> float:
            elapsed = 0.0
            for command in commands:
                start = time.perf_counter()
                self.env.step(command[:, None])
                self.env.get_lidar_scan()
                elapsed += time.perf_counter() - start
                if self.env.robot.collision or self.env.done():
                    x, y = self.free[self.rng.integers(len(self.free))]
                    self.env.robot.set_state([x, y, self.rng.uniform(-np.pi, np.pi)])
            return len(commands) / elapsed

        return run


# ---------------------------------------------------------------- (d) GPU sweep


def gpu_point(num_envs: int, steps: int) -> None:
    """Steps/s of ``num_envs`` envs on physx_cuda (one process per point)."""
    from mcb_maniskill import make_vec_env

    logging.basicConfig(level=logging.INFO, format="  %(message)s")  # the build's progress
    start = time.perf_counter()
    vec = make_vec_env(ENV_ID, num_envs, "physx_cuda")
    vec.reset(seed=0)
    build = time.perf_counter() - start
    print(
        f"  {num_envs:5d} envs: built in {build:.1f} s ({build / num_envs:.3f} s/env)", flush=True
    )
    actions = random_actions(steps + 10, num_envs).to(vec.device)
    for action in actions[:10]:
        vec.step(action)
    torch.cuda.synchronize()
    start = time.perf_counter()
    for action in actions[10:]:
        vec.step(action)
    torch.cuda.synchronize()
    elapsed = time.perf_counter() - start
    name = torch.cuda.get_device_name()
    print(f"  {num_envs:5d} envs: {num_envs * steps / elapsed:12.0f} env steps/s  ({name})")
    vec.close()


def gpu_sweep(args) -> None:
    print(
        f"(d) physx_cuda sweep, {args.gpu_steps} steps per point, one process per point "
        f"(at most {args.gpu_timeout:.0f} s each)",
        flush=True,
    )
    if not torch.cuda.is_available():
        print("  no CUDA device: nothing to sweep")
        return
    for n in args.gpu_num_envs:
        cmd = [sys.executable, __file__, "--gpu-point", str(n), "--gpu-steps", str(args.gpu_steps)]
        try:
            code = subprocess.run(cmd, timeout=args.gpu_timeout).returncode
        except subprocess.TimeoutExpired:
            print(f"  {n:5d} envs: no result within {args.gpu_timeout:.0f} s", flush=True)
            continue
        if code:
            print(f"  {n:5d} envs: failed (exit status {code})", flush=True)


# ---------------------------------------------------------------- (e) build


def spawn_table(layout, rng: np.random.Generator, free_points, partner) -> tuple[np.ndarray, ...]:
    """One env's spawn table as ``MCBNavEnv._load_scene`` builds it, with the given free-point
    and partner functions: the points (subsampled with the layout's RNG) and partner flags."""
    free = free_points(layout, TurtleBot2.footprint.bounding_radius, MCBNavEnv.SPAWN_MARGIN)
    if len(free) > MCBNavEnv.MAX_SPAWN_POINTS:
        free = free[rng.choice(len(free), MCBNavEnv.MAX_SPAWN_POINTS, replace=False)]
    return free, partner(free)


def baseline_geometry():
    """``tasks/geometry.py`` of ``BASELINE_COMMIT`` as a module, or None without git."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    cmd = ["git", "-C", root, "show", f"{BASELINE_COMMIT}:tasks/geometry.py"]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode:
        return None
    path = os.path.join(tempfile.mkdtemp(), "baseline_geometry.py")
    with open(path, "w") as f:
        f.write(result.stdout)
    spec = importlib.util.spec_from_file_location("baseline_geometry", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def bench_build(args) -> None:
    n, distance = args.num_envs, MCBNavEnv.MIN_START_GOAL_DISTANCE
    family, half = MCBNavEnv.LAYOUT_FAMILY, MCBNavEnv.ARENA_HALF_SIZE
    print(f"(e) layouts + spawn tables of {n} {ENV_ID} envs, CPU, no simulation", flush=True)

    def partner(free: np.ndarray) -> np.ndarray:
        return has_distant_partner(free, distance)

    def dense_partner(free: np.ndarray) -> np.ndarray:  # the baseline's all-pairs test
        return np.linalg.norm(free[:, None] - free[None], axis=-1).max(1, initial=0.0) >= distance

    layouts, tables, layout_s, table_s = [], [], 0.0, 0.0
    for i in range(n):
        rng = np.random.default_rng([0, i])
        start = time.perf_counter()
        layouts.append(FAMILIES[family](rng, half))
        middle = time.perf_counter()
        tables.append(spawn_table(layouts[-1], rng, type(layouts[-1]).free_points, partner))
        layout_s += middle - start
        table_s += time.perf_counter() - middle
    layout_s, table_s = layout_s / n, table_s / n
    print(f"  layouts {layout_s * 1e3:.1f} ms/env, spawn tables {table_s * 1e3:.1f} ms/env")
    old = baseline_geometry() if args.baseline_envs else None
    if old is None:
        why = "no git history" if args.baseline_envs else "skipped"
        print(f"  baseline {BASELINE_COMMIT} not run ({why})")
    else:
        k, differ = min(args.baseline_envs, n), 0
        start = time.perf_counter()
        for i in range(k):
            rng = np.random.default_rng([0, i])
            FAMILIES[family](rng, half)  # the RNG state that the layout's build left
            free, flags = spawn_table(layouts[i], rng, old.Layout.free_points, dense_partner)
            differ += not (
                np.array_equal(free, tables[i][0]) and np.array_equal(flags, tables[i][1])
            )
        baseline = (time.perf_counter() - start) / k
        print(
            f"  {BASELINE_COMMIT}'s spawn tables, first {k} envs: {baseline * 1e3:.0f} ms/env, "
            f"{baseline / table_s:.0f}x the current time; tables equal in {k - differ} of {k}"
        )
    print(f"build_s_per_env={layout_s + table_s:.4f}")


# ---------------------------------------------------------------- main


def bench_cpu(args) -> None:
    env = make_env(num_beams=args.beams, lidar_range=args.lidar_range)
    env.reset(seed=0)
    u = env.unwrapped
    actions = random_actions(args.steps)
    from mcb_maniskill import make_vec_env

    vec = make_vec_env(ENV_ID, 1, "physx_cpu", num_beams=args.beams, lidar_range=args.lidar_range)
    vec.reset(seed=0)
    sides = {
        "env.step (gym.make)": env_side(env, actions),
        "physics floor": floor_side(env, actions),
        "make_vec_env (trainer path)": vec_side(vec, actions),
    }
    layout = u.layouts[0]
    irsim_error = None
    if not args.skip_irsim:
        try:
            free = layout.free_points(u.agent.footprint.radius, u.SPAWN_MARGIN)
            irsim = IrSim(layout, free, args.beams, args.lidar_range, 1.0 / u.control_freq)
            sides["IR-SIM"] = irsim.side(actions)
        except Exception as err:  # report why, run the rest
            irsim_error = f"{type(err).__name__}: {err}"
    for run in sides.values():  # warm-up
        run()
    rates = alternate(sides, args.repeats)
    base = "env.step (gym.make)"
    print(
        f"(a) one CPU env of {ENV_ID}, {args.repeats} x {args.steps} steps, "
        f"{u._sim_steps_per_control} physics substeps per control step, "
        f"{len(layout.obstacles)} obstacles + 4 walls ({len(layout.polygons())} convex pieces), "
        f"{args.beams} beams"
    )
    floor = "physics floor"
    for name in sides:
        if name == "IR-SIM":
            continue
        line = f"  {name:28s} {statistics.median(rates[name]):7.1f} steps/s (median)"
        if name != floor:
            ratios = [f / r for r, f in zip(rates[name], rates[floor], strict=True)]
            line += f", {statistics.median(ratios):.2f}x the floor's time per step"
            line += f" ({_fmt(ratios)})"
        print(line)
    print("(c) IR-SIM on the same layout, same beams, range and control period")
    if "IR-SIM" in rates:
        ratios = [a / b for a, b in zip(rates[base], rates["IR-SIM"], strict=True)]
        print(
            f"  IR-SIM {statistics.median(rates['IR-SIM']):9.1f} steps/s "
            f"({irsim.obstacles} polygon obstacles); env.step / IR-SIM speed: "
            f"{statistics.median(ratios):.2f}x ({_fmt(ratios)})"
        )
    else:
        print(f"  IR-SIM not run: {irsim_error or 'skipped (--skip-irsim)'}")
    vec.close()
    env.close()
    bench_lidar(args)


def _fmt(values: list[float], digits: int = 2) -> str:
    return " ".join(f"{v:.{digits}f}" for v in values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-backend", default="physx_cpu", choices=["physx_cpu", "physx_cuda"])
    parser.add_argument("--threads", type=int, default=1, help="torch.set_num_threads")
    parser.add_argument("--steps", type=int, default=100, help="control steps per repeat")
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--beams", type=int, default=36)
    parser.add_argument("--lidar-range", type=float, default=4.0)
    parser.add_argument("--skip-irsim", action="store_true")
    parser.add_argument("--lidar-only", action="store_true", help="only (b)")
    parser.add_argument("--lidar-repeats", type=int, default=3)
    parser.add_argument("--min-time", type=float, default=0.5, help="s per torch LiDAR timing")
    parser.add_argument("--python-rays", type=int, default=2304, help="Python rays timed")
    parser.add_argument("--distinct-layouts", type=int, default=64)
    parser.add_argument("--gpu-num-envs", type=int, nargs="+", default=list(GPU_SWEEP))
    parser.add_argument("--gpu-steps", type=int, default=200)
    parser.add_argument("--gpu-timeout", type=float, default=1800.0, help="s per sweep point")
    parser.add_argument("--build-only", action="store_true", help="only (e)")
    parser.add_argument("--num-envs", type=int, default=64, help="envs built by (e)")
    parser.add_argument(
        "--baseline-envs", type=int, default=8, help="of them timed by the baseline"
    )
    parser.add_argument("--gpu-point", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    if args.gpu_point:
        gpu_point(args.gpu_point, args.gpu_steps)
    elif args.sim_backend == "physx_cuda":
        gpu_sweep(args)
    elif args.build_only:
        bench_build(args)
    elif args.lidar_only:
        bench_lidar(args)
    else:
        bench_cpu(args)


if __name__ == "__main__":
    main()
