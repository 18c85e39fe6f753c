"""Mapless LiDAR navigation with a multi-collision reset budget (MCB)."""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import sapien
import torch
from mani_skill.agents.registration import REGISTERED_AGENTS
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.types import GPUMemoryConfig, SimConfig

from agents import MobileBase

from .geometry import (
    Layout,
    has_distant_partner,
    has_partner_between,
    point_clearance,
    prism_mesh,
)
from .lidar import SegmentPlanes, cast_rays
from .scenes import layout_scale, make_layout

MAX_EPISODE_STEPS = 200
"""Episode horizon T_max of both tasks (truncation)."""

MESH_CACHE = Path(tempfile.gettempdir()) / "mcb_maniskill_meshes"
PROGRESS_MIN_ENVS = 64
"""Building this many envs or more logs progress lines (eight over the build)."""

log = logging.getLogger(__name__)


def _mesh_file(polygon: np.ndarray, height: float) -> str:
    """Write (once) the prism of a convex polygon as an .obj and return its path.

    SAPIEN convex collision shapes load from files; files are content-addressed and
    written atomically, so parallel worker processes can share the cache.
    """
    data = np.round(polygon, 6).astype(np.float64).tobytes() + np.float64(height).tobytes()
    path = MESH_CACHE / f"{hashlib.sha1(data).hexdigest()}.obj"
    if not path.exists():
        MESH_CACHE.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp.obj")
        prism_mesh(polygon, height).export(tmp)
        os.replace(tmp, path)
    return str(path)


def _pad(rows: list[np.ndarray], width: int, device: torch.device) -> tuple[torch.Tensor, ...]:
    """Stack ragged ``[R_i, width]`` arrays into ``[N, max R, width]`` plus a validity mask."""
    longest = max(len(r) for r in rows)
    out = np.zeros((len(rows), longest, width), dtype=np.float32)
    valid = np.zeros((len(rows), longest), dtype=bool)
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
        valid[i, : len(r)] = True
    return torch.from_numpy(out).to(device), torch.from_numpy(valid).to(device)


def _zeroed(values: torch.Tensor, env_idx: torch.Tensor) -> torch.Tensor:
    """A copy of ``values`` with the rows ``env_idx`` set to zero."""
    out = values.clone()
    out[env_idx] = 0
    return out


def wrap_angle(angle: torch.Tensor) -> torch.Tensor:
    """Wrap angles to (-pi, pi]."""
    return torch.atan2(torch.sin(angle), torch.cos(angle))


