"""Planar mobile bases built in code: no URDF, no asset download.

A base is a fixed root, two prismatic joints (world x, y) and a revolute yaw joint
carrying the footprint link, so qpos is ``(x, y, yaw)``. The footprint floats
``BASE_CLEARANCE`` above the floor (there is no floor contact: every contact of the
base link is an obstacle or a wall) and gravity is off. A forward-velocity + yaw-rate
controller maps actions in ``[-1, 1]^2`` to ``v in [0, MAX_LINEAR]`` and
``w in [-MAX_ANGULAR, MAX_ANGULAR]``.

A new robot is a subclass with its own ``uid`` and ``footprint`` (a
:class:`DiskFootprint` or a :class:`BoxFootprint`), added to the task's
``SUPPORTED_ROBOTS``::

    @register_agent()
    class MyBase(MobileBase):
        uid = "my_base"
        footprint = BoxFootprint(length=0.50, width=0.40)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import sapien
import torch
from mani_skill.agents.base_agent import BaseAgent
from mani_skill.agents.controllers.pd_base_vel import (
    PDBaseForwardVelController,
    PDBaseForwardVelControllerConfig,
)
from mani_skill.agents.registration import register_agent
from mani_skill.utils.sapien_utils import compute_total_impulse, get_cpu_actor_contacts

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
    dist = torch.linalg.vector_norm(ap - t[..., None] * ab, dim=-1)
    return torch.where(valid, dist, torch.inf).amin(dim=-1)


class Footprint(Protocol):
    """What the task and the recorder need from a base's footprint."""

    height: float

    @property
    def bounding_radius(self) -> float:
        """Radius of the smallest disk around the footprint (spawning keeps it free)."""
        ...

    def add_shapes(self, link: sapien.ActorBuilder, z: float, can_render: bool) -> None:
        """Add the collision (and, if ``can_render``, visual) shapes with the bottom at ``z``."""
        ...

    def gap(
        self, xy: torch.Tensor, yaw: torch.Tensor, segments: torch.Tensor, valid: torch.Tensor
    ) -> torch.Tensor:
        """Signed distance ``[N]`` from the footprint at ``(xy, yaw)`` to the nearest valid
        segment (``segments`` [N, S, 4]); negative when they overlap."""
        ...

    def outline(self) -> np.ndarray:
        """Closed ``[P, 2]`` outline in the body frame (x forward), for drawing."""
        ...


_BASE_COLOR = [0.2, 0.3, 0.8, 1.0]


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
                material=sapien.render.RenderMaterial(base_color=_BASE_COLOR),
            )

    def gap(
        self, xy: torch.Tensor, yaw: torch.Tensor, segments: torch.Tensor, valid: torch.Tensor
    ) -> torch.Tensor:
        """Signed distance ``[N]`` from the footprint to the nearest obstacle edge."""
        del yaw  # a disk is rotation invariant
        return segment_distance(xy, segments, valid) - self.radius

    def outline(self) -> np.ndarray:
        a = np.linspace(0.0, 2 * np.pi, 33)
        return self.radius * np.column_stack([np.cos(a), np.sin(a)])


