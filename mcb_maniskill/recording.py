"""Rerun recordings of navigation episodes, one ``.rrd`` file per episode.

The recorder knows nothing about the env: it takes plain numpy arrays (torch tensors are
moved to the CPU), so the caller decides what an episode is and whether to record at all.
When not recording, simply create no recorder: nothing in this module runs.

Usage::

    rec = EpisodeRecorder(path, layout, robot_outline=outline, goal=(2.0, 1.5), goal_radius=0.3,
                          beam_angles=angles, max_range=3.5, episode_name="eval/ep007")
    for each env step:
        rec.log_step(t=..., sim_time=..., pose=(x, y, yaw), ranges=..., action=..., v=..., w=...,
                     reward=..., collision_count=..., collision=..., success=..., reset=...)
    rec.close()   # writes ``path`` and returns it

Layout: a sequence of obstacles (arena walls included), each an :class:`ObstaclePrisms` or a
``(polygons, height)`` tuple; every polygon is a convex ``[P, 2]`` array of world-frame xy
vertices in metres, counter-clockwise, extruded from z = 0 to ``height``.

``log_step`` only buffers numpy values; ``close`` opens the rerun stream and sends everything at
once (:mod:`~mcb_maniskill.rerun_entities` lists the entities): a 200-step,
180-beam episode takes 15-50 ms, several times less than a ``log()`` per step. The file is
written under a temporary ``.part`` name next to ``path`` and renamed when complete, so a killed
process never leaves a truncated file under the final name. Each episode gets its own
``recording_id`` (uuid4); the automatic wall-clock ``log_time`` timeline is disabled, so the only
timelines are ``step`` (sequence, the env step index ``t``) and ``sim_time`` (duration, seconds).

A default blueprint (3-D view, time-series plots, event log) is stored in the file, so
``rerun FILE.rrd`` opens ready to read.
"""

from __future__ import annotations

import logging
import os
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from .rerun_entities import (
    EpisodeScene,
    ObstaclePrisms,
    default_blueprint,
    obstacle_mesh,
    send_episode,
)

logger = logging.getLogger(__name__)

APPLICATION_ID = "mcb_maniskill"


def _numpy(x: Any) -> np.ndarray:
    """A numpy copy of ``x``; torch tensors (any device) are detached and moved to the CPU."""
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    return np.array(x, dtype=np.float64)


