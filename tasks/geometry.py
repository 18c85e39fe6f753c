"""Obstacle geometry: the one source of truth for meshes, physics shapes, LiDAR and overlap.

A layout is a list of obstacles; each obstacle is a set of convex 2-D polygons
(counter-clockwise, metres, world frame) extruded from the floor to a height. Concave
shapes (L, U, blobs) are unions of convex pieces, which keeps the physics shapes exact
convex meshes and needs no decomposition at load time. From a layout come

- :func:`prism_mesh`: a watertight trimesh prism per convex piece (physics and rerun),
- :meth:`Layout.segments`: the boundary edges as ``[S, 4]`` rows ``(x0, y0, x1, y1)``
  for the batched LiDAR and the geometric footprint overlap (:mod:`tasks.lidar`),
- :meth:`Layout.free_points`: collision-free, mutually reachable sample points for
  start poses and goals, and :func:`has_distant_partner`, which of them have a goal far
  enough away.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh
from scipy import ndimage


@dataclass
class Obstacle:
    """A union of convex polygons extruded to ``height``; ``kind`` names its family shape."""

    polygons: list[np.ndarray]
    height: float = 0.5
    kind: str = "box"


@dataclass
class Layout:
    """A walled square arena (interior ``[-half_size, half_size]^2``) with obstacles."""

    half_size: float
    obstacles: list[Obstacle] = field(default_factory=list)
    wall_thickness: float = 0.1
    wall_height: float = 0.5

    @property
    def walls(self) -> list[Obstacle]:
        """The four arena walls, as box obstacles just outside the interior."""
        h, t = self.half_size, self.wall_thickness
        return [
            Obstacle([box_polygon(0.0, side * (h + t / 2), h + t, t / 2)], self.wall_height, "wall")
            for side in (-1, 1)
        ] + [
            Obstacle([box_polygon(side * (h + t / 2), 0.0, t / 2, h + t)], self.wall_height, "wall")
            for side in (-1, 1)
        ]

    @property
    def all_obstacles(self) -> list[Obstacle]:
        return self.walls + self.obstacles

    def polygons(self) -> list[np.ndarray]:
        return [p for o in self.all_obstacles for p in o.polygons]

    def segments(self) -> np.ndarray:
        """All polygon edges as a float32 ``[S, 4]`` array of ``(x0, y0, x1, y1)``."""
        return polygon_edges(self.polygons()).astype(np.float32)

    def free_points(
        self, robot_radius: float, spawn_margin: float, resolution: float = 0.05
    ) -> np.ndarray:
        """Grid points where a disk of ``robot_radius + spawn_margin`` fits, all in one
        connected free region (so every start can reach every goal), as ``[F, 2]``.

        Connectivity is computed for a disk of ``robot_radius`` plus 1 cm, so a narrow
        passage slightly wider than the robot still connects the regions it joins.

        Only the thresholds matter, so a grid point's clearance is computed exactly (as
        :func:`point_clearance` does) only against the segments within reach of the higher
        threshold (plus one cell) and counts as infinite where none is; points inside an
        obstacle are marked only where their clearance passes the lower threshold (elsewhere
        the mark changes nothing). The result equals the dense computation over all points
        and segments, at a few percent of its cost.
        """
        n = int(round(2 * self.half_size / resolution))
        axis = -self.half_size + resolution * (np.arange(n) + 0.5)
        grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)
        passable_at, keep_at = robot_radius + 0.01, robot_radius + spawn_margin
        reach = max(passable_at, keep_at)

        def window(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """Index ranges [start, stop) of the axis values in [lo, hi], one cell wider."""
            start = np.floor((lo + self.half_size) / resolution - 0.5).astype(int) - 1
            stop = np.ceil((hi + self.half_size) / resolution - 0.5).astype(int) + 2
            return np.clip(start, 0, n), np.clip(stop, 0, n)

        segments = self.segments()
        xs, ys = segments[:, 0::2], segments[:, 1::2]
        x0, x1 = window(xs.min(1) - reach, xs.max(1) + reach)
        y0, y1 = window(ys.min(1) - reach, ys.max(1) + reach)
        cols = y1 - y0
        counts = (x1 - x0) * cols  # grid cells in each segment's reach box
        seg = np.repeat(np.arange(len(segments)), counts)
        local = np.arange(len(seg)) - (np.cumsum(counts) - counts)[seg]
        row, col = x0[seg] + local // cols[seg], y0[seg] + local % cols[seg]
        # float64 copies of the float32 rows: the arithmetic point_clearance's promotion does
        a, ab, length2 = (v.T.astype(np.float64)[..., seg] for v in _spans(segments))
        distance = _segment_distance(np.stack([axis[row], axis[col]]), a, ab, length2)
        clearance = np.full(len(grid), np.inf)
        np.minimum.at(clearance, row * n + col, distance)
        for poly in self.polygons():
            (i0, j0), (i1, j1) = window(poly.min(axis=0), poly.max(axis=0))
            box = (np.arange(i0, i1)[:, None] * n + np.arange(j0, j1)[None]).ravel()
            box = box[clearance[box] >= passable_at]
            if len(box):
                clearance[box[points_in_convex(grid[box], poly)]] = -1.0
        passable = (clearance >= passable_at).reshape(n, n)
        labels, count = ndimage.label(passable)
        if count == 0:
            return np.zeros((0, 2), dtype=np.float32)
        largest = np.argmax(np.bincount(labels.ravel())[1:]) + 1
        keep = (labels.ravel() == largest) & (clearance >= keep_at)
        return grid[keep].astype(np.float32)


def has_partner_between(points: np.ndarray, near: float, far: float) -> np.ndarray:
    """``[F]`` whether another of ``points`` [F, 2] lies between ``near`` and ``far`` away
    (both included), by the all-pairs test (``F`` is at most a few thousand spawn points)."""
    distance = np.linalg.norm(points[:, None] - points[None], axis=-1)
    np.fill_diagonal(distance, np.nan)  # a point is not its own partner
    return ((distance >= near) & (distance <= far)).any(axis=1)


def polygon_edges(polygons: list[np.ndarray]) -> np.ndarray:
    """The edges of closed polygons ``[V_i, 2]`` as one ``[S, 4]`` array of ``(x0, y0, x1,
    y1)`` rows, in the polygons' dtype."""
    return np.concatenate([np.hstack([p, np.roll(p, -1, axis=0)]) for p in polygons])


