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
once (static data with ``log(static=True)``, per-step data with ``send_columns``): a 200-step,
180-beam episode takes 15-50 ms, several times less than a ``log()`` per step. The file is
written under a temporary ``.part`` name next to ``path`` and renamed when complete, so a killed
process never leaves a truncated file under the final name. Each episode gets its own
``recording_id`` (uuid4); the automatic wall-clock ``log_time`` timeline is disabled, so the only
timelines are ``step`` (sequence, the env step index ``t``) and ``sim_time`` (duration, seconds).

Entities (z up, metres):

- ``world/obstacles/NN``: one static Mesh3D per obstacle (its convex prisms merged);
- ``world/goal``: static goal circle and centre;
- ``world/robot``: Transform3D per step; ``world/robot/footprint``: static outline and
  heading tick in the body frame;
- ``world/trail``: static line of the whole path, ``world/trail/steps`` a static point per step,
  ``world/trail/collisions`` static points where collisions happened;
- ``world/lidar/rays`` and ``world/lidar/hits``: per-step beams and hit points (world frame, at
  ``lidar_height``); beams at ``max_range`` or beyond count as no hit;
- ``plots/action`` (2 series), ``plots/velocity`` (v, w), ``plots/reward``,
  ``plots/collision_count``: per-step scalars;
- ``events``: TextLog rows at their steps for collisions (local termination or budget
  exhausted), success, timeout and reset.

