"""The mobile-base agent's own fast paths agree with the ManiSkill code they replace."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from mani_skill.agents.controllers.pd_base_vel import PDBaseForwardVelController

from agents.mobile_base import ForwardVelController


@pytest.fixture(scope="module", params=["turtlebot2", "rect_base"])
def env(nav, request):
    return nav.make(robot_uids=request.param)


def drive_targets(u) -> torch.Tensor:
    return torch.tensor([j.drive_velocity_target.item() for j in u.agent.controller.joints])


def test_drive_targets_equal_maniskills_forward_velocity_controller(nav, env):
    u = env.unwrapped
    controller = u.agent.controller
    assert isinstance(controller, ForwardVelController)
    gen = torch.Generator().manual_seed(0)
    for yaw in (0.0, 0.7, -2.5, 3 * math.pi + 0.1):
        nav.place(env, 0.0, 0.0, yaw)
        for _ in range(5):
            action = torch.rand(1, 2, generator=gen) * 2.4 - 1.2  # some beyond [-1, 1]
            controller.set_action(action)
            ours = drive_targets(u)
            PDBaseForwardVelController.set_action(controller, action)
            assert torch.equal(ours, drive_targets(u))  # -0.0 == 0.0 included
    assert drive_targets(u).abs().max() > 0.1  # the targets are not trivially zero


def test_contact_force_equals_maniskills_query(nav, env):
    u = env.unwrapped
    env.reset(seed=0)
    nav.place(env, *nav.wall_approach(u.layouts[0], start_gap=0.3))
    forces = []
    for _ in range(6):
        env.step(torch.tensor([[1.0, 0.0]]))
        reference = u.agent.base_link.get_net_contact_forces().norm(dim=-1)
        ours = u.agent.contact_force()
        assert ours.shape == (1,) and ours.dtype == torch.float32
        assert torch.equal(ours, reference)
        forces.append(ours.item())
    assert forces[0] == 0.0 and max(forces) > u.CONTACT_FORCE_THRESHOLD  # clear, then pushing


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_agent_rejects_non_finite_actions(env, bad):
    with pytest.raises(ValueError, match="NaN or inf"):
        env.unwrapped.agent.set_action(torch.tensor([[0.5, bad]]))


def test_controller_rejects_wrong_shapes(env):
    with pytest.raises(ValueError, match=r"shape \(1, 2\)"):
        env.unwrapped.agent.controller.set_action(torch.zeros(2, 2))


def test_integer_actions_drive_like_floats(nav, env):
    u = env.unwrapped
    nav.place(env, 0.0, 0.0, 0.3)
    u.agent.set_action(torch.tensor([[1.0, -1.0]]))
    floats = drive_targets(u)
    u.agent.set_action(torch.tensor([[1, -1]]))
    assert torch.equal(drive_targets(u), floats) and floats.abs().max() > 0.1
    env.step(np.array([[1, 0]]))  # through the env as well
