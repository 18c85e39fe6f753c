"""The torch LiDAR: hand-made geometry, and agreement with SAPIEN's CPU ray cast.

Oracle scan height: the LiDAR is a 2-D cast against the cross-sections of obstacles
that are vertical prisms, so every height inside the obstacles gives the same ranges.
The oracle casts at the midpoint between the top of the robot's base link (0.32 m) and
the top of the lowest obstacle or wall (0.5 m). There the ray starts at the robot centre
yet cannot hit the robot's own cylinder, with no offset to add back and no need to move
the robot; every hit is checked to be a layout actor, never the robot.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from tasks.lidar import SegmentPlanes, cast_rays

ENV_IDS = ("MCBNav-v0", "MCBNavUnseen-v0")

SQUARE = torch.tensor(
    [[-1.0, -1.0, 1.0, -1.0], [1.0, -1.0, 1.0, 1.0], [1.0, 1.0, -1.0, 1.0], [-1.0, 1.0, -1.0, -1.0]]
)
"""The CCW boundary of the square [-1, 1]^2 as segment rows."""


def cast(origins, angles, segments, valid=None, max_range=4.0):
    segments = torch.as_tensor(segments, dtype=torch.float32)
    if segments.dim() == 2:
        segments = segments[None]
    if valid is None:
        valid = torch.ones(segments.shape[:2], dtype=torch.bool)
    origins = torch.as_tensor(origins, dtype=torch.float32).reshape(-1, 2)
    angles = torch.as_tensor(angles, dtype=torch.float32).reshape(len(origins), -1)
    planes = SegmentPlanes.from_rows(segments, torch.as_tensor(valid))
    out = cast_rays(origins, angles, planes, max_range)
    assert out.shape == angles.shape and out.dtype == torch.float32
    assert torch.isfinite(out).all()
    return out


def test_square_from_centre_and_off_centre():
    angles = [0.0, math.pi / 2, math.pi, -math.pi / 2, math.pi / 4]
    centre = cast([0.0, 0.0], angles, SQUARE)
    torch.testing.assert_close(centre, torch.tensor([[1.0, 1.0, 1.0, 1.0, math.sqrt(2)]]))
    off = cast([0.5, 0.0], angles, SQUARE)
    expected = [0.5, 1.0, 1.5, 1.0, 0.5 * math.sqrt(2)]
    torch.testing.assert_close(off, torch.tensor([expected]))


def test_ranges_clip_at_max_range_and_misses_read_max_range():
    clipped = cast([0.0, 0.0], [0.0, math.pi / 4], SQUARE, max_range=1.2)
    torch.testing.assert_close(clipped, torch.tensor([[1.0, 1.2]]))
    # the only segment is behind the ray
    behind = cast([0.0, 0.0], [0.0], [[-1.0, -1.0, -1.0, 1.0]], max_range=3.0)
    assert behind.item() == 3.0


def test_parallel_collinear_and_zero_length_segments_never_hit():
    parallel = [[-1.0, 0.5, 1.0, 0.5]]
    assert cast([0.0, 0.0], [0.0], parallel).item() == 4.0
    assert cast([0.0, 0.0], [math.pi / 2], parallel).item() == pytest.approx(0.5)
    collinear = [[1.0, 0.0, 2.0, 0.0]]
    assert cast([0.0, 0.0], [0.0], collinear).item() == 4.0
    point = [[0.0, 0.0, 0.0, 0.0], [0.7, 0.0, 0.7, 0.0]]
    assert cast([0.0, 0.0], [0.0], point).item() == 4.0


def test_ray_grazing_a_closed_polygon_edge_hits_the_adjacent_edge():
    # the ray runs along the square's top edge: that edge is degenerate (parallel), but
    # the left edge's end point is hit, so the closed polygon still reads 1 m.
    assert cast([-2.0, 1.0], [0.0], SQUARE).item() == pytest.approx(1.0)


def test_padding_rows_never_hit_and_envs_are_independent():
    wall = [3.0, -3.0, 3.0, 3.0]  # env 1's only real segment: a wall at x = 3
    near = [0.2, -1.0, 0.2, 1.0]  # padding rows directly ahead, 0.2 m away
    segments = torch.tensor([SQUARE.tolist(), [wall, near, near, [0.0, 0.0, 0.0, 0.0]]])
    valid = torch.tensor([[True] * 4, [True, False, False, False]])
    origins, angles = [[0.0, 0.0], [0.0, 0.0]], [[0.0, math.pi], [0.0, math.pi]]
    out = cast(origins, angles, segments, valid)
    torch.testing.assert_close(out, torch.tensor([[1.0, 1.0], [3.0, 4.0]]))
    # the same rows marked valid do hit: the mask is what keeps them out
    valid[1] = True
    assert cast(origins, angles, segments, valid)[1, 0].item() == pytest.approx(0.2)


def oracle_ranges(env, xy: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """SAPIEN CPU ray casts from ``xy`` at ``angles``; misses read ``lidar_range``."""
    u = env.unwrapped
    top_of_base = u.agent.BASE_CLEARANCE + u.agent.footprint.height
    lowest_obstacle = min(o.height for o in u.layouts[0].all_obstacles)
    z = (top_of_base + lowest_obstacle) / 2
    assert top_of_base < z < lowest_obstacle
    out = np.full(len(angles), u.lidar_range)
    for i, a in enumerate(angles):
        hit = u.scene.px.raycast([xy[0], xy[1], z], [np.cos(a), np.sin(a), 0.0], u.lidar_range)
        if hit is not None:
            assert hit.component.entity.name.endswith("layout_0"), hit.component.entity.name
            out[i] = hit.distance
    return out


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("layout_seed", [0, 1])
def test_lidar_matches_sapien_raycast(nav, env_id, layout_seed):
    env = nav.make(env_id, layout_seed=layout_seed)
    obs, _ = env.reset(seed=layout_seed)
    u = env.unwrapped
    rng = np.random.default_rng(layout_seed)
    free = u.layouts[0].free_points(0.18, 0.0)  # down to touching distance of obstacles
    poses = [u.agent.pose2d[0].numpy()] + [
        np.r_[free[i], rng.uniform(-np.pi, np.pi)] for i in rng.choice(len(free), 6)
    ]
    hits = 0
    for k, (x, y, yaw) in enumerate(poses):
        if k == 0:
            lidar = obs[0, : u.num_beams].numpy()  # the observation itself
        else:
            nav.place(env, x, y, yaw)
            lidar = u.lidar()[0].numpy()
        expected = oracle_ranges(env, np.array([x, y]), yaw + u.beam_angles.numpy())
        hit = expected < u.lidar_range
        np.testing.assert_allclose(lidar[hit], expected[hit], atol=0.01, rtol=0)
        assert (lidar[~hit] >= u.lidar_range - 0.01).all()
        hits += hit.sum()
    assert hits > 0.5 * len(poses) * u.num_beams  # most beams hit something in a 5 m arena
