"""The two LiDAR evaluation orders agree bit for bit on batched random layouts."""

import numpy as np
import torch

from tasks import lidar
from tasks.scenes import FAMILIES


def batch(num_envs: int, seed: int):
    rng = np.random.default_rng(seed)
    layouts = [FAMILIES[("train", "unseen")[i % 2]](rng, 3.5) for i in range(num_envs)]
    segs = [lay.segments() for lay in layouts]
    longest = max(len(s) for s in segs)
    segments = torch.zeros(num_envs, longest, 4)
    valid = torch.zeros(num_envs, longest, dtype=torch.bool)
    for i, s in enumerate(segs):
        segments[i, : len(s)] = torch.from_numpy(s)
        valid[i, : len(s)] = True
    origins = torch.from_numpy(rng.uniform(-3.4, 3.4, (num_envs, 2))).float()
    origins[0] = segments[0, 5, :2]  # exactly on a segment endpoint: the ill-conditioned case
    origins[1] = 0.5 * (segments[1, 7, :2] + segments[1, 7, 2:])  # on a segment
    angles = torch.from_numpy(rng.uniform(-np.pi, np.pi, (num_envs, 1))).float()
    angles = angles + torch.arange(36) * (2 * np.pi / 36)
    return origins, angles, segments, valid


def test_candidate_pairs_equal_the_dense_broadcast():
    for seed in range(3):
        args = batch(64, seed)
        assert 64 * 36 * args[2].shape[1] > lidar.DENSE_MAX_PAIRS  # cast_rays takes candidates
        dense = lidar.cast_rays_dense(*args, max_range=4.0)
        assert torch.equal(lidar.cast_rays(*args, max_range=4.0), dense)
        assert (dense < 4.0).float().mean() > 0.3  # a meaningful share of beams hit
