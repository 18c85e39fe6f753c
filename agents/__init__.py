"""Code-defined ManiSkill mobile-base agents; importing this package registers them."""

from .mobile_base import (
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
