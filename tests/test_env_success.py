"""A scripted go-to-goal controller reaches the goal through an obstacle-free corridor."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

ENV_IDS = ("MCBNav-v0", "MCBNavUnseen-v0")


def clear_corridor(nav, layout, length: float = 1.8, clearance: float = 0.35):
    """A start and goal ``length`` m apart whose straight segment, and a disk of
    ``clearance`` around both ends, keep clear of all edges (walls included)."""
    rng = np.random.default_rng(0)
    free = layout.free_points(0.18, clearance - 0.18)
    segments = layout.segments()
    for i in rng.permutation(len(free)):
        start = free[i]
        for angle in np.linspace(-np.pi, np.pi, 16, endpoint=False):
            goal = start + length * np.array([np.cos(angle), np.sin(angle)], dtype=np.float32)
            if nav.path_clearance(start, goal, segments) > clearance:
                return start, goal
    raise AssertionError("no clear corridor in this layout")


def go_to_goal(obs: torch.Tensor, num_beams: int) -> torch.Tensor:
    """P-controller on the goal bearing; turns in place when the goal is far off-axis."""
    bearing = obs[:, num_beams + 1]
    turn = (2.0 * bearing / math.pi).clamp(-1.0, 1.0)
    speed = 2.0 * torch.cos(bearing).clamp(min=0.0) ** 4 - 1.0
    return torch.stack([speed, turn], dim=1)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_scripted_controller_reaches_the_goal(nav, env_id):
    env = nav.make(env_id, collision_budget=1)
    env.reset(seed=0)
    u = env.unwrapped
    start, goal = clear_corridor(nav, u.layouts[0])
    to_goal = np.arctan2(*(goal - start)[::-1])
    u.goal[:] = torch.from_numpy(goal)
    nav.place(env, float(start[0]), float(start[1]), float(to_goal + np.pi / 2))  # 90 deg off
    obs = env.unwrapped.get_obs()
    assert obs[0, u.num_beams] == pytest.approx(1.8, abs=1e-4)
    assert obs[0, u.num_beams + 1] == pytest.approx(-np.pi / 2, abs=1e-4)
    for _ in range(60):
        obs, reward, terminated, truncated, info = env.step(go_to_goal(obs, u.num_beams))
        assert not info["collision"].item()
        if terminated.item():
            break
        assert not info["success"].item() and reward.item() != 10.0
    assert terminated.item() and info["success"].item() and not truncated.item()
    assert reward.item() == 10.0
    assert info["collision_count"].item() == 0 and not info["budget_exhausted"].item()
    assert obs[0, u.num_beams].item() < u.GOAL_RADIUS
