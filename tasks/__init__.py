"""ManiSkill navigation tasks; importing this package registers MCBNav-v0 and MCBNavUnseen-v0."""

import agents  # noqa: F401  (registers the robots the tasks use)

from .mcb_nav import MAX_EPISODE_STEPS, MCBNavEnv, MCBNavUnseenEnv

__all__ = ["MAX_EPISODE_STEPS", "MCBNavEnv", "MCBNavUnseenEnv"]
