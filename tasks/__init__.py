"""ManiSkill navigation tasks; importing this package registers MCBNav-v0,
MCBNavUnseen-v0 and the hard pairs MCBNavHard-v0 / MCBNavHardUnseen-v0, MCBNavHard-v1 /
MCBNavHardUnseen-v1, MCBNavHard-v2 / MCBNavHardUnseen-v2, MCBNavHard-v3 /
MCBNavHardUnseen-v3, MCBNavHard-v4 / MCBNavHardUnseen-v4, MCBNavHard-v5 /
MCBNavHardUnseen-v5 and MCBNavHard-v6 / MCBNavHardUnseen-v6."""

import agents  # noqa: F401  (registers the robots the tasks use)

from .mcb_nav import MAX_EPISODE_STEPS, MCBNavEnv, MCBNavUnseenEnv
from .mcb_nav_hard import (
    MCBNavHardDenseEnv,
    MCBNavHardDenseUnseenEnv,
    MCBNavHardEnv,
    MCBNavHardNearEnv,
    MCBNavHardNearUnseenEnv,
    MCBNavHardShortEnv,
    MCBNavHardShortUnseenEnv,
    MCBNavHardSparseEnv,
    MCBNavHardSparseUnseenEnv,
    MCBNavHardTightEnv,
    MCBNavHardTightUnseenEnv,
    MCBNavHardUnseenEnv,
    MCBNavHardWideEnv,
    MCBNavHardWideUnseenEnv,
)

__all__ = [
    "MAX_EPISODE_STEPS",
    "MCBNavEnv",
    "MCBNavHardDenseEnv",
    "MCBNavHardDenseUnseenEnv",
    "MCBNavHardEnv",
    "MCBNavHardNearEnv",
    "MCBNavHardNearUnseenEnv",
    "MCBNavHardShortEnv",
    "MCBNavHardShortUnseenEnv",
    "MCBNavHardSparseEnv",
    "MCBNavHardSparseUnseenEnv",
    "MCBNavHardTightEnv",
    "MCBNavHardTightUnseenEnv",
    "MCBNavHardUnseenEnv",
    "MCBNavHardWideEnv",
    "MCBNavHardWideUnseenEnv",
    "MCBNavUnseenEnv",
]
