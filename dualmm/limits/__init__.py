"""Limits: constraints on the velocity v computed from a configuration (the limit seam)."""

from __future__ import annotations

from .collision_avoidance import CollisionAvoidanceLimit
from .limit import Limit

__all__ = ["CollisionAvoidanceLimit", "Limit"]
