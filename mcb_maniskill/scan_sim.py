"""Deployment inputs simulated in an env: what a robot's laser scanner and localisation
would report, for testing :mod:`mcb_maniskill.deploy` and recording example episodes."""

from __future__ import annotations

import numpy as np
import torch

from tasks.lidar import cast_rays


def simulate_scan(
    env, angle_min: float, angle_increment: float, count: int, range_max: float
) -> np.ndarray:
    """Ranges ``[count]`` of a ROS ``LaserScan`` taken at the base centre of the single env
    ``env`` (ray ``i`` at ``angle_min + i * angle_increment`` in the base frame), with
    ``inf`` where a ray has no return within ``range_max``."""
    u = env.unwrapped
    pose = u.agent.pose2d
    local = angle_min + angle_increment * torch.arange(count, dtype=torch.float64)
    angles = (pose[:, 2:3].double() + local[None]).float()
    ranges = cast_rays(pose[:, :2], angles, u.segment_planes, 2 * range_max)[0].numpy()
    return np.where(ranges > range_max, np.inf, ranges)


def goal_in_base_frame(env) -> np.ndarray:
    """The goal ``(x, y)`` of the single env ``env`` in its base frame (x forward)."""
    u = env.unwrapped
    x, y, yaw = u.agent.pose2d[0].tolist()
    dx, dy = (u.goal[0] - torch.tensor([x, y])).tolist()
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * dx + s * dy, c * dy - s * dx])
