"""The multi-collision reset budget: local terminations, global reset at K, and the
agreement of physics contact with the geometric footprint overlap."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tasks.geometry import point_clearance

FORWARD = torch.tensor([[1.0, 0.0]])  # full speed, no turn: 0.1 m per 0.2 s step
MAX_STEP = 0.1 + 0.005


@pytest.fixture(scope="module")
def env_k3(nav):
    return nav.make(collision_budget=3)


@pytest.fixture(scope="module")
def env_k1(nav):
    return nav.make(collision_budget=1)


def test_budget_three_gives_two_local_terminations_then_a_global_reset(nav, env_k3):
    steps = nav.drive_into_wall(env_k3)
    collided = [s for s in steps if s["collision"].item()]
    assert [s["collision_count"].item() for s in collided] == [1, 2, 3]
    assert [s["local_termination"].item() for s in collided] == [True, True, False]
    assert [s["budget_exhausted"].item() for s in collided] == [False, False, True]
    assert [s["fail"].item() for s in collided] == [False, False, True]
    # only the third collision ends the episode, and it is the last step driven
    assert [s["terminated"] for s in steps] == [False] * (len(steps) - 1) + [True]
    assert steps[-1] is collided[-1] and not any(s["truncated"] for s in steps)
    assert all(not s["success"].item() for s in steps)
    # no teleport: the pose is continuous across the local terminations
    for s in steps:
        assert (s["after"][0, :2] - s["before"][0, :2]).norm() <= MAX_STEP
    for s in collided:
        assert s["gap"] <= 0.01  # still pressed against the wall it hit
    # nothing re-sampled on local terminations
    assert all(torch.equal(s["goal"], steps[0]["goal_before"]) for s in steps)


def test_reset_after_the_budget_gives_a_new_start_and_goal(nav, env_k3):
    steps = nav.drive_into_wall(env_k3)
    assert steps[-1]["terminated"] and steps[-1]["collision_count"].item() == 3
    _, info = env_k3.reset(seed=1)
    u = env_k3.unwrapped
    assert info["collision_count"].item() == 0
    assert not torch.equal(u.goal, steps[-1]["goal"])
    assert (u.agent.pose2d[0, :2] - steps[-1]["after"][0, :2]).norm() > MAX_STEP
    assert u.footprint_gap().item() >= u.SPAWN_MARGIN - 0.01  # collision-free start


def test_budget_one_terminates_on_the_first_collision(nav, env_k1):
    steps = nav.drive_into_wall(env_k1)
    collided = [s for s in steps if s["collision"].item()]
    assert len(collided) == 1 and steps[-1] is collided[0]
    last = steps[-1]
    assert last["terminated"] and last["collision_count"].item() == 1
    assert last["budget_exhausted"].item() and not last["local_termination"].item()


def test_collision_steps_are_rewarded_minus_ten(nav, env_k3):
    steps = nav.drive_into_wall(env_k3)
    for s in steps:
        if s["collision"].item():
            assert s["reward"] == -10.0
        else:  # progress shaping only: at most 5 * 0.1 m per step
            assert abs(s["reward"]) <= 5 * MAX_STEP


def test_step_info_survives_the_following_reset(nav, env_k1):
    """The info a caller holds is not overwritten by the reset that follows it (the
    CPU vector env reads it only after auto-resetting)."""
    env_k1.reset(seed=0)
    nav.place(env_k1, *nav.wall_approach(env_k1.unwrapped.layouts[0], start_gap=0.05))
    _, _, terminated, _, info = env_k1.step(FORWARD)
    assert terminated.item() and info["budget_exhausted"].item()
    env_k1.reset(seed=1)
    assert info["collision"].item() and info["budget_exhausted"].item()


def test_physics_contact_and_footprint_overlap_agree(nav, env_k3):
    """Over wall pushes and random driving: a contact means the footprint touches the
    layout's edges, a clear footprint has no contact, and an overlap is a contact."""
    u = env_k3.unwrapped
    rows = [(s["gap"], s["force"], s["collision"].item()) for s in nav.drive_into_wall(env_k3)]
    gen = torch.Generator().manual_seed(0)
    env_k3.reset(seed=2)
    for i in range(150):
        action = torch.rand(1, 2, generator=gen) * 2 - 1
        _, _, terminated, truncated, info = env_k3.step(action)
        gap, force = u.footprint_gap().item(), u.agent.contact_force().item()
        rows.append((gap, force, info["collision"].item()))
        # the batched gap equals an independent distance to the layout's edges
        xy = u.agent.pose2d[:, :2].numpy()
        clearance = point_clearance(xy, u.layouts[0].segments())[0]
        assert gap == pytest.approx(clearance - 0.18, abs=1e-4)
        if terminated or truncated:
            env_k3.reset(seed=100 + i)
    gap, force, collision = map(np.array, zip(*rows, strict=True))
    assert collision.sum() >= 3 and (~collision.astype(bool)).sum() >= 20
    assert (gap[collision.astype(bool)] <= 0.01).all()
    assert (force[collision.astype(bool)] > u.CONTACT_FORCE_THRESHOLD).all()
    assert (gap[force > 0] <= 0.01).all()
    far = gap > 0.02
    assert far.sum() >= 20
    assert (force[far] == 0).all() and not collision[far].any()
