"""Support selection (Selvan & Sen 2023, sec. 3.2-3.4).

Given the posture predicted without auxiliary support, decide whether support is needed, find
the counter-moment axis and pivot, the feasible SRF directions, the feasible planar and
cylindrical features, the features reachable by each free limb, target sites and support
regions, and the contact sets to solve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dhm_posture.errors import DhmPostureError

__all__ = ["SelectionError", "SelectionOptions"]


class SelectionError(DhmPostureError, ValueError):
    """Support-selection options are malformed."""


@dataclass(frozen=True)
class SelectionOptions:
    """Options of support selection.

    Attributes:
        support_sites: body sites that may take support (the task's end-effector and the root
            foot are left out automatically).
        max_feature_distance: features farther than this from the pelvis are ignored [m].
        effort_threshold: support is needed when a monitored joint's effort lambda exceeds it
            (sec. 3.2.1: torso for standing tasks, knees for sitting).
        eps0: tolerance of the feasible-direction set S, ``|x . a| < eps0`` (sec. 3.2.2).
        edges_per_feature: target sites on the x nearest edges of a planar feature (sec. 3.4).
        max_contact_sets: at most this many contact sets are solved (best-ranked by distance).
        duplicate_tolerance_deg: postures whose joint angles differ by less than this RMS [deg]
            and use the same supports are duplicates.
        collision_free: enforce body-environment separation outside the designated contacts.
        collision_tolerance: allowed penetration depth [m].
    """

    support_sites: tuple[str, ...] = ("l_palm", "r_palm", "l_sole", "r_sole")
    max_feature_distance: float = 1.5
    effort_threshold: float = 0.5
    eps0: float = 0.5
    edges_per_feature: int = 2
    max_contact_sets: int = 12
    duplicate_tolerance_deg: float = 3.0
    collision_free: bool = True
    collision_tolerance: float = 0.005

    def __post_init__(self) -> None:
        for name in ("max_feature_distance", "effort_threshold", "eps0", "duplicate_tolerance_deg",
                     "collision_tolerance"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise SelectionError(f"selection.{name}={v!r} must be a finite number >= 0")
        if not 0 < self.eps0 < 1:
            raise SelectionError(f"selection.eps0={self.eps0!r} must be in (0, 1)")
        for name in ("edges_per_feature", "max_contact_sets"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise SelectionError(f"selection.{name}={v!r} must be an integer >= 1")
        object.__setattr__(self, "support_sites", tuple(self.support_sites))
