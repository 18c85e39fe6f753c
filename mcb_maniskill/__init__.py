"""mcb-maniskill: Multi-Collision reset Budget (MCB) for mapless LiDAR navigation RL.

The env API loads on first use (PEP 562), so that :mod:`mcb_maniskill.deploy` imports
with numpy alone, without torch or ManiSkill.
"""

import importlib
import warnings

# SAPIEN warns on import where the system has no libvulkan and then uses the copy it ships.
# Nothing here renders (render_backend="none"), so that line would only clutter every command.
warnings.filterwarnings("ignore", "Failed to find system libvulkan", UserWarning)

__all__ = ["StepResult", "VecEnv", "make_vec_env"]


def __getattr__(name: str):
    if name in __all__:
        return getattr(importlib.import_module(".vec_env", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
