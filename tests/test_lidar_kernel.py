"""The two LiDAR evaluation orders agree bit for bit on batched random layouts."""

import numpy as np
import pytest
import torch

from tasks import lidar
from tasks.scenes import FAMILIES


def batch(num_envs: int, seed: int, num_beams: int = 36, distinct: int = 64):
    """Random origins and uniform beams in ``distinct`` layouts (tiled)."""
    rng = np.random.default_rng(seed)
    distinct = min(num_envs, distinct)
    layouts = [FAMILIES[("train", "unseen")[i % 2]](rng, 3.5) for i in range(distinct)]
    segs = [layouts[i % distinct].segments() for i in range(num_envs)]
    longest = max(len(s) for s in segs)
    segments = torch.zeros(num_envs, longest, 4)
    valid = torch.zeros(num_envs, longest, dtype=torch.bool)
    for i, s in enumerate(segs):
        segments[i, : len(s)] = torch.from_numpy(s)
        valid[i, : len(s)] = True
    origins = torch.from_numpy(rng.uniform(-3.4, 3.4, (num_envs, 2))).float()
    origins[0] = segments[0, 5, :2]  # exactly on a segment endpoint: the ill-conditioned case
    origins[-1] = 0.5 * (segments[-1, 7, :2] + segments[-1, 7, 2:])  # on a segment
    angles = torch.from_numpy(rng.uniform(-np.pi, np.pi, (num_envs, 1))).float()
    angles = angles + torch.arange(num_beams) * (2 * np.pi / num_beams)
    return origins, angles, segments, valid


def planes(segments, valid):
    return lidar.SegmentPlanes.from_rows(segments, valid)


def test_candidate_pairs_equal_the_dense_broadcast():
    for seed in range(3):
        origins, angles, segments, valid = batch(64, seed)
        args = origins, angles, planes(segments, valid)
        assert 64 * 36 * segments.shape[1] > lidar.DENSE_MAX_PAIRS  # cast_rays takes candidates
        dense = lidar.cast_rays_dense(*args, max_range=4.0)
        assert torch.equal(lidar.cast_rays(*args, max_range=4.0), dense)
        assert (dense < 4.0).float().mean() > 0.3  # a meaningful share of beams hit


@pytest.mark.parametrize(
    ("num_envs", "num_beams"), [(1, 1), (2, 360), (7, 2), (40, 7), (120, 36), (300, 13)]
)
@pytest.mark.parametrize("spacing", ["uniform", "arbitrary"])
def test_uniform_and_sorted_beams_equal_the_dense_broadcast(num_envs, num_beams, spacing):
    origins, angles, segments, valid = batch(num_envs, num_envs + num_beams, num_beams, 24)
    g = torch.Generator().manual_seed(num_envs)
    k = min(num_envs, 8)
    # on the lines through segments, between and beyond the ends, and 10 um off an endpoint
    along = torch.rand(k, 1, generator=g) * 2 - 0.5
    origins[:k] = segments[:k, 3, :2] + along * (segments[:k, 3, 2:] - segments[:k, 3, :2])
    origins[k // 2] = segments[k // 2, 2, 2:] + 1e-5
    if spacing == "uniform":  # headings of many turns: the beams wrap around 2 pi
        angles = angles + 2 * np.pi * torch.randint(-8, 8, (num_envs, 1), generator=g)
        assert lidar._uniform_heading(angles) is not None
    else:
        angles = (torch.rand(num_envs, num_beams, generator=g) * 4 - 2) * np.pi
        assert lidar._uniform_heading(angles) is None or num_beams == 1
    dense = lidar.cast_rays_dense(origins, angles, planes(segments, valid), 4.0)
    candidates = lidar._cast_rays_candidates(origins, angles, planes(segments, valid), 4.0)
    assert torch.equal(candidates, dense)


def test_slightly_irregular_beams_take_the_sorted_path():
    angles = batch(2, 0)[1]
    assert lidar._uniform_heading(angles) is not None
    angles[1, 3] += 10 * lidar.UNIFORM_TOLERANCE
    assert lidar._uniform_heading(angles) is None


def test_repeat_index_is_repeat_interleave():
    count = torch.tensor([0, 3, 0, 0, 1, 2, 0], dtype=torch.int32)
    expected = torch.repeat_interleave(count)
    assert torch.equal(lidar._repeat_index(count, count.cumsum(0, dtype=torch.int32)), expected)


def test_rays_aimed_at_a_corner_never_pass_through_the_obstacle():
    """A ray through a vertex shared by two edges hits it in both orders, however float32
    rounds the hit parameter along either edge (3 of these 400 rays at the square used to
    pass through it and read its far side)."""
    from tasks.geometry import box_polygon

    rng = np.random.default_rng(1)
    for poly in (box_polygon(0.0, 0.0, 1.0, 1.0), box_polygon(0.3, 0.2, 0.7, 0.4, 0.37)):
        rows = torch.from_numpy(np.hstack([poly, np.roll(poly, -1, 0)])).float()
        tiled = planes(rows.repeat(400, 1, 1), torch.ones(400, len(rows), dtype=torch.bool))
        vertices = np.repeat(poly, 100, axis=0)
        inward = poly.mean(0) + rng.uniform(-0.1, 0.1, vertices.shape) - vertices
        inward /= np.linalg.norm(inward, axis=1, keepdims=True)
        origins = vertices - inward * rng.uniform(0.3, 3.0, (len(vertices), 1))
        to_vertex = vertices - origins
        angles = np.arctan2(to_vertex[:, 1], to_vertex[:, 0])[:, None] + np.arange(4) * np.pi / 2
        args = torch.from_numpy(origins).float(), torch.from_numpy(angles).float(), tiled
        assert len(origins) * 4 * len(rows) <= lidar.DENSE_MAX_PAIRS
        dense = lidar.cast_rays_dense(*args, max_range=10.0)[:, 0]
        candidates = lidar._cast_rays_candidates(*args, max_range=10.0)[:, 0]
        expected = torch.from_numpy(np.linalg.norm(to_vertex, axis=1)).float()
        torch.testing.assert_close(dense, expected, rtol=0, atol=1e-4)
        assert torch.equal(candidates, dense)


def test_non_finite_origins_give_nan_rows_in_large_batches():
    origins, angles, segments, valid = batch(64, 5)
    origins[3, 0], origins[9, 1] = float("nan"), float("inf")
    args = origins, angles, planes(segments, valid)
    ranges = lidar.cast_rays(*args, max_range=4.0)
    assert ranges[[3, 9]].isnan().all() and not ranges[:3].isnan().any()
    assert torch.equal(ranges[:3], lidar.cast_rays_dense(*args, max_range=4.0)[:3])