@dataclass(frozen=True)
class BoxFootprint:
    """A rectangular footprint, ``length`` along the heading (body x) and ``width`` across."""

    length: float
    width: float
    height: float = 0.3

    @property
    def bounding_radius(self) -> float:
        return float(np.hypot(self.length, self.width) / 2)

    def add_shapes(self, link: sapien.ActorBuilder, z: float, can_render: bool) -> None:
        pose = sapien.Pose(p=[0.0, 0.0, z + self.height / 2])
        half = [self.length / 2, self.width / 2, self.height / 2]
        link.add_box_collision(pose, half_size=half)
        if can_render:
            material = sapien.render.RenderMaterial(base_color=_BASE_COLOR)
            link.add_box_visual(pose, half_size=half, material=material)

    def gap(
        self, xy: torch.Tensor, yaw: torch.Tensor, segments: torch.Tensor, valid: torch.Tensor
    ) -> torch.Tensor:
        """Signed distance ``[N]`` from the rectangle to the nearest obstacle edge, exact.

        Along a segment the rectangle's signed distance field is convex; its minimum lies at
        an end, at the point nearest a corner (outside), or where the piecewise-linear
        inside field has a kink (on ``x = 0``, ``y = 0`` or ``|x| - hx = |y| - hy``). The
        field is evaluated at those 12 candidate points per segment, in the body frame.
        """
        hx, hy = self.length / 2, self.width / 2
        cos, sin = torch.cos(yaw)[:, None], torch.sin(yaw)[:, None]
        dx0, dy0 = segments[..., 0] - xy[:, None, 0], segments[..., 1] - xy[:, None, 1]
        dx1, dy1 = segments[..., 2] - xy[:, None, 0], segments[..., 3] - xy[:, None, 1]
        ax, ay = cos * dx0 + sin * dy0, cos * dy0 - sin * dx0  # segment start, body frame
        ux, uy = cos * dx1 + sin * dy1 - ax, cos * dy1 - sin * dx1 - ay  # start -> end

        def crossing(a: torch.Tensor, u: torch.Tensor, offset: float) -> torch.Tensor:
            """Parameter where ``a + t u`` equals ``offset`` (any ``t`` if parallel)."""
            return (offset - a) / torch.where(u.abs() > 1e-12, u, 1e-12)

        length2 = (ux * ux + uy * uy).clamp(min=1e-12)
        corner_t = [
            ((cx - ax) * ux + (cy - ay) * uy) / length2 for cx in (hx, -hx) for cy in (hy, -hy)
        ]
        d = hx - hy
        kink_t = [crossing(ax, ux, 0.0), crossing(ay, uy, 0.0)]
        kink_t += [crossing(ax - ay, ux - uy, o) for o in (d, -d)]
        kink_t += [crossing(ax + ay, ux + uy, o) for o in (d, -d)]
        ends = [torch.zeros_like(ax), torch.ones_like(ax)]
        t = torch.stack(ends + corner_t + kink_t, dim=-1).clamp(0.0, 1.0)
        qx = (ax[..., None] + t * ux[..., None]).abs() - hx
        qy = (ay[..., None] + t * uy[..., None]).abs() - hy
        outside = torch.hypot(qx.clamp(min=0), qy.clamp(min=0))
        dist = (outside + torch.maximum(qx, qy).clamp(max=0)).amin(dim=-1)
        return torch.where(valid, dist, torch.inf).amin(dim=-1)

    def outline(self) -> np.ndarray:
        hx, hy = self.length / 2, self.width / 2
        return np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy], [hx, hy]])


