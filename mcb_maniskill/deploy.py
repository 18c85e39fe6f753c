"""Deployment adapter: a 2-D laser scan, the goal and odometry as an exported policy's input.

Pure numpy (no torch, no ManiSkill, no ROS), for a robot that runs the ONNX export with
onnxruntime. ``meta`` is the ``FILE.json`` written next to the exported policy
(:mod:`mcb_maniskill.export`), read with :func:`load_metadata`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


def load_metadata(policy_path: str | Path) -> dict[str, Any]:
    """The metadata written next to an exported policy (``FILE.json`` for ``FILE``)."""
    path = Path(policy_path)
    return json.loads(path.with_name(path.name + ".json").read_text())


def resample_scan(
    ranges: np.ndarray,
    angle_min: float,
    angle_increment: float,
    range_max: float,
    beam_angles: np.ndarray,
    lidar_range: float,
) -> np.ndarray:
    """The policy's beams ``[len(beam_angles)]`` from a scan with ROS ``LaserScan``
    semantics (ray ``i`` at ``angle_min + i * angle_increment``, any count and span).

    NaN and +inf (no return) read ``range_max``, -inf (closer than the sensor's minimum,
    REP 117) reads 0. Every ray belongs to the sector of its nearest beam direction; a beam
    is the minimum range of its sector, or, for a sector without rays (a sparse scan, or
    one that does not cover the full circle), the range of the ray nearest in direction.
    The result is clipped to ``[0, min(range_max, lidar_range)]``, as the env clips.
    """
    ranges = np.asarray(ranges, dtype=np.float64)
    if ranges.ndim != 1 or len(ranges) == 0:
        raise ValueError(f"ranges must be a non-empty 1-D array, got shape {ranges.shape}")
    if not (np.isfinite(angle_increment) and angle_increment != 0 and np.isfinite(angle_min)):
        raise ValueError(
            f"need a finite angle_min and a finite non-zero angle_increment, got "
            f"{angle_min}, {angle_increment}"
        )
    if not range_max > 0:
        raise ValueError(f"range_max must be > 0, got {range_max}")
    clean = np.nan_to_num(ranges, nan=range_max, posinf=range_max, neginf=0.0)
    clean = np.clip(clean, 0.0, min(range_max, lidar_range))
    ray_angles = angle_min + angle_increment * np.arange(len(ranges))
    offset = np.angle(np.exp(1j * (ray_angles[:, None] - np.asarray(beam_angles)[None])))
    distance = np.abs(offset)  # [rays, beams], radians in [0, pi]
    sector = distance.argmin(axis=1)
    beams = np.full(len(beam_angles), np.inf)
    np.minimum.at(beams, sector, clean)
    empty = np.isinf(beams)
    beams[empty] = clean[distance[:, empty].argmin(axis=0)]
    return beams


def scan_to_obs(
    ranges: np.ndarray,
    angle_min: float,
    angle_increment: float,
    range_max: float,
    goal_xy_robot_frame: np.ndarray,
    v: float,
    w: float,
    meta: dict[str, Any],
) -> np.ndarray:
    """The policy's observation ``[obs_dim]`` (float32) from one laser scan, the goal
    ``(x, y)`` in the base frame (metres, x forward) and the measured forward velocity
    ``v`` (m/s) and yaw rate ``w`` (rad/s).

    The scan must be in the base frame at the base centre (transform it first if the
    sensor is mounted elsewhere). Its rays are resampled to the policy's beams by
    :func:`resample_scan`; the entries follow ``meta["observation"]["layout"]``.
    """
    spec = meta["observation"]
    goal = np.asarray(goal_xy_robot_frame, dtype=np.float64)
    if goal.shape != (2,):
        raise ValueError(f"goal_xy_robot_frame must have shape (2,), got {goal.shape}")
    parts = {
        "lidar": resample_scan(
            ranges,
            angle_min,
            angle_increment,
            range_max,
            np.asarray(spec["beam_angles_rad"]),
            spec["lidar_range_m"],
        ),
        "goal_distance": [np.hypot(goal[0], goal[1])],
        "goal_bearing": [np.arctan2(goal[1], goal[0])],
        "v": [v],
        "w": [w],
    }
    return np.concatenate([parts[entry["name"]] for entry in spec["layout"]]).astype(np.float32)
