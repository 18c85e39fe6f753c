"""Shared helpers for the MCBNav env tests (CPU backend, one env per ``gym.make``).

Env construction costs about half a second, so test modules build their envs once
(module-scoped fixtures over the session-scoped ``nav`` helper) and re-place the robot
with :meth:`Nav.place` instead of building new envs.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

import tasks  # noqa: F401  (registers the navigation tasks)
from tasks.geometry import Layout, point_clearance, polygon_edges

ROBOT_RADIUS = 0.18


FORWARD = torch.tensor([[1.0, 0.0]])
"""Full speed, no turn: 0.1 m per 0.2 s step."""


class Nav:
    """Env construction, robot placement and clear-path search for the env tests."""

    def __init__(self) -> None:
        self._envs: list[gym.Env] = []

    def make(self, env_id: str = "MCBNav-v0", **kwargs) -> gym.Env:
        env = gym.make(
            env_id,
            num_envs=1,
            obs_mode="state",
            sim_backend="physx_cpu",
            render_backend="none",
            **kwargs,
        )
        self._envs.append(env)
        return env

    def close(self) -> None:
        for env in self._envs:
            env.close()

    @staticmethod
    def place(env: gym.Env, x: float, y: float, yaw: float) -> None:
        """Put the robot at rest at ``(x, y, yaw)``; progress is measured from there."""
        u = env.unwrapped
        u.agent.robot.set_qpos(torch.tensor([[x, y, yaw]], dtype=torch.float32))
        u.agent.robot.set_qvel(torch.zeros(1, 3))
        u.goal_distance[:] = (u.goal - u.agent.pose2d[:, :2]).norm(dim=-1)

    def drive_into_wall(self, env: gym.Env, max_steps: int = 20) -> list[dict]:
        """Place the robot 0.35 m from a wall facing it and drive straight at top speed
        until terminated; one dict per step (pose before and after, reward, flags, info)."""
        env.reset(seed=0)
        u = env.unwrapped
        self.place(env, *self.wall_approach(u.layouts[0], start_gap=0.35))
        steps = []
        for _ in range(max_steps):
            before, goal = u.agent.pose2d.clone(), u.goal.clone()
            obs, reward, terminated, truncated, info = env.step(FORWARD)
            steps.append(
                dict(
                    before=before,
                    after=u.agent.pose2d.clone(),
                    obs=obs.clone(),
                    goal_before=goal,
                    goal=u.goal.clone(),
                    reward=reward.item(),
                    terminated=terminated.item(),
                    truncated=truncated.item(),
                    gap=u.footprint_gap().item(),
                    force=u.agent.contact_force().item(),
                    **{k: v.clone() for k, v in info.items() if isinstance(v, torch.Tensor)},
                )
            )
            if terminated or truncated:
                break
        return steps

    @staticmethod
    def obstacle_segments(layout: Layout) -> np.ndarray:
        """Edges of the layout's obstacles, arena walls excluded, as ``[S, 4]``."""
        return polygon_edges([p for o in layout.obstacles for p in o.polygons])

    @staticmethod
    def path_clearance(a: np.ndarray, b: np.ndarray, segments: np.ndarray) -> float:
        """Smallest distance from the straight path ``a -> b`` to ``segments``."""
        t = np.linspace(0.0, 1.0, 60)[:, None]
        return float(point_clearance(a + t * (b - a), segments).min())

    def wall_approach(self, layout: Layout, start_gap: float = 0.35) -> tuple[float, float, float]:
        """A pose ``start_gap`` metres in front of an arena wall, facing it, whose straight
        path to the wall keeps clear of every obstacle by more than 0.1 m beyond the robot."""
        h, obstacles = layout.half_size, self.obstacle_segments(layout)
        centre = h - ROBOT_RADIUS - start_gap
        for lateral in np.linspace(-h + 0.5, h - 0.5, 41):
            for yaw in (0.0, np.pi / 2, np.pi, -np.pi / 2):
                heading = np.array([np.cos(yaw), np.sin(yaw)]).round()
                side = np.array([-heading[1], heading[0]])
                start = centre * heading + lateral * side
                end = (h - ROBOT_RADIUS) * heading + lateral * side
                if self.path_clearance(start, end, obstacles) > ROBOT_RADIUS + 0.1:
                    return float(start[0]), float(start[1]), float(yaw)
        raise AssertionError("no clear straight approach to a wall in this layout")


@pytest.fixture(scope="session")
def nav():
    helper = Nav()
    yield helper
    helper.close()
