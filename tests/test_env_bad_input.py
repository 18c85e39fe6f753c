"""Bad input gives a clear ValueError, never a hang or a silent wrong result."""

from __future__ import annotations

import contextlib
import math
import signal

import numpy as np
import pytest
import torch

from mcb_maniskill.vec_env import make_vec_env
from tasks import MCBNavEnv
from tasks.geometry import Layout, Obstacle, box_polygon
from tasks.scenes import DESIGN_RADII, FAMILIES

CPU_KWARGS = dict(num_envs=1, obs_mode="state", sim_backend="physx_cpu", render_backend="none")


@contextlib.contextmanager
def deadline(seconds: int):
    """Fail (instead of hanging) if the block runs longer than ``seconds``."""

    def expire(signum, frame):
        raise TimeoutError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@pytest.fixture(scope="module")
def env(nav):
    return nav.make(collision_budget=2)


@pytest.mark.parametrize("budget", [0, -1, 1.5, True])
def test_bad_collision_budget(nav, budget):
    with pytest.raises(ValueError, match="collision_budget"):
        nav.make(collision_budget=budget)


@pytest.mark.parametrize("kwargs", [dict(num_beams=0), dict(lidar_range=0.0)])
def test_bad_lidar_settings(nav, kwargs):
    with pytest.raises(ValueError, match="num_beams >= 1 and lidar_range > 0"):
        nav.make(**kwargs)


@pytest.mark.parametrize("kwargs", [dict(layout_seed=-1), dict(layout_offset=-2)])
def test_negative_layout_seeds(nav, kwargs):
    with pytest.raises(ValueError, match="layout_seed and layout_offset must be >= 0"):
        nav.make(**kwargs)


@pytest.mark.parametrize("obs_mode", ["rgb", "pointcloud", "sensor_data"])
def test_camera_observation_modes_are_rejected(obs_mode):
    import gymnasium as gym

    with pytest.raises(NotImplementedError, match=f"Unsupported obs mode: {obs_mode}"):
        gym.make("MCBNav-v0", **dict(CPU_KWARGS, obs_mode=obs_mode))


def test_a_step_without_action_keeps_simulating(env):
    """``step(None)``, as in ManiSkill: the physics runs on with the last drive targets."""
    env.reset(seed=0)
    env.step(torch.tensor([[1.0, 0.0]]))
    before = env.unwrapped.agent.pose2d.clone()
    obs, reward, terminated, truncated, info = env.step(None)
    assert obs.shape == (1, 40) and torch.isfinite(obs).all() and reward.shape == (1,)
    assert not torch.equal(env.unwrapped.agent.pose2d, before)


def test_unknown_robot(nav):
    with pytest.raises(ValueError, match="unknown robot 'nope'"):
        nav.make(robot_uids="nope")


def test_make_vec_env_bad_arguments():
    with pytest.raises(ValueError, match="unknown env id 'Nope-v0'"):
        make_vec_env("Nope-v0", 1)
    with pytest.raises(ValueError, match="unknown robot"):
        make_vec_env("MCBNav-v0", 1, robot_uids="nope")
    with pytest.raises(ValueError, match="collision_budget"):
        make_vec_env("MCBNav-v0", 1, collision_budget=0)
    with pytest.raises(ValueError, match="num_envs"):
        make_vec_env("MCBNav-v0", 0)
    with pytest.raises(ValueError, match="sim_backend"):
        make_vec_env("MCBNav-v0", 1, sim_backend="mujoco")


def test_make_vec_env_with_workers_raises_the_workers_own_errors():
    with deadline(5), pytest.raises(ValueError, match="unknown env id"):
        make_vec_env("Nope-v0", 2)  # checked in the parent, before any worker starts
    with deadline(60), pytest.raises(ValueError, match="collision_budget"):
        make_vec_env("MCBNav-v0", 2, collision_budget=0)  # raised inside the workers


def test_worker_envs_stay_usable_after_a_bad_action():
    """One worker's error must not leave the other workers' replies unread."""
    vec = make_vec_env("MCBNav-v0", 3)
    try:
        first = vec.reset(seed=0)
        with pytest.raises(ValueError, match="expected actions of shape \\(3, 2\\)"):
            vec.step(torch.zeros(2))
        with pytest.raises(ValueError, match="NaN or inf"):
            vec.step(torch.tensor([[math.nan, 0.0], [0.0, 0.0], [0.0, 0.0]]))
        assert torch.equal(vec.reset(seed=0), first)
        assert vec.step(torch.zeros(3, 2)).obs.shape == (3, 40)
    finally:
        vec.close()


@pytest.mark.parametrize(
    "action, message",
    [
        ([[math.nan, 0.0]], "NaN or inf"),
        ([[0.0, math.inf]], "NaN or inf"),
        (np.array([[-math.inf, 0.0]]), "NaN or inf"),
        ([[0.0, 0.0, 0.0]], "shape"),
        ([[0.0, 0.0], [0.0, 0.0]], "shape"),
        ([0.0], "shape"),
        ([[[0.0, 0.0]]], "shape"),
    ],
)
def test_bad_actions_are_rejected_before_stepping(env, action, message):
    env.reset(seed=0)
    u = env.unwrapped
    pose, steps = u.agent.pose2d.clone(), u.elapsed_steps.clone()
    if not isinstance(action, np.ndarray):
        action = torch.tensor(action)
    with pytest.raises(ValueError, match=message):
        env.step(action)
    assert torch.equal(u.agent.pose2d, pose) and torch.equal(u.elapsed_steps, steps)
    env.step(torch.tensor([[-1.0, 0.0]]))  # the env is still usable


class FarGoalEnv(MCBNavEnv):
    """No two free points of a 5 m arena are 100 m apart."""

    MIN_START_GOAL_DISTANCE = 100.0


class EmptyGoalRangeEnv(MCBNavEnv):
    """Goals at least 3.5 m and at most 1.0 m away: no distance is both."""

    MAX_START_GOAL_DISTANCE = 1.0


class BlockedEnv(MCBNavEnv):
    """A layout whose single obstacle fills the arena: no free point at all."""

    LAYOUT_FAMILY = "test_blocked"


def blocked_layout(rng: np.random.Generator, half_size: float = 2.5) -> Layout:
    del rng
    return Layout(half_size, [Obstacle([box_polygon(0.0, 0.0, half_size, half_size)])])


@pytest.mark.parametrize("env_class", [FarGoalEnv, BlockedEnv])
def test_impossible_layout_raises_instead_of_hanging(monkeypatch, env_class):
    monkeypatch.setitem(FAMILIES, "test_blocked", blocked_layout)
    monkeypatch.setitem(DESIGN_RADII, "test_blocked", 0.25)  # a family has a design radius
    with deadline(60), pytest.raises(ValueError, match="no collision-free start/goal pair"):
        env_class(**CPU_KWARGS)


def test_an_empty_start_goal_distance_range_is_named_in_the_error():
    with pytest.raises(ValueError, match="no collision-free start/goal pair 3.5-1.0 m apart"):
        EmptyGoalRangeEnv(**CPU_KWARGS)