A default blueprint (3-D view, time-series plots, event log) is stored in the file, so
``rerun FILE.rrd`` opens ready to read.
"""

from __future__ import annotations

import logging
import os
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import trimesh

from tasks.geometry import prism_mesh

logger = logging.getLogger(__name__)

APPLICATION_ID = "mcb_maniskill"

_OBSTACLE_COLOR = (150, 150, 160)
_GOAL_COLOR = (40, 200, 80)
_ROBOT_COLOR = (30, 120, 230)
_TRAIL_COLOR = (30, 120, 230, 160)
_COLLISION_COLOR = (230, 40, 40)
_RAY_COLOR = (240, 170, 40, 60)
_HIT_COLOR = (240, 110, 20)
_CIRCLE_SEGMENTS = 48


@dataclass(frozen=True)
class ObstaclePrisms:
    """One obstacle: convex CCW ``[P, 2]`` polygons (world xy, m) extruded from z = 0 to height."""

    polygons: Sequence[np.ndarray]
    height: float


def _numpy(x: Any) -> np.ndarray:
    """A numpy copy of ``x``; torch tensors (any device) are detached and moved to the CPU."""
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    return np.array(x, dtype=np.float64)


def _obstacle_mesh(obstacle: ObstaclePrisms) -> rr.Mesh3D:
    """All convex pieces of one obstacle as a single Mesh3D."""
    if not obstacle.polygons:
        raise ValueError("an obstacle needs at least one polygon")
    polygons = [np.asarray(p, dtype=np.float64) for p in obstacle.polygons]
    for poly in polygons:
        if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3:
            raise ValueError(f"polygon must be a [P >= 3, 2] array, got shape {poly.shape}")
    mesh = trimesh.util.concatenate([prism_mesh(p, obstacle.height) for p in polygons])
    mesh.unmerge_vertices()  # one vertex per face corner: flat shading per face
    return rr.Mesh3D(
        vertex_positions=mesh.vertices.astype(np.float32),
        vertex_normals=mesh.vertex_normals.astype(np.float32),
        triangle_indices=mesh.faces,
        albedo_factor=_OBSTACLE_COLOR,
    )


def _circle(cx: float, cy: float, radius: float, z: float) -> np.ndarray:
    """A closed circle polyline ``[S + 1, 3]``."""
    a = np.linspace(0.0, 2.0 * np.pi, _CIRCLE_SEGMENTS + 1)
    return np.column_stack([cx + radius * np.cos(a), cy + radius * np.sin(a), np.full_like(a, z)])


def default_blueprint() -> rrb.Blueprint:
    """3-D scene on the left; action, velocity, reward, collision plots and events on the right."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="scene", origin="world"),
            rrb.Vertical(
                rrb.TimeSeriesView(name="action", origin="plots/action"),
                rrb.TimeSeriesView(name="velocity", origin="plots/velocity"),
                rrb.TimeSeriesView(name="reward", origin="plots/reward"),
                rrb.TimeSeriesView(name="collisions", origin="plots/collision_count"),
                rrb.TextLogView(name="events", origin="events"),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="step"),
    )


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
        self._meshes = [
            _obstacle_mesh(o if isinstance(o, ObstaclePrisms) else ObstaclePrisms(*o))
            for o in layout
        ]
        self.robot_outline = _numpy(robot_outline).reshape(-1, 2)
        self.goal = _numpy(goal).reshape(2)
        self.goal_radius = float(goal_radius)
        self.beam_angles = _numpy(beam_angles).reshape(-1)
        self.max_range = float(max_range)
        self.episode_name = episode_name
        self.lidar_height = float(lidar_height)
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
        if ranges.shape != self.beam_angles.shape:
            raise ValueError(f"got {ranges.size} ranges for {self.beam_angles.size} beam angles")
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
            self._send_static(rec)
            self._send_steps(rec)
            rec.flush()
            rec.disconnect()
            os.replace(tmp, self.path)
        finally:
            tmp.unlink(missing_ok=True)
        self._closed = True
        logger.info("wrote %d-step recording %s", len(self._steps), self.path)
        return self.path

    def _send_static(self, rec: rr.RecordingStream) -> None:
        """Obstacles, goal, robot footprint: logged once, static."""
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for i, mesh in enumerate(self._meshes):
            rec.log(f"world/obstacles/{i:02d}", mesh, static=True)
        gx, gy = self.goal
        rec.log(
            "world/goal",
            rr.LineStrips3D([_circle(gx, gy, self.goal_radius, 0.0)], colors=_GOAL_COLOR),
            rr.Points3D([[gx, gy, 0.0]], colors=_GOAL_COLOR, radii=0.03),
            static=True,
        )
        z = self.lidar_height
        outline = np.column_stack([self.robot_outline, np.full(len(self.robot_outline), z)])
        nose = self.robot_outline[:, 0].max()
        rec.log(
            "world/robot/footprint",
            rr.LineStrips3D([outline, [[0.0, 0.0, z], [nose, 0.0, z]]], colors=_ROBOT_COLOR),
            rr.Points3D([[0.0, 0.0, z]], colors=_ROBOT_COLOR, radii=0.02),
            static=True,
        )

    def _send_steps(self, rec: rr.RecordingStream) -> None:
        """Per-step data with ``send_columns``; the trail as static data of the whole path."""
        steps = np.stack(self._steps)
        ranges = np.stack(self._ranges)
        flags = np.array(self._flags, dtype=bool)
        t, sim_time = steps[:, 0].astype(np.int64), steps[:, 1]
        x, y, yaw = steps[:, 2], steps[:, 3], steps[:, 4]
        n_steps, n_beams = ranges.shape
        times = [rr.TimeColumn("step", sequence=t), rr.TimeColumn("sim_time", duration=sim_time)]
        z = self.lidar_height

        half = 0.5 * yaw
        quat = np.column_stack([np.zeros(n_steps), np.zeros(n_steps), np.sin(half), np.cos(half)])
        translation = np.column_stack([x, y, np.zeros(n_steps)])
        rec.send_columns(
            "world/robot",
            indexes=times,
            columns=rr.Transform3D.columns(translation=translation, quaternion=quat),
        )

        path = np.column_stack([x, y, np.full(n_steps, z)])
        rec.log("world/trail", rr.LineStrips3D([path], colors=_TRAIL_COLOR), static=True)
        rec.log(
            "world/trail/steps", rr.Points3D(path, colors=_TRAIL_COLOR, radii=0.01), static=True
        )
        collided = flags[:, 0]
        if collided.any():
            rec.log(
                "world/trail/collisions",
                rr.Points3D(path[collided], colors=_COLLISION_COLOR, radii=0.05),
                static=True,
            )

        angle = yaw[:, None] + self.beam_angles[None, :]
        reach = np.minimum(ranges, self.max_range)
        ends = np.stack(
            [x[:, None] + reach * np.cos(angle), y[:, None] + reach * np.sin(angle)], axis=-1
        )
        ends = np.concatenate([ends, np.full((n_steps, n_beams, 1), z)], axis=-1)
        # All rays of a step as one zigzag strip centre-end-centre-...: looks like separate
        # segments but costs one strip per step instead of one per beam.
        fans = np.empty((n_steps, 2 * n_beams + 1, 3))
        fans[:, 0::2] = path[:, None, :]
        fans[:, 1::2] = ends
        rec.send_columns(
            "world/lidar/rays", indexes=times, columns=rr.LineStrips3D.columns(strips=fans)
        )
        rec.log("world/lidar/rays", rr.LineStrips3D.from_fields(colors=_RAY_COLOR), static=True)
        hit = ranges < self.max_range
        rec.send_columns(
            "world/lidar/hits",
            indexes=times,
            columns=rr.Points3D.columns(positions=ends[hit]).partition(hit.sum(axis=1)),
        )
        rec.log(
            "world/lidar/hits", rr.Points3D.from_fields(colors=_HIT_COLOR, radii=0.02), static=True
        )

        series = {
            "plots/action": (steps[:, 5:7], ["action[0] (v)", "action[1] (w)"]),
            "plots/velocity": (steps[:, 7:9], ["v [m/s]", "w [rad/s]"]),
            "plots/reward": (steps[:, 9:10], ["reward"]),
            "plots/collision_count": (steps[:, 10:11], ["collision count"]),
        }
        for entity, (values, names) in series.items():
            rec.log(entity, rr.SeriesLines(names=names), static=True)
            columns = rr.Scalars.columns(scalars=values.reshape(-1))
            rec.send_columns(
                entity, indexes=times, columns=columns.partition(np.full(n_steps, len(names)))
            )

        self._send_events(rec, t, sim_time, steps[:, 10].astype(int), flags)

    @staticmethod
    def _send_events(
        rec: rr.RecordingStream,
        t: np.ndarray,
        sim_time: np.ndarray,
        counts: np.ndarray,
        flags: np.ndarray,
    ) -> None:
        """One TextLog row per event, at the step it happened (several rows per step allowed)."""
        rows: list[tuple[int, str, str]] = []
        for i, (collision, local, exhausted, success, timeout, reset) in enumerate(flags):
            if collision:
                text = f"collision #{counts[i]}"
                if exhausted:
                    text += ": budget exhausted"
                elif local:
                    text += ": local termination"
                rows.append((i, text, "ERROR" if exhausted else "WARN"))
            if success:
                rows.append((i, "success: goal reached", "INFO"))
            if timeout:
                rows.append((i, "timeout: episode truncated", "WARN"))
            if reset:
                rows.append((i, "reset: global reset after this step", "INFO"))
        if not rows:
            return
        idx = np.array([r[0] for r in rows])
        rec.send_columns(
            "events",
            indexes=[
                rr.TimeColumn("step", sequence=t[idx]),
                rr.TimeColumn("sim_time", duration=sim_time[idx]),
            ],
            columns=rr.TextLog.columns(text=[r[1] for r in rows], level=[r[2] for r in rows]),
        )
