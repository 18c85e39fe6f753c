"""What an episode recording holds: its rerun entities, their colours, the default blueprint.

Obstacles (:class:`ObstaclePrisms`) become meshes (:func:`obstacle_mesh`), and
:func:`send_episode` turns the arrays that :class:`~mcb_maniskill.recording.EpisodeRecorder`
buffered into rerun data (static data with ``log(static=True)``, per-step data with
``send_columns``). Its input is trusted: the recorder has checked the shapes.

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

:func:`default_blueprint` (3-D view, time-series plots, event log) is the layout the recorder
stores in each file.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import trimesh

from tasks.geometry import prism_mesh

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


def obstacle_mesh(obstacle: ObstaclePrisms) -> rr.Mesh3D:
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


@dataclass(frozen=True, eq=False)
class EpisodeScene:
    """The static part of an episode: obstacle meshes, goal, footprint and LiDAR geometry.

    ``meshes`` holds one :func:`obstacle_mesh` per obstacle; ``robot_outline`` is a closed
    ``[P, 2]`` body-frame outline [m]; ``goal`` ``[2]`` and ``goal_radius`` [m] the goal
    circle; ``beam_angles`` ``[m]`` body-frame angles [rad]; ranges at or beyond
    ``max_range`` [m] count as no hit; ``lidar_height`` is the drawn scan plane's z [m].
    """

    meshes: list[rr.Mesh3D]
    robot_outline: np.ndarray
    goal: np.ndarray
    goal_radius: float
    beam_angles: np.ndarray
    max_range: float
    lidar_height: float


def _send_static(rec: rr.RecordingStream, scene: EpisodeScene) -> None:
    """Obstacles, goal, robot footprint: logged once, static."""
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for i, mesh in enumerate(scene.meshes):
        rec.log(f"world/obstacles/{i:02d}", mesh, static=True)
    gx, gy = scene.goal
    rec.log(
        "world/goal",
        rr.LineStrips3D([_circle(gx, gy, scene.goal_radius, 0.0)], colors=_GOAL_COLOR),
        rr.Points3D([[gx, gy, 0.0]], colors=_GOAL_COLOR, radii=0.03),
        static=True,
    )
    z = scene.lidar_height
    outline = np.column_stack([scene.robot_outline, np.full(len(scene.robot_outline), z)])
    nose = scene.robot_outline[:, 0].max()
    rec.log(
        "world/robot/footprint",
        rr.LineStrips3D([outline, [[0.0, 0.0, z], [nose, 0.0, z]]], colors=_ROBOT_COLOR),
        rr.Points3D([[0.0, 0.0, z]], colors=_ROBOT_COLOR, radii=0.02),
        static=True,
    )


def send_episode(
    rec: rr.RecordingStream,
    scene: EpisodeScene,
    steps: np.ndarray,
    ranges: np.ndarray,
    flags: np.ndarray,
) -> None:
    """Send one whole episode to ``rec``: the static scene, the per-step columns and the events.

    Per-step data goes with ``send_columns``; the trail is static data of the whole path.

    Args:
        steps: ``[T, 11]`` rows ``t, sim_time, x, y, yaw, action[0], action[1], v, w, reward,
            collision_count``.
        ranges: ``[T, m]`` LiDAR ranges [m].
        flags: ``[T, 6]`` bools ``collision, local_termination, budget_exhausted, success,
            timeout, reset``.
    """
    _send_static(rec, scene)
    t, sim_time = steps[:, 0].astype(np.int64), steps[:, 1]
    x, y, yaw = steps[:, 2], steps[:, 3], steps[:, 4]
    n_steps, n_beams = ranges.shape
    times = [rr.TimeColumn("step", sequence=t), rr.TimeColumn("sim_time", duration=sim_time)]
    z = scene.lidar_height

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
    rec.log("world/trail/steps", rr.Points3D(path, colors=_TRAIL_COLOR, radii=0.01), static=True)
    collided = flags[:, 0]
    if collided.any():
        rec.log(
            "world/trail/collisions",
            rr.Points3D(path[collided], colors=_COLLISION_COLOR, radii=0.05),
            static=True,
        )

    angle = yaw[:, None] + scene.beam_angles[None, :]
    reach = np.minimum(ranges, scene.max_range)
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
    hit = ranges < scene.max_range
    rec.send_columns(
        "world/lidar/hits",
        indexes=times,
        columns=rr.Points3D.columns(positions=ends[hit]).partition(hit.sum(axis=1)),
    )
    rec.log("world/lidar/hits", rr.Points3D.from_fields(colors=_HIT_COLOR, radii=0.02), static=True)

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

    _send_events(rec, t, sim_time, steps[:, 10].astype(int), flags)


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
