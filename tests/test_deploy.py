"""The deployment adapter: laser scans of an env's scene give the env's own observation."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mcb_maniskill.config import TrainConfig
from mcb_maniskill.deploy import resample_scan, scan_to_obs
from mcb_maniskill.export import deployment_metadata
from mcb_maniskill.scan_sim import goal_in_base_frame, simulate_scan

BEAMS = 36


@pytest.fixture(scope="module")
def scene(nav):
    """An env after a few steps (non-zero v and w), its observation and its metadata."""
    env = nav.make()
    env.reset(seed=2)
    for _ in range(3):
        obs, *_ = env.step(torch.tensor([[0.5, 0.8]]))
    meta = deployment_metadata(env, TrainConfig(), "onnx", None)
    return env, obs[0].numpy(), meta


def adapt(env, meta, angle_min, count, range_max=8.0, increment=None, blank=()):
    increment = 2 * np.pi / count if increment is None else increment
    ranges = simulate_scan(env, angle_min, increment, count, range_max)
    ranges[list(blank)] = np.nan
    v, w = env.unwrapped.agent.body_velocity(env.unwrapped.agent.pose2d[:, 2])[0].tolist()
    obs = scan_to_obs(ranges, angle_min, increment, range_max, goal_in_base_frame(env), v, w, meta)
    return obs, ranges


def test_a_scan_of_the_policy_beams_gives_the_env_observation(scene):
    """One ray per beam, in ROS order (from -pi) and with another sensor range: the env's
    observation, entry for entry (up to float32 ray angles)."""
    env, expected, meta = scene
    assert np.abs(expected[-2:]).min() > 0.01  # v and w are checked, not zeros
    for range_max in (4.0, 30.0):
        obs, _ = adapt(env, meta, -np.pi, BEAMS, range_max)
        assert obs.dtype == np.float32 and obs.shape == expected.shape
        np.testing.assert_allclose(obs, expected, atol=1e-3, rtol=0)


def test_a_dense_scan_gives_the_sector_minimum(scene):
    """1,440 rays (10 NaN): each beam is the minimum over the rays of its sector, so at
    most the env's ray at the sector centre and at least the minimum of a wider sector."""
    env, expected, meta = scene
    obs, ranges = adapt(env, meta, -np.pi, 1440, blank=range(0, 1440, 144))
    ranges = np.clip(np.nan_to_num(ranges, nan=4.0, posinf=4.0), 0, 4.0)
    rays = -np.pi + 2 * np.pi / 1440 * np.arange(1440)
    half = np.pi / BEAMS
    for k, beam in enumerate(obs[:BEAMS]):
        offset = np.abs(np.angle(np.exp(1j * (rays - k * 2 * half))))
        assert ranges[offset <= half + 1e-9].min() - 1e-6 <= beam <= expected[k] + 1e-3
        assert beam <= ranges[offset < half - 1e-9].min() + 1e-6
    assert (obs[:BEAMS] < expected[:BEAMS] - 0.01).any()  # the minimum is taken
    np.testing.assert_allclose(obs[BEAMS:], expected[BEAMS:], atol=1e-5, rtol=0)


def test_partial_and_sparse_scans_fill_every_beam():
    angles = np.arange(BEAMS) * 2 * np.pi / BEAMS
    # a 270-degree scanner: the rear beams take the nearest edge ray
    fov = np.linspace(1.0, 2.0, 541)
    beams = resample_scan(fov, -0.75 * np.pi, 1.5 * np.pi / 540, 10.0, angles, 4.0)
    assert beams[0] == pytest.approx(1.0 + 130 / 270, abs=0.002)  # the ray at -5 degrees
    assert beams[17] == pytest.approx(2.0) and beams[19] == pytest.approx(1.0)
    # 18 rays for 36 beams, clockwise (negative increment), ROS -inf (too close) and inf
    sparse = np.linspace(0.5, 2.2, 18)
    sparse[3], sparse[5] = -np.inf, np.inf
    beams = resample_scan(sparse, 0.0, -2 * np.pi / 18, 3.0, angles, 4.0)
    assert beams[0] == 0.5 and beams[-2] == pytest.approx(sparse[1])
    assert beams[-6] == 0.0 and beams[-10] == 3.0  # range_max below the policy's range


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(ranges=np.zeros((2, 3))), "non-empty 1-D"),
        (dict(angle_increment=0.0), "non-zero angle_increment"),
        (dict(range_max=0.0), "range_max"),
        (dict(goal_xy_robot_frame=np.zeros(3)), r"shape \(2,\)"),
    ],
)
def test_bad_scans_fail_clearly(scene, kwargs, message):
    args = dict(
        ranges=np.ones(10),
        angle_min=0.0,
        angle_increment=0.1,
        range_max=5.0,
        goal_xy_robot_frame=np.zeros(2),
        v=0.0,
        w=0.0,
        meta=scene[2],
    )
    with pytest.raises(ValueError, match=message):
        scan_to_obs(**{**args, **kwargs})
