"""The observation and info contract (docs/architecture.md), over a random rollout."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from mcb_maniskill.config import ENV_IDS

INFO_DTYPES = {
    "success": (torch.bool,),
    "collision": (torch.bool,),
    "local_termination": (torch.bool,),
    "budget_exhausted": (torch.bool,),
    "fail": (torch.bool,),
    "collision_count": (torch.int32, torch.int64),
    "heading": (torch.float32,),
}
PI = float(np.float32(math.pi))  # the largest |angle| a float32 wrap can return


def check_obs(env, obs: torch.Tensor) -> None:
    """Shape, dtype, device and value ranges, and the goal terms against the pose."""
    u = env.unwrapped
    m = u.num_beams
    assert obs.shape == (1, m + 4) and obs.dtype == torch.float32
    assert obs.device == u.device and torch.isfinite(obs).all()
    lidar, distance, bearing = obs[0, :m], obs[0, m], obs[0, m + 1]
    assert (lidar >= 0).all() and (lidar <= u.lidar_range).all()
    x, y, yaw = u.agent.pose2d[0].tolist()
    gx, gy = u.goal[0].tolist()
    assert distance.item() == pytest.approx(math.hypot(gx - x, gy - y), abs=1e-4)
    assert -PI <= bearing.item() <= PI
    expected = math.remainder(math.atan2(gy - y, gx - x) - yaw, 2 * math.pi)
    assert math.cos(bearing.item() - expected) == pytest.approx(1.0, abs=1e-6)


def check_info(info: dict, pose: torch.Tensor) -> None:
    for key, dtypes in INFO_DTYPES.items():
        assert info[key].shape == (1,), key
        assert info[key].dtype in dtypes, (key, info[key].dtype)
    heading = info["heading"].item()
    assert -PI <= heading <= PI
    assert math.cos(heading - pose[0, 2].item()) == pytest.approx(1.0, abs=1e-6)
    assert info["local_termination"].item() <= info["collision"].item()
    assert info["budget_exhausted"].item() <= info["collision"].item()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observation_and_info_contract_over_a_rollout(nav, env_id):
    env = nav.make(env_id, collision_budget=2)
    u = env.unwrapped
    obs, info = env.reset(seed=5)
    check_obs(env, obs)
    check_info(info, u.agent.pose2d)
    gen = torch.Generator().manual_seed(5)
    resets = 0
    for i in range(80):
        action = torch.rand(1, 2, generator=gen) * 2 - 1
        obs, reward, terminated, truncated, info = env.step(action)
        check_obs(env, obs)
        check_info(info, u.agent.pose2d)
        assert reward.shape == (1,) and reward.dtype == torch.float32
        assert terminated.dtype == torch.bool and truncated.dtype == torch.bool
        assert terminated.item() == (info["success"] | info["budget_exhausted"]).item()
        if terminated.item() or truncated.item():
            obs, info = env.reset(seed=100 + i)
            resets += 1
            check_obs(env, obs)
            assert info["collision_count"].item() == 0
    assert resets >= 1  # random driving in a cluttered arena uses up K = 2


def test_velocity_terms_follow_the_action(nav):
    env = nav.make()
    u = env.unwrapped
    env.reset(seed=0)
    nav.place(env, *nav.wall_approach(u.layouts[0], start_gap=1.5))
    obs, *_ = env.step(torch.tensor([[1.0, 0.0]]))
    torch.testing.assert_close(obs[0, -2:], torch.tensor([0.5, 0.0]), atol=0.02, rtol=0)
    obs, *_ = env.step(torch.tensor([[-1.0, -1.0]]))
    torch.testing.assert_close(obs[0, -2:], torch.tensor([0.0, -math.pi / 2]), atol=0.02, rtol=0)


def test_goal_straight_behind_reads_a_bearing_of_plus_or_minus_pi(nav):
    env = nav.make()
    u = env.unwrapped
    env.reset(seed=0)
    x, y = u.agent.pose2d[0, :2].tolist()
    gx, gy = u.goal[0].tolist()
    nav.place(env, x, y, math.atan2(gy - y, gx - x) + math.pi)
    bearing = u.get_obs()[0, u.num_beams + 1].item()
    assert abs(bearing) == pytest.approx(math.pi, abs=1e-5)
    assert -PI <= bearing <= PI


def test_beam_count_and_range_are_configurable(nav):
    env = nav.make(num_beams=8, lidar_range=1.0)
    obs, _ = env.reset(seed=0)
    check_obs(env, obs)
    assert obs.shape == (1, 12)
    assert (obs[0, :8] <= 1.0).all()
