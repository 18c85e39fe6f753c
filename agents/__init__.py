"""Code-defined ManiSkill mobile-base agents; importing this package registers them."""

from .mobile_base import DiskFootprint, MobileBase, TurtleBot2

__all__ = ["DiskFootprint", "MobileBase", "TurtleBot2"]