class ForwardVelController(PDBaseForwardVelController):
    """ManiSkill's forward-velocity base controller, in fewer torch ops: the action is
    scaled by a precomputed centre and half range, the drive targets
    ``(v cos yaw, v sin yaw, w)`` are computed without a rotation matrix, and on the CPU
    backend they are written to PhysX's joints as floats (ManiSkill wraps each one in a
    tensor). The targets are the same values as ManiSkill's for its normalised actions
    (``normalize_action``, the default that :class:`MobileBase` keeps)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if not self._normalize_action:
            raise ValueError("ForwardVelController needs normalize_action=True")
        self._centre = (self.action_space_high + self.action_space_low) * 0.5
        self._half_range = (self.action_space_high - self.action_space_low) * 0.5
        self._yaw_index = int(self.active_joint_indices[2])

    def set_action(self, action: torch.Tensor) -> None:
        if action.shape != (self.scene.num_envs, 2):
            raise ValueError(
                f"expected actions of shape ({self.scene.num_envs}, 2), got {action.shape}"
            )
        action = action.clamp(-1, 1).mul(self._half_range).add_(self._centre)  # ints: float
        yaw, forward = self.articulation.get_qpos()[:, self._yaw_index], action[:, 0]
        targets = torch.stack([forward * torch.cos(yaw), forward * torch.sin(yaw), action[:, 1]], 1)
        if self.scene.gpu_sim_enabled:
            self.articulation.set_joint_drive_velocity_targets(
                targets, self.joints, self.active_joint_indices
            )
        else:
            for joint, target in zip(self.joints, targets[0].tolist(), strict=True):
                joint._objs[0].set_drive_velocity_target(target)


class ForwardVelControllerConfig(PDBaseForwardVelControllerConfig):
    controller_cls = ForwardVelController


class MobileBase(BaseAgent):
    """Base class of the code-defined planar bases; subclasses set ``uid`` and ``footprint``."""

    footprint: Footprint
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

    def set_initial_positions(self, xy: np.ndarray) -> None:
        """Put the base of sub-scene ``i`` at ``xy[i]`` (yaw 0) before the scene is
        initialised, on either backend. ManiSkill's batched qpos setter needs the GPU
        buffers, which exist only after initialisation, so each sub-scene's articulation
        is written directly; PhysX's GPU initialisation then simulates its one step from
        these positions."""
        for articulation, (x, y) in zip(self.robot._objs, xy.tolist(), strict=True):
            articulation.qpos = np.array([x, y, 0.0], dtype=np.float32)

    def set_action(self, action: torch.Tensor) -> None:
        """Reject NaN and inf with a clear error on every backend (ManiSkill's own check
        covers NaN, on the CPU only, through numpy), then drive the base. On the GPU the
        check is one host sync per step."""
        if not torch.equal(action, action.nan_to_num()):  # a third of isfinite's cost
            raise ValueError(f"action contains NaN or inf: {action}")
        self.controller.set_action(action)

    @classmethod
    def action_bounds(cls) -> tuple[list[float], list[float]]:
        """``(low, high)`` of the command ``(v [m/s], w [rad/s])`` that actions in
        ``[-1, 1]^2`` map to linearly."""
        return [0.0, -cls.MAX_ANGULAR], [cls.MAX_LINEAR, cls.MAX_ANGULAR]

    @property
    def _controller_configs(self):
        low, high = self.action_bounds()
        return dict(
            base_vel=ForwardVelControllerConfig(
                ["root_x_joint", "root_y_joint", "root_yaw_joint"],
                lower=low,
                upper=high,
                damping=self.DRIVE_DAMPING,
                force_limit=self.DRIVE_FORCE_LIMIT,
            )
        )

    @property
    def pose2d(self) -> torch.Tensor:
        """``[N, 3]`` planar pose ``(x, y, yaw)``; yaw is unwrapped."""
        return self.robot.get_qpos()[:, :3]

    def body_velocity(self, yaw: torch.Tensor) -> torch.Tensor:
        """``[N, 2]`` forward velocity and yaw rate, given the current yaw ``pose2d[:, 2]``."""
        qvel = self.robot.get_qvel()
        forward = qvel[:, 0] * torch.cos(yaw) + qvel[:, 1] * torch.sin(yaw)
        return torch.stack([forward, qvel[:, 2]], dim=1)

    def contact_force(self) -> torch.Tensor:
        """``[N]`` magnitude of the net contact force on the base link (N) in the last
        physics substep (PhysX reports no earlier ones).

        On the GPU this is ManiSkill's batched query; SAPIEN copies the scene's contact
        count to the host for it (one synchronisation per call). On the CPU backend (one
        env) the scene's contacts are summed with ManiSkill's helpers but without its
        query's tensor round trips, and a scene without contacts costs one PhysX call."""
        if self.scene.gpu_sim_enabled:
            return self.base_link.get_net_contact_forces().norm(dim=-1)
        contacts = self.scene.px.get_contacts()
        if not contacts:
            return torch.zeros(1, device=self.device)
        entity = self.base_link._bodies[0].entity
        impulse = compute_total_impulse(get_cpu_actor_contacts(contacts, entity))
        impulse = torch.tensor(impulse, dtype=torch.float32, device=self.device)[None]
        return (impulse / self.scene.timestep).norm(dim=-1)  # ManiSkill's float32 rounding


@register_agent()
class TurtleBot2(MobileBase):
    """TurtleBot2 (Kobuki base): a disk of 0.354 m diameter, the spec sheet's 354 mm
    (modelled as radius 0.18 m). Kobuki's limits (0.7 m/s, 180 deg/s) are above the
    paper's bounds, which it keeps."""

    uid = "turtlebot2"
    footprint = DiskFootprint(radius=0.18)


@register_agent()
class RectBase(MobileBase):
    """A small rectangular base (0.40 m long, 0.30 m wide): the second footprint kind."""

    uid = "rect_base"
    footprint = BoxFootprint(length=0.40, width=0.30)


@register_agent()
class ScoutMini(MobileBase):
    """AgileX Scout Mini: a box of 0.612 m x 0.580 m (spec sheet: 612 x 580 x 245 mm,
    length x width x height). Its top speed (10 km/h) is above the paper's bounds, which
    it keeps."""

    uid = "scout_mini"
    footprint = BoxFootprint(length=0.612, width=0.580)


@register_agent()
class Go2(MobileBase):
    """Unitree Go2 standing: a box of 0.70 m x 0.31 m (spec sheet: 700 x 310 x 400 mm,
    length x width x height, standing). Its walking speed (metres per second) is above the
    paper's bounds, which it keeps."""

    uid = "go2"
    footprint = BoxFootprint(length=0.70, width=0.31)
