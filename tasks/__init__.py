"""ManiSkill navigation tasks; importing this package registers MCBNav-v0,
MCBNavUnseen-v0, MCBNavHard-v0 and MCBNavHardUnseen-v0."""

import agents  # noqa: F401  (registers the robots the tasks use)

from .mcb_nav import (
    MAX_EPISODE_STEPS,
    MCBNavEnv,
    MCBNavHardEnv,
    MCBNavHardUnseenEnv,
    MCBNavUnseenEnv,
)

__all__ = [
    "MAX_EPISODE_STEPS",
    "MCBNavEnv",
    "MCBNavHardEnv",
    "MCBNavHardUnseenEnv",
    "MCBNavUnseenEnv",
]
