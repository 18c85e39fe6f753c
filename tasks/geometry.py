"""Obstacle geometry: the one source of truth for meshes, physics shapes, LiDAR and overlap.

A layout is a list of obstacles; each obstacle is a set of convex 2-D polygons
(counter-clockwise, metres, world frame) extruded from the floor to a height. Concave
shapes (L, U, blobs) are unions of convex pieces, which keeps the physics shapes exact
convex meshes and needs no decomposition at load time. From a layout come

- :func:`prism_mesh`: a watertight trimesh prism per convex piece (physics and rerun),
- :meth:`Layout.segments`: the boundary edges as ``[S, 4]`` rows ``(x0, y0, x1, y1)``
  for the batched LiDAR and the geometric footprint overlap (:mod:`tasks.lidar`),
- :meth:`Layout.free_points`: collision-free, mutually reachable sample points for
  start poses and goals.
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
        rows = [np.hstack([p, np.roll(p, -1, axis=0)]) for p in self.polygons()]
        return np.concatenate(rows).astype(np.float32)

    def free_points(
        self, robot_radius: float, spawn_margin: float, resolution: float = 0.05
    ) -> np.ndarray:
        """Grid points where a disk of ``robot_radius + spawn_margin`` fits, all in one
        connected free region (so every start can reach every goal), as ``[F, 2]``.

        Connectivity is computed for a disk of ``robot_radius`` plus 1 cm, so a narrow
        passage slightly wider than the robot still connects the regions it joins.
        """
        n = int(round(2 * self.half_size / resolution))
        axis = -self.half_size + resolution * (np.arange(n) + 0.5)
        grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)
        clearance = point_clearance(grid, self.segments())
        inside = np.zeros(len(grid), dtype=bool)
        for poly in self.polygons():
            inside |= points_in_convex(grid, poly)
        clearance[inside] = -1.0
        passable = (clearance >= robot_radius + 0.01).reshape(n, n)
        labels, count = ndimage.label(passable)
        if count == 0:
            return np.zeros((0, 2), dtype=np.float32)
        largest = np.argmax(np.bincount(labels.ravel())[1:]) + 1
        keep = (labels.ravel() == largest) & (clearance >= robot_radius + spawn_margin)
        return grid[keep].astype(np.float32)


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
    a, b = segments[None, :, :2], segments[None, :, 2:]
    ab = b - a
    t = np.clip(
        ((points[:, None, :] - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0, 1
    )
    closest = a + t[..., None] * ab
    return np.linalg.norm(points[:, None, :] - closest, axis=-1).min(axis=1)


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
