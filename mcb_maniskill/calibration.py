"""Task calibration: how often a uniformly random policy collides in each task."""

from __future__ import annotations

import torch

from .vec_env import make_single_env


def random_collision_rate(env_id: str, layouts: int, steps: int) -> tuple[float, int]:
    """Collisions per step of uniform random actions in [-1, 1]^2 under SCR (K = 1, reset
    on every collision, success or timeout), ``steps`` steps on each of ``layouts``
    layouts (layout offsets 0, 1, ...), seeded so the numbers repeat exactly; returns
    the rate and the number of episodes that ended."""
    if layouts < 1 or steps < 1:
        raise ValueError(f"layouts and steps must be >= 1, got {layouts}, {steps}")
    collisions = episodes = 0
    for offset in range(layouts):
        env = make_single_env(env_id, collision_budget=1, layout_offset=offset)
        gen = torch.Generator().manual_seed(offset)
        env.reset(seed=offset)
        for i in range(steps):
            _, _, terminated, truncated, info = env.step(torch.rand(1, 2, generator=gen) * 2 - 1)
            collisions += int(info["collision"].item())
            if terminated or truncated:
                episodes += 1
                env.reset(seed=1000 * offset + i + 1)
        env.close()
    return collisions / (layouts * steps), episodes
