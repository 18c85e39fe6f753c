"""mcb-maniskill: Multi-Collision reset Budget (MCB) for mapless LiDAR navigation RL."""

from .vec_env import StepResult, VecEnv, make_vec_env

__all__ = ["StepResult", "VecEnv", "make_vec_env"]