class EpisodeRecorder:
    """Buffers one navigation episode and writes it to a single ``.rrd`` file on :meth:`close`.

    Args:
        path: final ``.rrd`` file; missing parent directories are created.
        layout: obstacles and walls, each an :class:`ObstaclePrisms` or ``(polygons, height)``.
        robot_outline: closed ``[P, 2]`` outline of the robot's footprint in its body frame
            (x forward) [m], e.g. ``footprint.outline()`` of an :mod:`agents` base.
        goal: goal position ``(x, y)`` [m]; goal_radius: its success radius [m].
        beam_angles: LiDAR beam angles in the body frame [rad], shape ``[m]``.
        max_range: LiDAR max range [m]; ranges at or beyond it are drawn as rays without a hit.
        episode_name: shown as the recording name in the viewer.
        lidar_height: z of the drawn scan plane [m].

    Raises:
        OSError: the directory of ``path`` cannot be created or written.
        ValueError: a layout polygon is not a ``[P >= 3, 2]`` array.
    """

    def __init__(
        self,
        path: str | Path,
        layout: Sequence[ObstaclePrisms | tuple[Sequence[np.ndarray], float]],
        *,
        robot_outline: Any,
        goal: Any,
        goal_radius: float,
        beam_angles: Any,
        max_range: float,
        episode_name: str = "episode",
        lidar_height: float = 0.1,
    ) -> None:
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise OSError(f"cannot create recording directory {self.path.parent}: {err}") from err
        if not os.access(self.path.parent, os.W_OK):
            raise OSError(f"recording directory {self.path.parent} is not writable")
        self.scene = EpisodeScene(
            meshes=[
                obstacle_mesh(o if isinstance(o, ObstaclePrisms) else ObstaclePrisms(*o))
                for o in layout
            ],
            robot_outline=_numpy(robot_outline).reshape(-1, 2),
            goal=_numpy(goal).reshape(2),
            goal_radius=float(goal_radius),
            beam_angles=_numpy(beam_angles).reshape(-1),
            max_range=float(max_range),
            lidar_height=float(lidar_height),
        )
        self.episode_name = episode_name
        self.recording_id = str(uuid.uuid4())
        self._steps: list[np.ndarray] = []
        self._ranges: list[np.ndarray] = []
        self._flags: list[tuple[bool, bool, bool, bool, bool, bool]] = []
        self._closed = False

    def __len__(self) -> int:
        return len(self._steps)

    def log_step(
        self,
        *,
        t: int,
        sim_time: float,
        pose: Any,
        ranges: Any,
        action: Any,
        v: float,
        w: float,
        reward: float,
        collision_count: int,
        collision: bool = False,
        local_termination: bool = False,
        budget_exhausted: bool = False,
        success: bool = False,
        timeout: bool = False,
        reset: bool = False,
    ) -> None:
        """Buffer one env step: state after the step and the step's event flags.

        ``pose`` is ``(x, y, yaw)`` [m, rad], ``ranges`` the ``[m]`` LiDAR ranges [m] for
        ``beam_angles``, ``action`` the raw ``[2]`` action; scalars may be 0-d tensors.
        """
        if self._closed:
            raise RuntimeError(f"recorder for {self.path} is already closed")
        ranges = _numpy(ranges).reshape(-1)
        if ranges.shape != self.scene.beam_angles.shape:
            raise ValueError(
                f"got {ranges.size} ranges for {self.scene.beam_angles.size} beam angles"
            )
        row = np.concatenate(
            [
                [t, sim_time],
                _numpy(pose).reshape(3),
                _numpy(action).reshape(2),
                [float(v), float(w), float(reward), int(collision_count)],
            ]
        )
        if self._steps and row[0] <= self._steps[-1][0]:
            raise ValueError(f"step index {t} does not increase (last {int(self._steps[-1][0])})")
        self._steps.append(row)
        self._ranges.append(ranges)
        self._flags.append(
            tuple(
                bool(f)
                for f in (collision, local_termination, budget_exhausted, success, timeout, reset)
            )
        )

    def close(self) -> Path:
        """Write the episode to ``path`` (via a temporary file and a rename) and return ``path``.

        Raises:
            ValueError: no step was logged.
            OSError: the file could not be written.
        """
        if self._closed:
            raise RuntimeError(f"recorder for {self.path} is already closed")
        if not self._steps:
            raise ValueError(f"episode {self.episode_name!r} has no steps; nothing to write")
        tmp = self.path.with_name(f"{self.path.name}.{self.recording_id}.part")
        rec = rr.RecordingStream(APPLICATION_ID, recording_id=self.recording_id)
        if not rec.is_enabled():
            raise OSError(f"rerun logging is disabled (RERUN env var?); {self.path} not written")
        rec.set_log_time_enabled(False)
        try:
            rec.save(tmp, default_blueprint=default_blueprint())
        except RuntimeError as err:
            raise OSError(f"cannot write recording {tmp}: {err}") from err
        try:
            rec.send_recording_name(self.episode_name)
            send_episode(
                rec,
                self.scene,
                np.stack(self._steps),
                np.stack(self._ranges),
                np.array(self._flags, dtype=bool),
            )
            rec.flush()
            rec.disconnect()
            os.replace(tmp, self.path)
        finally:
            tmp.unlink(missing_ok=True)
        self._closed = True
        logger.info("wrote %d-step recording %s", len(self._steps), self.path)
        return self.path
