"""Record a small episode of raw deployment inputs for `run_exported_policy.py`
(needs ManiSkill): `python examples/record_episode.py [OUT.npz]`.

The robot (TurtleBot2, MCBNav-v0, layout seed 0, task seed 9) drives a simple
goal-seeking rule (turn towards the goal, drive when it is roughly ahead) until the
episode ends (it reaches the goal in 39 steps) or for at most 60 steps. Each step stores
what the robot's sensors would give: a 360-ray scan over the full circle (ROS `LaserScan`
fields, 8 m range, inf without a return), the goal in the base frame, the measured v and
w, and the env's own observation for comparison.
"""

import sys
from pathlib import Path

import numpy as np
import torch

from mcb_maniskill.scan_sim import goal_in_base_frame, simulate_scan
from mcb_maniskill.vec_env import make_single_env

SCAN = dict(angle_min=-np.pi, angle_increment=np.pi / 180, count=360, range_max=8.0)
STEPS, TASK_SEED = 60, 9


def main(out: Path) -> None:
    env = make_single_env("MCBNav-v0")
    obs, _ = env.reset(seed=TASK_SEED)
    num_beams = env.unwrapped.num_beams
    steps = {"ranges": [], "goal_xy": [], "v": [], "w": [], "obs": []}
    for _ in range(STEPS):
        steps["ranges"].append(simulate_scan(env, **SCAN))
        steps["goal_xy"].append(goal_in_base_frame(env))
        steps["v"].append(float(obs[0, -2]))
        steps["w"].append(float(obs[0, -1]))
        steps["obs"].append(obs[0].numpy())
        bearing = float(obs[0, num_beams + 1])
        turn = np.clip(bearing / (np.pi / 2), -1.0, 1.0)
        action = torch.tensor([[1.0 if abs(bearing) < 0.5 else -1.0, turn]])
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    env.close()
    arrays = {k: np.asarray(v, dtype=np.float32) for k, v in steps.items()}
    scan = {k: np.float64(v) for k, v in SCAN.items() if k != "count"}
    np.savez_compressed(out, **arrays, **scan)
    print(f"wrote {len(arrays['v'])} steps to {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).with_name("episode.npz"))