@register_env("MCBNav-v0", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavEnv(BaseEnv):
    """
    **Task Description:**
    A planar mobile base (default: TurtleBot2-sized disk) drives to a goal in a walled
    arena cluttered with mesh obstacles, observing only a 2-D LiDAR, the goal in its
    body frame and its own velocity. A collision is penalised and counted; the robot
    keeps driving in the same scene until it has collided ``collision_budget`` (K)
    times. K = 1 is the conventional single-collision reset.

    Observation (``obs_mode="state"``, flat, batch-first): ``[l_1..l_m, d_goal,
    phi_goal, v, w]`` with LiDAR ranges in metres clipped to ``lidar_range``, the goal
    distance and bearing (body frame, wrapped to (-pi, pi]; the wrap sits directly behind
    the robot, where turning either way is equally right, so it is kept as the paper's
    single angle), and the measured forward velocity and yaw rate.

    Reward: +10 on reaching the goal, -10 on a collision, else
    ``PROGRESS_SCALE * (d_t - d_{t+1})``. A step that both collides and enters the goal
    counts as a collision.

    **Randomizations:**
    - layouts (arena 7 m x 7 m, obstacle family of the env id) are generated per
      parallel env from ``(layout_seed, layout_offset + env index)`` and persist across
      resets: the same seed gives the same layout, different envs different layouts;
      for a base larger than the family's design base (rect_base for the training and
      unseen families, turtlebot2 for the hard ones) the whole layout is zoomed by
      ``layout_scale`` (:func:`tasks.scenes.layout_scale`), 1 for turtlebot2 everywhere;
    - on every global reset: a start position and goal on the collision-free reachable
      region, at least ``MIN_START_GOAL_DISTANCE`` and at most ``MAX_START_GOAL_DISTANCE``
      apart, and a uniform start heading.

    **Success Conditions:**
    - the base centre is within ``GOAL_RADIUS`` of the goal without a collision.

    **Termination:** ``terminated = success | budget_exhausted``; truncation at 200 steps.

    **Contact models** (``contact_model``): ``"slide"`` (default) is PhysX's contact, so a
    base pressed against an obstacle slides and turns along it. ``"stall"`` is Stage's:
    on a step whose event is a collision the base is put back to its planar pose from
    before the step, with zero velocity, within the same ``step()``. The step still counts
    towards K and is penalised; its observation, LiDAR, reward, ``heading`` and ``pose``
    come from the restored pose; start, goal and layout stay; it is never a success.
    Under K = 1 both models give the same training data (the episode ends at the first
    collision, and its terminal next state is never bootstrapped).

    **Defaults and why:**
    - control at 5 Hz (0.2 s, at most 0.1 m per step), physics at 20 Hz: 200 steps are
      40 s, room for a detour across the 7 m x 7 m arena at the 0.5 m/s top speed, and
      the step is cheap;
    - 36 beams over 360 degrees, 4 m range: far walls of the arena (diagonal 9.9 m) read
      as "free", so the agent must use the goal signal, as in mapless navigation;
    - a divider with a narrow (0.5 m; the robot is 0.36 m) and a wide opening, plus 18
      scattered obstacles whose bounding circles keep only 0.42 m apart: random early
      policies collide often, in the narrow passage and between obstacles; SAC still
      reaches about 70 % success within 10,000 steps and improves until 50,000;
    - goal radius 0.3 m, minimum start-goal distance 3.5 m: goals are never close (at
      least 35 steps at top speed), many tasks cross the divider, and all are reachable
      (start and goal lie in one connected free region) well within 200 steps;
    - progress scale 5: crossing 2 m earns +10 of shaping, on the same scale as the
      terminal rewards;
    - collision = net contact force on the base link above 1 N (the base floats, so any
      contact is an obstacle or a wall), or a geometric overlap of the footprint with the
      layout's edges deeper than 5 mm (a backstop for the contact query, which sees only
      the last physics substep).
    """

    SUPPORTED_ROBOTS = ["turtlebot2", "rect_base", "scout_mini", "go2"]
    SUPPORTED_REWARD_MODES = ["dense", "none"]
    SUPPORTED_OBS_MODES = ("state", "state_dict", "none")  # no cameras: nothing to render
    agent: MobileBase

    LAYOUT_FAMILY = "train"
    ARENA_HALF_SIZE = 3.5
    GOAL_RADIUS = 0.3
    MIN_START_GOAL_DISTANCE = 3.5
    MAX_START_GOAL_DISTANCE = float("inf")
    SPAWN_MARGIN = 0.12
    START_GAP_MAX = float("inf")
    MAX_SPAWN_POINTS = 1024
    SUCCESS_REWARD = 10.0
    COLLISION_REWARD = -10.0
    PROGRESS_SCALE = 5.0
    CONTACT_FORCE_THRESHOLD = 1.0
    PENETRATION_TOLERANCE = 0.005
    CONTACT_MODELS = ("slide", "stall")

    def __init__(
        self,
        *args,
        robot_uids: str = "turtlebot2",
        collision_budget: int = 1,
        num_beams: int = 36,
        lidar_range: float = 4.0,
        layout_seed: int = 0,
        layout_offset: int = 0,
        contact_model: str = "slide",
        **kwargs,
    ):
        if isinstance(collision_budget, bool) or int(collision_budget) != collision_budget:
            raise ValueError(f"collision_budget must be an integer >= 1, got {collision_budget!r}")
        if collision_budget < 1:
            raise ValueError(f"collision_budget must be >= 1 (K=1 is SCR), got {collision_budget}")
        if num_beams < 1 or lidar_range <= 0:
            raise ValueError(
                f"need num_beams >= 1 and lidar_range > 0, got {num_beams}, {lidar_range}"
            )
        if layout_seed < 0 or layout_offset < 0:
            raise ValueError(
                f"layout_seed and layout_offset must be >= 0, got {layout_seed}, {layout_offset}"
            )
        if contact_model not in self.CONTACT_MODELS:
            raise ValueError(
                f"unknown contact_model {contact_model!r}; use one of {list(self.CONTACT_MODELS)}"
            )
        if robot_uids not in self.SUPPORTED_ROBOTS:
            raise ValueError(f"unknown robot {robot_uids!r}; supported: {self.SUPPORTED_ROBOTS}")
        self.collision_budget = int(collision_budget)
        self.num_beams = int(num_beams)
        self.lidar_range = float(lidar_range)
        self.layout_seed = int(layout_seed)
        self.layout_offset = int(layout_offset)
        self.contact_model = contact_model
        footprint = REGISTERED_AGENTS[robot_uids].agent_cls.footprint
        self.layout_scale = layout_scale(footprint.bounding_radius, self.LAYOUT_FAMILY)
        super().__init__(*args, robot_uids=robot_uids, **kwargs)

    @property
    def _default_sim_config(self):
        return SimConfig(
            sim_freq=20,
            control_freq=5,
            spacing=2 * self.ARENA_HALF_SIZE * self.layout_scale + 2.0,
            gpu_memory_config=GPUMemoryConfig(
                max_rigid_contact_count=2**20, max_rigid_patch_count=2**18
            ),
        )

    @property
    def _default_sensor_configs(self):
        return []

    @property
    def _default_human_render_camera_configs(self):
        return []

    def _load_agent(self, options: dict):
        super()._load_agent(options, sapien.Pose())

    def _load_scene(self, options: dict):
        """Build each env's layout, spawn table and static layout actor, then put each base
        at the first point of its spawn table: PhysX's GPU initialisation simulates one step
        in the state it is given, which must not overlap the layout (a base at its
        sub-scene origin would overlap the divider in many training layouts)."""
        self.layouts: list[Layout] = []
        spawn_rows = []
        radius = self.agent.footprint.bounding_radius
        start = time.perf_counter()
        for i in range(self.num_envs):
            rng = np.random.default_rng([self.layout_seed, self.layout_offset + i])
            layout = make_layout(self.LAYOUT_FAMILY, rng, self.ARENA_HALF_SIZE, self.layout_scale)
            free = layout.free_points(radius, self.SPAWN_MARGIN)
            if len(free) > self.MAX_SPAWN_POINTS:
                free = free[rng.choice(len(free), self.MAX_SPAWN_POINTS, replace=False)]
            spawn_rows.append(self._spawn_pairs(free, layout, i))
            self.layouts.append(layout)
            self._build_layout_actor(layout, i)
            self._log_build(i + 1, start)
        self.agent.set_initial_positions(np.stack([row[0, :2] for row in spawn_rows]))
        self.segments, self.segment_valid = _pad(
            [lay.segments() for lay in self.layouts], 4, self.device
        )
        self.segment_planes = SegmentPlanes.from_rows(self.segments, self.segment_valid)
        spawn, self.spawn_valid = _pad(spawn_rows, 3, self.device)
        self.spawn_xy, self.spawn_can_start = spawn[..., :2], spawn[..., 2] > 0
        beams = torch.arange(self.num_beams, device=self.device) * (2 * torch.pi / self.num_beams)
        self.beam_angles = beams
        n = self.num_envs
        self.goal = torch.zeros(n, 2, device=self.device)
        self.collision_count = torch.zeros(n, dtype=torch.int32, device=self.device)
        self.goal_distance = torch.zeros(n, device=self.device)
        self._events = self._no_events()
        self._step_pose: torch.Tensor | None = None
        reach = (self.agent.MAX_LINEAR + self.agent.MAX_ANGULAR * radius) / self.control_freq
        self._contact_margin = 2 * self.sim_config.scene_config.contact_offset + reach

    def _log_build(self, built: int, start: float) -> None:
        """A progress line after each eighth of a build of ``PROGRESS_MIN_ENVS`` or more."""
        n = self.num_envs
        if n >= PROGRESS_MIN_ENVS and (built % max(1, n // 8) == 0 or built == n):
            elapsed = time.perf_counter() - start
            log.info("%s: built %d of %d layouts (%.1f s)", self.LAYOUT_FAMILY, built, n, elapsed)

    def _spawn_pairs(self, free: np.ndarray, layout: Layout, env_index: int) -> np.ndarray:
        """Spawn points ``[F, 3]``: x, y and whether the point may start an episode: a goal
        at a start/goal distance the task allows exists and the footprint's gap to the
        nearest edge is at most ``START_GAP_MAX``; raises if the layout leaves no such
        start."""
        near, far = self.MIN_START_GOAL_DISTANCE, self.MAX_START_GOAL_DISTANCE
        if np.isfinite(far):
            can_start, apart = has_partner_between(free, near, far), f"{near}-{far} m"
        else:
            can_start, apart = has_distant_partner(free, near), f"{near} m"
        tight = ""
        if np.isfinite(self.START_GAP_MAX):
            gap = point_clearance(free, layout.segments()) - self.agent.footprint.bounding_radius
            can_start &= gap <= self.START_GAP_MAX
            tight = f" with the start within {self.START_GAP_MAX} m of an edge"
        if not can_start.any():
            raise ValueError(
                f"layout {env_index} (seed {self.layout_seed}, offset {self.layout_offset}) "
                f"leaves no collision-free start/goal pair {apart} apart{tight}"
            )
        return np.c_[free, can_start.astype(np.float32)]

    def _build_layout_actor(self, layout: Layout, env_index: int) -> None:
        builder = self.scene.create_actor_builder()
        for obstacle in layout.all_obstacles:
            for poly in obstacle.polygons:
                mesh = _mesh_file(poly, obstacle.height)
                builder.add_convex_collision_from_file(mesh)
                if self.scene.can_render():
                    material = sapien.render.RenderMaterial(base_color=[0.6, 0.6, 0.6, 1.0])
                    builder.add_visual_from_file(mesh, material=material)
        builder.set_scene_idxs([env_index])
        builder.initial_pose = sapien.Pose()
        builder.build_static(name=f"layout_{env_index}")

    def _no_events(self) -> dict[str, torch.Tensor]:
        false = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        return dict(
            success=false,
            collision=false,
            local_termination=false,
            budget_exhausted=false,
            progress=torch.zeros(self.num_envs, device=self.device),
        )

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        b = len(env_idx)
        start = torch.multinomial(self.spawn_can_start[env_idx].float(), 1).squeeze(1)
        start_xy = self.spawn_xy[env_idx, start]
        distance = (self.spawn_xy[env_idx] - start_xy[:, None]).norm(dim=-1)
        apart = (distance >= self.MIN_START_GOAL_DISTANCE) & (
            distance <= self.MAX_START_GOAL_DISTANCE
        )
        goal = torch.multinomial((apart & self.spawn_valid[env_idx]).float(), 1).squeeze(1)
        self.goal[env_idx] = self.spawn_xy[env_idx, goal]
        yaw = (torch.rand(b, device=self.device) * 2 - 1) * torch.pi
        self.agent.robot.set_qpos(torch.cat([start_xy, yaw[:, None]], dim=1))
        self.agent.robot.set_qvel(torch.zeros(b, 3, device=self.device))
        # new tensors, not in-place writes: infos already returned keep their values
        self.collision_count = _zeroed(self.collision_count, env_idx)
        self.goal_distance[env_idx] = (self.goal[env_idx] - start_xy).norm(dim=-1)
        self._events = {k: _zeroed(v, env_idx) for k, v in self._events.items()}

    def footprint_gap(self) -> torch.Tensor:
        """``[N]`` signed distance of the footprint to the nearest obstacle or wall edge."""
        return self._gap(self._pose2d())

    def _gap(self, pose: torch.Tensor) -> torch.Tensor:
        return self.agent.footprint.gap(pose[:, :2], pose[:, 2], self.segments, self.segment_valid)

    def _pose2d(self) -> torch.Tensor:
        """The agent's planar pose, read once per ``step()`` after the physics (nothing
        moves the robot between there and the step's end) and afresh outside a step."""
        return self.agent.pose2d if self._step_pose is None else self._step_pose

    def step(self, action):
        if action is not None:  # None: ManiSkill's step without a new action
            _check_action(action, self.num_envs)
        try:
            return super().step(action)
        finally:
            self._step_pose = None

    def _step_action(self, action):
        """Simulate one control step, then compute its events (after ManiSkill has fetched
        the GPU state). Only ``step()`` gets here, so resets never count collisions."""
        before = self.agent.pose2d if self.contact_model == "stall" else None
        action = super()._step_action(action)
        pose = self.agent.pose2d
        collision = self._collision(self._gap(pose))
        if before is not None:
            pose = self._stall(collision, before, pose)
        self._step_pose = pose
        self._update_events(pose, collision)
        return action

    def _stall(
        self, collision: torch.Tensor, before: torch.Tensor, pose: torch.Tensor
    ) -> torch.Tensor:
        """Stage-like stall: put every base that collided in this step back to its planar
        pose ``before`` the step, at rest, and return the poses after the step.

        Masked writes over the whole batch (no loop over envs); on the GPU they are applied
        to PhysX and fetched back, so links, velocities and the next step start from the
        restored state. The CPU backend (one env per process) skips the writes when nothing
        collided.
        """
        if not self.gpu_sim_enabled and not collision.any():
            return pose
        hit = collision[:, None]
        robot = self.agent.robot
        restored = torch.where(hit, before, pose)
        robot.set_qpos(restored)
        robot.set_qvel(torch.where(hit, 0.0, robot.get_qvel()))
        if self.gpu_sim_enabled:
            self.scene._gpu_apply_all()
            self.scene.px.gpu_update_articulation_kinematics()
            self.scene._gpu_fetch_all()
        return restored

    def _update_events(self, pose: torch.Tensor, collision: torch.Tensor) -> None:
        """The step's events from the base's pose at the end of the step (after a stall,
        the restored pose) and its collision flags."""
        distance = torch.linalg.vector_norm(self.goal - pose[:, :2], dim=-1)
        self.collision_count = self.collision_count + collision
        exhausted = collision & (self.collision_count >= self.collision_budget)
        self._events = dict(
            success=(distance < self.GOAL_RADIUS) & ~collision,
            collision=collision,
            local_termination=collision ^ exhausted,  # exhausted only where collision
            budget_exhausted=exhausted,
            progress=self.goal_distance - distance,
        )
        self.goal_distance = distance

    def _collision(self, gap: torch.Tensor) -> torch.Tensor:
        """``[N]`` contact force above the threshold, or footprint overlap (``gap`` below
        ``-PENETRATION_TOLERANCE``).

        On both backends the contact query sees only the last physics substep of the
        control step: a touch in an earlier substep that has come apart by the last one is
        not counted. The overlap backstop catches a base that ends the step more than
        ``PENETRATION_TOLERANCE`` inside an obstacle or a wall whatever the query reports.

        On the CPU backend the contact query (ManiSkill's Python loop over PhysX's
        contacts) is skipped while every footprint is clear by ``_contact_margin``, both
        shapes' contact offsets plus one control step of travel at top speed (the velocity
        drive does not push the base past its target speed): the base was then beyond
        PhysX's contact distance for the whole step, so it had no contact. On the GPU the
        query always runs, batched over envs; SAPIEN copies the scene's contact count to the
        host for it, so it synchronises with the GPU once per step.
        """
        overlap = gap < -self.PENETRATION_TOLERANCE
        if not self.gpu_sim_enabled and gap.min().item() > self._contact_margin:
            return overlap
        return overlap | (self.agent.contact_force() > self.CONTACT_FORCE_THRESHOLD)

    def evaluate(self) -> dict[str, Any]:
        # the event tensors and counts are replaced, never written in place, so the info
        # can hold them without copies
        pose = self._pose2d()
        heading = wrap_angle(pose[:, 2])
        return dict(
            **self._events,
            fail=self._events["budget_exhausted"],
            collision_count=self.collision_count,
            heading=heading,
            pose=torch.cat([pose[:, :2], heading[:, None]], dim=1),
        )

    def lidar(self) -> torch.Tensor:
        """``[N, num_beams]`` LiDAR ranges from the base centre, beam 0 straight ahead."""
        pose = self._pose2d()
        angles = pose[:, 2:3] + self.beam_angles[None]
        return cast_rays(pose[:, :2], angles, self.segment_planes, self.lidar_range)

    def _get_obs_state_dict(self, info: dict):
        pose = self._pose2d()
        to_goal = self.goal - pose[:, :2]
        bearing = wrap_angle(torch.atan2(to_goal[:, 1], to_goal[:, 0]) - pose[:, 2])
        nav = torch.cat(
            [
                self.lidar(),
                torch.linalg.vector_norm(to_goal, dim=-1, keepdim=True),
                bearing[:, None],
                self.agent.body_velocity(pose[:, 2]),
            ],
            dim=1,
        )
        return dict(nav=nav)

    def compute_dense_reward(self, obs: Any, action: torch.Tensor, info: dict):
        reward = self.PROGRESS_SCALE * info["progress"]
        reward = torch.where(info["success"], self.SUCCESS_REWARD, reward)
        return torch.where(info["collision"], self.COLLISION_REWARD, reward)


def _check_action(action, num_envs: int) -> None:
    """Reject wrong-shape actions with a clear message. The agent rejects NaN and inf, after
    ManiSkill's cast to float32 (so finite float64 values beyond its range count as inf)."""
    shape = tuple(torch.as_tensor(action).shape)
    if shape not in ((num_envs, 2), (2,)):
        raise ValueError(f"action must have shape ({num_envs}, 2) or (2,), got {shape}")


@register_env("MCBNavUnseen-v0", max_episode_steps=MAX_EPISODE_STEPS)
class MCBNavUnseenEnv(MCBNavEnv):
    """
    **Task Description:**
    The navigation task of ``MCBNav-v0`` in an obstacle family never used in training:
    U-shapes, triangles, concave blobs, thin walls and small posts, denser, with the
    narrow passage as a short corridor between two parallel walls.

    **Randomizations:** as ``MCBNav-v0``.

    **Success Conditions:** as ``MCBNav-v0``.
    """

    LAYOUT_FAMILY = "unseen"
