"""Plant-side definitions: the pneumatic rig's model and its parameter schema."""

from .pneumatic import PARAMETERS, build_pneumatic, parse_pneumatic

__all__ = ["PARAMETERS", "build_pneumatic", "parse_pneumatic"]
