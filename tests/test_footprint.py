"""Footprints: the exact rectangle gap against brute force, and a rectangular base in the
task, whose physics contacts agree with its geometric overlap."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from agents import BoxFootprint, DiskFootprint
from tasks.geometry import point_clearance

BOX = BoxFootprint(length=0.40, width=0.30)


def brute_force_gap(box: BoxFootprint, xy, yaw, segments: np.ndarray) -> float:
    """The rectangle's signed distance field, sampled densely along every segment."""
    t = np.linspace(0.0, 1.0, 4001)[:, None]
    c, s = np.cos(yaw), np.sin(yaw)
    best = np.inf
    for x0, y0, x1, y1 in segments:
        p = np.array([x0, y0]) + t * np.array([x1 - x0, y1 - y0]) - xy
        body = np.column_stack([c * p[:, 0] + s * p[:, 1], c * p[:, 1] - s * p[:, 0]])
        q = np.abs(body) - [box.length / 2, box.width / 2]
        sdf = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)
        best = min(best, sdf.min())
    return best


def test_box_gap_is_exact_inside_and_outside():
    rng = np.random.default_rng(0)
    n, s = 200, 3
    xy = rng.uniform(-0.3, 0.3, (n, 2))
    yaw = rng.uniform(-np.pi, np.pi, n)
    segments = rng.uniform(-0.6, 0.6, (n, s, 4))
    valid = np.ones((n, s), dtype=bool)
    valid[::7, 0] = False
    gap = BOX.gap(*map(torch.as_tensor, (xy, yaw, segments, valid))).numpy()
    expected = [brute_force_gap(BOX, xy[i], yaw[i], segments[i][valid[i]]) for i in range(n)]
    assert (gap < 0).sum() > 20 and (gap > 0).sum() > 20  # both regimes are exercised
    np.testing.assert_allclose(gap, expected, atol=2e-4)


def test_axis_aligned_cases():
    wall = torch.tensor([[[1.0, -5.0, 1.0, 5.0]]])  # the line x = 1
    valid = torch.ones(1, 1, dtype=torch.bool)
    at = torch.zeros(1, 2)
    assert BOX.gap(at, torch.zeros(1), wall, valid).item() == pytest.approx(0.8)
    assert BOX.gap(at, torch.tensor([np.pi / 2]), wall, valid).item() == pytest.approx(0.85)
    inside = torch.tensor([[0.9, 0.0]])  # the wall crosses the box 0.1 m behind its nose
    assert BOX.gap(inside, torch.zeros(1), wall, valid).item() == pytest.approx(-0.1)
    assert BOX.bounding_radius == pytest.approx(0.25)


@pytest.mark.parametrize("footprint", [BOX, DiskFootprint(radius=0.18)])
def test_outline_is_closed_and_touches_the_bounding_circle(footprint):
    outline = footprint.outline()
    np.testing.assert_allclose(outline[0], outline[-1], atol=1e-12)
    assert np.linalg.norm(outline, axis=1).max() == pytest.approx(footprint.bounding_radius)


def boundary_clearance(box: BoxFootprint, pose: np.ndarray, segments: np.ndarray) -> float:
    """Distance from densely sampled points of the rectangle's edges to the layout."""
    corners = box.outline()
    t = np.linspace(0.0, 1.0, 100, endpoint=False)[:, None]
    body = np.concatenate([a + t * (b - a) for a, b in zip(corners[:-1], corners[1:], strict=True)])
    c, s = np.cos(pose[2]), np.sin(pose[2])
    world = body @ np.array([[c, s], [-s, c]]) + pose[:2]
    return float(point_clearance(world, segments).min())


def test_rect_base_contacts_agree_with_its_geometric_overlap(nav):
    env = nav.make(robot_uids="rect_base", collision_budget=100)
    u = env.unwrapped
    assert u.agent.footprint == BOX
    env.reset(seed=0)
    gen = torch.Generator().manual_seed(0)
    rows = []
    for i in range(200):
        action = torch.rand(1, 2, generator=gen) * 2 - 1
        action[:, 0] = 1.0  # full speed ahead: walls and obstacles are met often
        _, _, terminated, truncated, info = env.step(action)
        gap, force = u.footprint_gap().item(), u.agent.contact_force().item()
        rows.append((gap, force, info["collision"].item()))
        if gap > 0.0:
            clearance = boundary_clearance(BOX, u.agent.pose2d[0].numpy(), u.layouts[0].segments())
            assert gap == pytest.approx(clearance, abs=2e-3)
        if terminated or truncated:
            env.reset(seed=100 + i)
    gap, force, collision = map(np.array, zip(*rows, strict=True))
    collision = collision.astype(bool)
    assert collision.sum() >= 3 and (~collision).sum() >= 20
    assert (gap[collision] <= 0.01).all()
    far = gap > 0.02
    assert far.sum() >= 20 and (force[far] == 0).all() and not collision[far].any()
