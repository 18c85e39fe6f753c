"""Glue between the navigation envs and :class:`~mcb_maniskill.recording.EpisodeRecorder`:
one recorder per episode of sub-env 0 of a (batched) navigation env."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import torch

from .recording import EpisodeRecorder


class SubEnvRecorder:
    """Records the episode that sub-env 0 of ``env`` has just been reset into."""

    def __init__(self, env: gym.Env, path: Path, name: str):
        base = env.unwrapped
        self.dt = base.control_timestep
        self.num_beams = base.num_beams
        self.t = 0
        self.recorder = EpisodeRecorder(
            path,
            [(o.polygons, o.height) for o in base.layouts[0].all_obstacles],
            robot_outline=base.agent.footprint.outline(),
            goal=base.goal[0].cpu().numpy(),
            goal_radius=base.GOAL_RADIUS,
            beam_angles=base.beam_angles.cpu().numpy(),
            max_range=base.lidar_range,
            episode_name=name,
        )

    def log(
        self,
        obs: torch.Tensor,
        action: torch.Tensor,
        reward: torch.Tensor,
        terminated: torch.Tensor,
        truncated: torch.Tensor,
        info: dict[str, torch.Tensor],
    ) -> None:
        """Buffer one step of sub-env 0: ``obs`` is the true observation after the step and
        ``info`` the step's own info (with ``pose``), all batch-first."""
        self.recorder.log_step(
            t=self.t,
            sim_time=(self.t + 1) * self.dt,
            pose=info["pose"][0],
            ranges=obs[0, : self.num_beams],
            action=action[0],
            v=obs[0, -2],
            w=obs[0, -1],
            reward=reward[0],
            collision_count=info["collision_count"][0],
            collision=info["collision"][0],
            local_termination=info["local_termination"][0],
            budget_exhausted=info["budget_exhausted"][0],
            success=info["success"][0],
            timeout=truncated[0],
            reset=terminated[0] | truncated[0],
        )
        self.t += 1

    def close(self) -> Path:
        return self.recorder.close()