def has_distant_partner(points: np.ndarray, distance: float, directions: int = 64) -> np.ndarray:
    """``[F]`` whether another of ``points`` [F, 2] lies at least ``distance`` away, equal to
    the all-pairs test ``norm(points[:, None] - points[None]).max(1) >= distance``.

    The farthest point from any point is extreme in some direction, so the points extreme
    in one of ``directions`` directions settle almost every row; the rows they leave below
    ``distance`` are tested against all points.
    """
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    angles = 2 * np.pi * np.arange(directions) / directions
    extreme = np.unique((points @ np.stack([np.cos(angles), np.sin(angles)])).argmax(axis=0))
    partner = _farthest(points, points[extreme]) >= distance
    rest = np.flatnonzero(~partner)
    partner[rest] = _farthest(points[rest], points) >= distance
    return partner


def _farthest(points: np.ndarray, others: np.ndarray) -> np.ndarray:
    """Distance ``[P]`` from each of ``points`` [P, 2] to the farthest of ``others`` [O, 2]."""
    return np.linalg.norm(points[:, None] - others[None], axis=-1).max(axis=1, initial=0.0)


def box_polygon(cx: float, cy: float, hx: float, hy: float, yaw: float = 0.0) -> np.ndarray:
    """A rectangle centred at ``(cx, cy)`` with half extents ``(hx, hy)``, rotated by ``yaw``."""
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return transform_polygon(corners, cx, cy, yaw)


def regular_polygon(cx: float, cy: float, radius: float, sides: int = 16) -> np.ndarray:
    """A regular polygon (a cylinder's cross-section for large ``sides``)."""
    angles = 2 * np.pi * np.arange(sides) / sides
    return np.stack([cx + radius * np.cos(angles), cy + radius * np.sin(angles)], axis=1)


def transform_polygon(local: np.ndarray, cx: float, cy: float, yaw: float) -> np.ndarray:
    """Rotate local vertices by ``yaw`` and translate them to ``(cx, cy)``."""
    c, s = np.cos(yaw), np.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.array([cx, cy])


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull of 2-D points (monotone chain)."""
    pts = np.unique(np.round(points, 9), axis=0)

    def half(seq: np.ndarray) -> list[np.ndarray]:
        out: list[np.ndarray] = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-1] - out[-2], p - out[-2]) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def points_in_convex(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Boolean mask of ``points`` [P, 2] strictly inside the CCW convex polygon ``poly``."""
    edge = np.roll(poly, -1, axis=0) - poly
    rel = points[:, None, :] - poly[None, :, :]
    cross = edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]
    return (cross > 0).all(axis=1)


def point_clearance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance from each point [P, 2] to the nearest segment of ``segments`` [S, 4]."""
    a, ab, length2 = (v.T[..., None, :] for v in _spans(segments))
    return _segment_distance(points.T[..., None], a, ab, length2).min(axis=1)


def _spans(segments: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start ``a`` [S, 2], direction ``ab`` [S, 2] and squared length (at least 1e-12) [S]
    of segment rows [S, 4], in their own dtype."""
    a = segments[:, :2]
    ab = segments[:, 2:] - a
    return a, ab, np.maximum((ab * ab).sum(-1), 1e-12)


def _segment_distance(
    points: np.ndarray, a: np.ndarray, ab: np.ndarray, length2: np.ndarray
) -> np.ndarray:
    """Distance from ``points`` [2, ...] to the segments from ``a`` along ``ab`` [2, ...]
    (x and y first; ``length2`` [...] the squared lengths; broadcast), by the clamped
    projection, in the operations of ``np.linalg.norm`` over a last axis of x and y."""
    (px, py), (ax, ay), (ux, uy) = points, a, ab
    t = np.clip(((px - ax) * ux + (py - ay) * uy) / length2, 0, 1)
    dx, dy = px - (ax + t * ux), py - (ay + t * uy)
    return np.sqrt(dx * dx + dy * dy)


def prism_mesh(polygon: np.ndarray, height: float) -> trimesh.Trimesh:
    """Watertight extrusion of a CCW convex polygon from z=0 to z=height."""
    n = len(polygon)
    vertices = np.vstack([np.c_[polygon, np.zeros(n)], np.c_[polygon, np.full(n, height)]])
    idx = np.arange(n)
    nxt = (idx + 1) % n
    sides = np.concatenate([np.c_[idx, nxt, nxt + n], np.c_[idx, nxt + n, idx + n]])
    fan = np.arange(1, n - 1)
    bottom = np.c_[np.zeros(n - 2, dtype=int), fan + 1, fan]
    top = np.c_[np.full(n - 2, n), fan + n, fan + 1 + n]
    return trimesh.Trimesh(vertices, np.concatenate([sides, bottom, top]), process=False)
