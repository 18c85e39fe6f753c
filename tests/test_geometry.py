"""Layout geometry: prisms, segments, free points, convex hulls."""

import numpy as np
import pytest

from tasks.geometry import (
    Layout,
    Obstacle,
    box_polygon,
    convex_hull_2d,
    point_clearance,
    points_in_convex,
    prism_mesh,
)


def test_prism_mesh_is_watertight_and_outward():
    square = box_polygon(0.5, 0.5, 0.5, 0.5)
    mesh = prism_mesh(square, 2.0)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume == pytest.approx(2.0)  # positive volume: faces point outwards
    assert np.allclose(mesh.bounds, [[0, 0, 0], [1, 1, 2]])


def test_convex_hull_is_ccw_and_drops_interior_points():
    pts = np.array([[0, 0], [2, 0], [2, 2], [0, 2], [1, 1], [1, 0.5]], float)
    hull = convex_hull_2d(pts)
    assert len(hull) == 4
    x, y = hull[:, 0], hull[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) == pytest.approx(4.0)


def test_points_in_convex_and_clearance():
    square = box_polygon(0.0, 0.0, 1.0, 1.0)
    inside = points_in_convex(np.array([[0.0, 0.0], [0.99, 0.0], [1.01, 0.0]]), square)
    assert inside.tolist() == [True, True, False]
    segments = Layout(5.0, [Obstacle([square])]).segments()
    assert point_clearance(np.array([[3.0, 0.0]]), segments)[0] == pytest.approx(2.0)


def test_free_points_avoid_obstacles_and_keep_the_margin():
    layout = Layout(1.5, [Obstacle([box_polygon(0.0, 0.0, 0.4, 0.4)])])
    free = layout.free_points(robot_radius=0.18, spawn_margin=0.1)
    assert len(free) > 0
    assert point_clearance(free, layout.segments()).min() >= 0.28 - 1e-6
    assert not points_in_convex(free, box_polygon(0.0, 0.0, 0.4, 0.4)).any()


def test_free_points_keep_only_the_largest_connected_region():
    # a wall with no opening splits the arena into a big and a small region
    wall = Obstacle([box_polygon(0.8, 0.0, 0.05, 1.5)])
    free = Layout(1.5, [wall]).free_points(robot_radius=0.18, spawn_margin=0.05)
    assert (free[:, 0] < 0.8).all()
