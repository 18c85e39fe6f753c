"""Code-defined ManiSkill mobile-base agents; importing this package registers them."""

import warnings

# SAPIEN's libvulkan warning, silenced before SAPIEN loads (the reason: mcb_maniskill/__init__)
warnings.filterwarnings("ignore", "Failed to find system libvulkan", UserWarning)

from .mobile_base import (  # noqa: E402  (after the filter: this imports SAPIEN)
    BoxFootprint,
    DiskFootprint,
    Footprint,
    Go2,
    MobileBase,
    RectBase,
    ScoutMini,
    TurtleBot2,
)

__all__ = [
    "BoxFootprint",
    "DiskFootprint",
    "Footprint",
    "Go2",
    "MobileBase",
    "RectBase",
    "ScoutMini",
    "TurtleBot2",
]
