"""Observational body angles of a posture, as RULA and REBA read them off a figure.

Joint-relative angles come from the model's DOFs (elbow, wrist, forearm, neck relative to the
thorax, trunk twist and side-bend as the sum of the lumbar and thoracic DOFs, shoulder elevation
from the sternoclavicular joint); the trunk inclination and the upper-arm direction are measured
geometrically from the segment frames:

- trunk flexion: inclination of the thorax's long (z) axis from the vertical, in the sagittal plane
  of the pelvis' heading (positive forward);
- upper arm: direction shoulder -> elbow in the thorax frame; elevation is its angle from hanging
  down, abduction its angle out of the thorax's sagittal plane (outward positive), and it is
  "extended" when it points more backward than sideways.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from dhm_posture.assess._common import AssessmentError, frame
from dhm_posture.assess._data import load_table
from dhm_posture.solve.result import PostureResult

__all__ = ["ArmAngles", "BodyAngles", "body_angles"]

_SEATED_SITES = ("pelvis_seat", "r_ischium", "l_ischium", "r_thigh_back", "l_thigh_back")


@dataclass(frozen=True)
class ArmAngles:
    """Angles [deg] and flags of one arm.

    Attributes:
        upper_arm_elevation_deg: angle of the upper arm from hanging down (0-180).
        upper_arm_abduction_deg: angle out of the sagittal plane, outward positive.
        upper_arm_extended: the arm points backward (extension) rather than forward/sideways.
        shoulder_elevation_deg: sternoclavicular elevation (shoulder raised).
        shoulder_rotation_deg: humeral rotation (internal positive).
        elbow_flexion_deg: elbow flexion.
        pronation_deg: forearm pronation (negative: supination).
        wrist_flexion_deg: wrist flexion (negative: extension).
        wrist_deviation_deg: wrist ulnar (+) / radial (-) deviation.
        across_midline: the wrist is on the other side of the thorax's mid-sagittal plane.
        out_to_side: the wrist is lateral of the shoulder by more than ``out_to_side_m``.
        supported: the hand of this arm takes support (a contact at its palm or grip).
    """

    upper_arm_elevation_deg: float
    upper_arm_abduction_deg: float
    upper_arm_extended: bool
    shoulder_elevation_deg: float
    shoulder_rotation_deg: float
    elbow_flexion_deg: float
    pronation_deg: float
    wrist_flexion_deg: float
    wrist_deviation_deg: float
    across_midline: bool
    out_to_side: bool
    supported: bool


@dataclass(frozen=True)
class BodyAngles:
    """Body angles [deg] and support flags of a posture (see the module docstring).

    Attributes:
        arms: per side (``"r"``, ``"l"``) the :class:`ArmAngles`.
        trunk_flexion_deg: thorax inclination from vertical (forward positive).
        trunk_lateral_deg: lumbar + thoracic lateral bend.
        trunk_rotation_deg: lumbar + thoracic rotation.
        neck_flexion_deg, neck_lateral_deg, neck_rotation_deg: neck DOFs (relative to the thorax).
        knee_flexion_deg: per side.
        feet_supported: number of feet on the floor or a support (0-2).
        seated: the pelvis or thighs take support (a seat contact).
        weight_even: both feet carry at least ``min_foot_share`` of the floor load (True when the
            result has no support forces to tell).
    """

    arms: dict[str, ArmAngles]
    trunk_flexion_deg: float
    trunk_lateral_deg: float
    trunk_rotation_deg: float
    neck_flexion_deg: float
    neck_lateral_deg: float
    neck_rotation_deg: float
    knee_flexion_deg: dict[str, float] = field(default_factory=dict)
    feet_supported: int = 2
    seated: bool = False
    weight_even: bool = True

    def to_dict(self) -> dict[str, Any]:
        """Plain dict."""
        return asdict(self)


def _a(result: PostureResult, name: str) -> float:
    try:
        return math.degrees(result.joint_angles[name])
    except KeyError:
        raise AssessmentError(f"result.joint_angles has no DOF {name!r}") from None


def body_angles(result: PostureResult) -> BodyAngles:
    """Observational body angles of ``result`` (see the module docstring)."""
    th = load_table("rula")["thresholds"]
    Tth = frame(result, "thorax")
    Rth, oth = Tth[:3, :3], Tth[:3, 3]
    zw = np.array([0.0, 0.0, 1.0])
    xp = frame(result, "pelvis")[:3, 0]
    h = xp - (xp @ zw) * zw
    if np.linalg.norm(h) < 1e-9:
        raise AssessmentError("the pelvis faces straight up or down; the trunk flexion is undefined")
    h /= np.linalg.norm(h)
    zt = Rth[:, 2]
    trunk_flex = math.degrees(math.atan2(float(zt @ h), float(zt @ zw)))
    sites = {c.site for c in result.contacts}
    arms = {}
    for side in ("r", "l"):
        out = -1.0 if side == "r" else 1.0  # lateral direction along the thorax y axis
        S = frame(result, f"{side}_upper_arm")[:3, 3]
        E = frame(result, f"{side}_forearm")[:3, 3]
        W = frame(result, f"{side}_hand")[:3, 3]
        v = Rth.T @ (E - S)
        v /= np.linalg.norm(v)
        lat = out * float(v[1])
        elev = math.degrees(math.acos(float(np.clip(-v[2], -1.0, 1.0))))
        abd = math.degrees(math.asin(float(np.clip(lat, -1.0, 1.0))))
        extended = bool(v[0] < -1e-6 and abs(v[0]) > max(lat, 0.0))
        wl = out * float((Rth.T @ (W - oth))[1])      # wrist lateral of the mid-sagittal plane
        sl = out * float((Rth.T @ (S - oth))[1])      # shoulder lateral of it
        arms[side] = ArmAngles(
            upper_arm_elevation_deg=elev, upper_arm_abduction_deg=abd, upper_arm_extended=extended,
            shoulder_elevation_deg=_a(result, f"{side}_sternoclavicular_elevation"),
            shoulder_rotation_deg=_a(result, f"{side}_shoulder_rotation"),
            elbow_flexion_deg=_a(result, f"{side}_elbow_flexion"),
            pronation_deg=_a(result, f"{side}_elbow_pronation"),
            wrist_flexion_deg=_a(result, f"{side}_wrist_flexion"),
            wrist_deviation_deg=_a(result, f"{side}_wrist_deviation"),
            across_midline=wl < 0.0, out_to_side=(wl - sl) > th["out_to_side_m"],
            supported=bool({f"{side}_palm", f"{side}_grip"} & sites))
    root = result.root or "pelvis"
    feet = {s for s in ("r", "l") if root == f"{s}_foot" or f"{s}_sole" in sites}
    seated = bool(set(_SEATED_SITES) & sites)
    even = True
    if len(feet) == 2 and len(result.ground_reaction_force) == 3 and result.ground_reaction_force[2] > 0:
        total = float(result.ground_reaction_force[2])
        other = sum(c.normal_force for c in result.contacts if c.site.endswith("_sole") and c.surface == "floor")
        share = other / total
        even = min(share, 1.0 - share) >= th["min_foot_share"]
    elif len(feet) < 2:
        even = False
    return BodyAngles(
        arms=arms, trunk_flexion_deg=trunk_flex,
        trunk_lateral_deg=_a(result, "lumbar_lateral_bend") + _a(result, "thoracic_lateral_bend"),
        trunk_rotation_deg=_a(result, "lumbar_rotation") + _a(result, "thoracic_rotation"),
        neck_flexion_deg=_a(result, "neck_flexion"), neck_lateral_deg=_a(result, "neck_lateral_bend"),
        neck_rotation_deg=_a(result, "neck_rotation"),
        knee_flexion_deg={s: _a(result, f"{s}_knee_flexion") for s in ("r", "l")},
        feet_supported=len(feet), seated=seated, weight_even=even)
