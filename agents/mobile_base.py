"""Planar mobile bases built in code: no URDF, no asset download.

A base is a fixed root, two prismatic joints (world x, y) and a revolute yaw joint
carrying the footprint link, so qpos is ``(x, y, yaw)``. The footprint floats
``BASE_CLEARANCE`` above the floor (there is no floor contact: every contact of the
base link is an obstacle or a wall) and gravity is off. A forward-velocity + yaw-rate
controller maps actions in ``[-1, 1]^2`` to ``v in [0, MAX_LINEAR]`` and
``w in [-MAX_ANGULAR, MAX_ANGULAR]``.

A new robot is a subclass with its own ``uid`` and ``footprint``::

    @register_agent()
    class BigDisk(MobileBase):
        uid = "big_disk"
        footprint = DiskFootprint(radius=0.25)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien
import torch
from mani_skill.agents.base_agent import BaseAgent
from mani_skill.agents.controllers.pd_base_vel import PDBaseForwardVelControllerConfig
from mani_skill.agents.registration import register_agent

Z_TO_X = sapien.Pose(q=[np.sqrt(0.5), 0.0, -np.sqrt(0.5), 0.0])
"""Rotation taking the x axis to z (SAPIEN cylinders and revolute joints act along x)."""


def segment_distance(
    points: torch.Tensor, segments: torch.Tensor, valid: torch.Tensor
) -> torch.Tensor:
    """Distance ``[N]`` from each env's point [N, 2] to its nearest valid segment
    (``segments`` [N, S, 4] rows ``(x0, y0, x1, y1)``, ``valid`` [N, S])."""
    a, b = segments[..., :2], segments[..., 2:]
    ab = b - a
    ap = points[:, None, :] - a
    t = ((ap * ab).sum(-1) / (ab * ab).sum(-1).clamp(min=1e-12)).clamp(0, 1)
    dist = (ap - t[..., None] * ab).norm(dim=-1)
    return torch.where(valid, dist, torch.full_like(dist, float("inf"))).amin(dim=-1)


@dataclass(frozen=True)
class DiskFootprint:
    """A disk footprint of ``radius`` and ``height`` metres."""

    radius: float
    height: float = 0.3

    @property
    def bounding_radius(self) -> float:
        return self.radius

    def add_shapes(self, link: sapien.ActorBuilder, z: float, can_render: bool) -> None:
        pose = sapien.Pose(p=[0.0, 0.0, z + self.height / 2]) * Z_TO_X
        link.add_cylinder_collision(pose, radius=self.radius, half_length=self.height / 2)
        if can_render:
            link.add_cylinder_visual(
                pose,
                radius=self.radius,
                half_length=self.height / 2,
                material=sapien.render.RenderMaterial(base_color=[0.2, 0.3, 0.8, 1.0]),
            )

    def gap(
        self, xy: torch.Tensor, yaw: torch.Tensor, segments: torch.Tensor, valid: torch.Tensor
    ) -> torch.Tensor:
        """Signed distance ``[N]`` from the footprint to the nearest obstacle edge."""
        del yaw  # a disk is rotation invariant
        return segment_distance(xy, segments, valid) - self.radius


class MobileBase(BaseAgent):
    """Base class of the code-defined planar bases; subclasses set ``uid`` and ``footprint``."""

    footprint: DiskFootprint
    MAX_LINEAR = 0.5
    MAX_ANGULAR = np.pi / 2
    BASE_CLEARANCE = 0.02
    DRIVE_DAMPING = 2000.0
    DRIVE_FORCE_LIMIT = 400.0
    fix_root_link = True

    def _load_articulation(self, initial_pose: sapien.Pose | None = None) -> None:
        builder = self.scene.create_articulation_builder()
        root = builder.create_link_builder(None)
        root.set_name("root")
        parent = root
        axes = {"x": sapien.Pose(), "y": sapien.Pose(q=[np.sqrt(0.5), 0, 0, np.sqrt(0.5)])}
        for name, frame in axes.items():
            link = builder.create_link_builder(parent)
            link.set_name(f"slide_{name}")
            link.set_joint_name(f"root_{name}_joint")
            link.set_joint_properties("prismatic", [[-np.inf, np.inf]], frame, frame)
            link.set_mass_and_inertia(1.0, sapien.Pose(), np.full(3, 1e-2))
            parent = link
        base = builder.create_link_builder(parent)
        base.set_name("base_link")
        base.set_joint_name("root_yaw_joint")
        base.set_joint_properties("revolute_unwrapped", [[-np.inf, np.inf]], Z_TO_X, Z_TO_X)
        self.footprint.add_shapes(base, self.BASE_CLEARANCE, self.scene.can_render())
        builder.initial_pose = initial_pose if initial_pose is not None else sapien.Pose()
        self.robot = builder.build(name=self.uid, fix_root_link=True)
        self.robot_link_names = [link.name for link in self.robot.get_links()]

    def _after_init(self) -> None:
        self.base_link = self.robot.links_map["base_link"]

    @property
    def _controller_configs(self):
        return dict(
            base_vel=PDBaseForwardVelControllerConfig(
                ["root_x_joint", "root_y_joint", "root_yaw_joint"],
                lower=[0.0, -self.MAX_ANGULAR],
                upper=[self.MAX_LINEAR, self.MAX_ANGULAR],
                damping=self.DRIVE_DAMPING,
                force_limit=self.DRIVE_FORCE_LIMIT,
            )
        )

    @property
    def pose2d(self) -> torch.Tensor:
        """``[N, 3]`` planar pose ``(x, y, yaw)``; yaw is unwrapped."""
        return self.robot.get_qpos()[:, :3]

    @property
    def body_velocity(self) -> torch.Tensor:
        """``[N, 2]`` forward velocity and yaw rate."""
        qvel, yaw = self.robot.get_qvel(), self.robot.get_qpos()[:, 2]
        forward = qvel[:, 0] * torch.cos(yaw) + qvel[:, 1] * torch.sin(yaw)
        return torch.stack([forward, qvel[:, 2]], dim=1)

    def contact_force(self) -> torch.Tensor:
        """``[N]`` magnitude of the net contact force on the base link (N)."""
        return self.base_link.get_net_contact_forces().norm(dim=-1)


@register_agent()
class TurtleBot2(MobileBase):
    """TurtleBot2-sized disk base (radius 0.18 m)."""

    uid = "turtlebot2"
    footprint = DiskFootprint(radius=0.18)
