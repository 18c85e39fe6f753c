"""Budget-aware transition construction (paper: Algorithm 1 and the pose-change filter).

For each env and step, given the step's event flags, :class:`TransitionBuilder` decides the
terminal flag ``d_t`` used for value learning and whether the transition goes to the replay
buffer. Everything is batched over envs and stays on the env device.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import torch
from torch import Tensor

EARLY_STEPS = 5_000
"""Env steps (summed over envs) of the early window in which :class:`ReplayStats` also counts
episodes and collisions: how a budget shapes the data while the policy is still poor. Where
``eval_every`` and ``num_envs`` divide it (the protocols' settings), every episode of the
window ends inside it, at an evaluation boundary at the latest."""


def _ratio(num: int, den: int) -> float:
    return num / den if den > 0 else 0.0


@dataclass
class ReplayStats:
    """Running replay counts over a run (0-d int64 tensors on the builder's device).

    Kept as tensors so that :meth:`TransitionBuilder.step` never synchronises with the host;
    :meth:`to_dict` converts them to plain python numbers.
    """

    transitions: Tensor
    candidates: Tensor
    pf_filtered: Tensor
    stored: Tensor
    stored_collisions: Tensor
    episodes: Tensor  # training episodes ended (success, budget spent, timeout or boundary)
    early_episodes: Tensor  # of those, the ones ended within the first EARLY_STEPS
    early_collisions: Tensor  # collision steps within the first EARLY_STEPS
    local_collisions: Tensor  # collisions after which the episode goes on (budget left)
    repeat_collisions: Tensor  # collisions right after a local one of the same episode

    @classmethod
    def zeros(cls, device: torch.device | str) -> ReplayStats:
        return cls(*(torch.zeros((), dtype=torch.int64, device=device) for _ in fields(cls)))

    @classmethod
    def from_state(cls, state: dict[str, Any], device: torch.device) -> ReplayStats:
        """Rebuild from :meth:`TransitionBuilder.state_dict`. Counters that a checkpoint
        written before they existed lacks start at 0, so a run resumed from one counts its
        episodes and repeats from the resume on."""
        return cls(
            *(
                torch.as_tensor(state.get(f.name, 0), dtype=torch.int64, device=device).clone()
                for f in fields(cls)
            )
        )

    def to_dict(self) -> dict[str, int | float]:
        """Totals and the paper's replay-table ratios (0.0 where the denominator is 0)."""
        n = {f.name: int(getattr(self, f.name)) for f in fields(self)}
        return {
            "transitions": n["transitions"],
            "collision_candidates": n["candidates"],
            "pf_filtered": n["pf_filtered"],
            "stored": n["stored"],
            "stored_collisions": n["stored_collisions"],
            "candidate_ratio": _ratio(n["candidates"], n["transitions"]),
            "pf_filtered_ratio": _ratio(n["pf_filtered"], n["candidates"]),
            "stored_collision_ratio": _ratio(n["stored_collisions"], n["stored"]),
            "episodes": n["episodes"],
            "early_window_steps": EARLY_STEPS,
            "early_episodes": n["early_episodes"],
            "early_collisions": n["early_collisions"],
            "early_collisions_per_episode": _ratio(n["early_collisions"], n["early_episodes"]),
            "local_collisions": n["local_collisions"],
            "repeat_collisions": n["repeat_collisions"],
            "repeat_share": _ratio(n["repeat_collisions"], n["local_collisions"]),
        }


class TransitionBuilder:
    """Terminal flags and store masks for multi-collision-budget training, batched over envs.

    Rules, per env and step (the events come from the env's ``info``):

    - ``d_t = success | collision``. Timeouts are truncations, not terminal: the trainer
      bootstraps from the true final observation.
    - Bridge: if the previous step of the same episode was a collision and this step is not,
      the transition is not stored. This includes a success or a timeout right after a
      collision, as in Algorithm 1.
    - Pose-change filter (only when ``pf_tau_deg`` is given). Interpretation of the paper's
      ``|atan2(sin(h_t - h_{t-1}), cos(h_t - h_{t-1}))| >= tau``: ``h_t`` is the robot yaw
      after this collision step and ``h_{t-1}`` is the yaw after the *previous collision of
      the same episode*, whether that collision was stored or filtered (not the yaw of the
      previous control step). A collision transition is stored only if the wrapped change is
      at least ``tau``; the first collision of an episode is always stored. Filtered
      collisions still count as collisions for the bridge rule and keep ``d_t = 1``.
    - ``done`` (global reset after this step) clears the env's state after the step is
      processed, so the next step starts a fresh episode. K = 1 needs no special case: the
      env resets on the first collision.
    """

    def __init__(self, num_envs: int, device: torch.device | str, pf_tau_deg: float | None = None):
        self.num_envs = num_envs
        self.device = torch.device(device)
        self.pf_tau = None if pf_tau_deg is None else math.radians(pf_tau_deg)
        self.prev_collision = torch.zeros(num_envs, dtype=torch.bool, device=self.device)
        self.has_collision_heading = torch.zeros(num_envs, dtype=torch.bool, device=self.device)
        self.collision_heading = torch.zeros(num_envs, dtype=torch.float32, device=self.device)
        self.stats = ReplayStats.zeros(self.device)

    def _check(self, name: str, x: Tensor) -> Tensor:
        if x.shape != (self.num_envs,):
            raise ValueError(f"{name} must have shape ({self.num_envs},), got {tuple(x.shape)}")
        return x.to(self.device)

    def step(
        self, success: Tensor, collision: Tensor, heading: Tensor, done: Tensor
    ) -> tuple[Tensor, Tensor]:
        """Process one env step for all envs.

        Args:
            success, collision, done: bool [N]; ``done`` means the env is globally reset after
                this step (terminated or truncated).
            heading: float [N], robot yaw in radians after the step.

        Returns:
            ``(terminal, store)``: ``d_t`` as float32 [N] and the replay store mask, bool [N].
        """
        success = self._check("success", success).bool()
        collision = self._check("collision", collision).bool()
        done = self._check("done", done).bool()
        heading = self._check("heading", heading).to(torch.float32)

        terminal = success | collision
        bridge = self.prev_collision & ~collision
        store = ~bridge
        pf_drop = torch.zeros_like(collision)
        if self.pf_tau is not None:
            delta = heading - self.collision_heading
            change = torch.atan2(torch.sin(delta), torch.cos(delta)).abs()
            pf_drop = collision & self.has_collision_heading & (change < self.pf_tau)
            store = store & ~pf_drop

        s = self.stats
        early = s.transitions < EARLY_STEPS  # 0-d bool tensor: no host sync
        ended, collided = done.sum(), collision.sum()
        s.transitions += self.num_envs
        s.candidates += collided
        s.pf_filtered += pf_drop.sum()
        s.stored += store.sum()
        s.stored_collisions += (store & collision).sum()
        s.episodes += ended
        s.early_episodes += ended * early
        s.early_collisions += collided * early
        s.local_collisions += (collision & ~done).sum()
        s.repeat_collisions += (self.prev_collision & collision).sum()

        self.collision_heading = torch.where(collision, heading, self.collision_heading)
        self.has_collision_heading = (self.has_collision_heading | collision) & ~done
        self.prev_collision = collision & ~done
        return terminal.to(torch.float32), store

    def state_dict(self) -> dict[str, Any]:
        """Per-env state and running stats, for resumable training."""
        return {
            "prev_collision": self.prev_collision.clone(),
            "has_collision_heading": self.has_collision_heading.clone(),
            "collision_heading": self.collision_heading.clone(),
            "stats": {f.name: getattr(self.stats, f.name).clone() for f in fields(ReplayStats)},
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for name in ("prev_collision", "has_collision_heading", "collision_heading"):
            value = state[name]
            if value.shape != (self.num_envs,):
                raise ValueError(f"{name}: expected ({self.num_envs},), got {tuple(value.shape)}")
            setattr(self, name, value.to(self.device, getattr(self, name).dtype).clone())
        self.stats = ReplayStats.from_state(state["stats"], self.device)
