"""Result objects of the posture solver: plain dataclasses that serialise to JSON."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

__all__ = ["REASONS", "ContactResult", "PostureResult", "StageResult", "Status", "json_safe"]

Status = Literal["feasible", "infeasible"]
#: reason codes of an infeasible result
REASONS = ("unreachable", "rom", "unstable", "over-strength", "friction", "collision", "no-benefit", "solver")


@dataclass(frozen=True)
class StageResult:
    """Statistics of one optimisation stage (one start).

    Attributes:
        stage: ``"ik"``, ``"stability"`` or ``"effort"``.
        start: index of the starting posture that produced it.
        success: the solver reported success and the stage's goal is met.
        return_status: the solver's own status string.
        iterations: solver iterations.
        wall_time_s: wall time [s].
        objective: final objective value.
        max_violation: largest constraint violation at the end.
        lambda_overall: overall effort at the stage's final point.
    """

    stage: str
    start: int
    success: bool
    return_status: str
    iterations: int
    wall_time_s: float
    objective: float
    max_violation: float
    lambda_overall: float = float("nan")


@dataclass(frozen=True)
class ContactResult:
    """One auxiliary support contact of a posture.

    Attributes:
        site: body site.
        surface: surface name.
        surface_params: (u, v) or (s, psi) of the contact on the surface.
        position: contact point (centre of pressure for area contacts) [m], world.
        normal: surface normal at the contact (world).
        force: support reaction force on the body [N], world.
        normal_force: its component along the normal [N].
        tangential_force: magnitude of its tangential part [N].
        friction_angle_deg: angle between force and normal [deg] (beta of the paper).
        mu: friction coefficient; the force is inside the cone when tan(beta) <= mu.
        free_moment: torsional (free) moment about the normal at the centre of pressure [N m]
            (area contacts: soles; 0 for point contacts).
        region: the support region the contact was allowed in [m], world: the polygon's corners
            of a planar region, the axis end points of a cylinder.
    """

    site: str
    surface: str
    surface_params: list[float]
    position: list[float]
    normal: list[float]
    force: list[float]
    normal_force: float
    tangential_force: float
    friction_angle_deg: float
    mu: float
    free_moment: float = 0.0
    region: list[list[float]] = field(default_factory=list)


@dataclass
class PostureResult:
    """A predicted posture, or the reason why none is feasible.

    All vectors are world-frame, SI units; angles in radians unless the name says ``_deg``.
    For an infeasible result the posture fields hold the best iterate reached (for inspection).
    ``task`` records the task solved: ``end_effector``, ``target_position``, ``target_z_axis``,
    ``target_x_axis`` (or None), ``force`` and ``moment`` exerted by the body on the environment
    [N, N m] (empty when there was no task). ``validation`` holds the figures of a time-domain
    validation when one was run (``dhm-posture validate``; see :mod:`dhm_posture.dynamics.validate`).
    """

    status: Status
    reason: str = ""
    reason_code: str = ""
    joint_angles: dict[str, float] = field(default_factory=dict)
    segment_frames: dict[str, list[list[float]]] = field(default_factory=dict)
    root: str = ""
    contacts: list[ContactResult] = field(default_factory=list)
    ground_reaction_force: list[float] = field(default_factory=list)
    ground_reaction_free_moment: float = 0.0
    zmp: list[float] = field(default_factory=list)
    com: list[float] = field(default_factory=list)
    base_of_support: list[list[float]] = field(default_factory=list)
    fsr: list[list[float]] = field(default_factory=list)
    fsr_margin_m: float = float("nan")
    equilibrium_margin: float = float("nan")
    equilibrium_residual: float = float("nan")
    torques: dict[str, float] = field(default_factory=dict)
    lambda_dof: dict[str, float] = field(default_factory=dict)
    lambda_joint: dict[str, float] = field(default_factory=dict)
    lambda_overall: float = float("nan")
    task_position_error_m: float = float("nan")
    task_angle_error_deg: float = float("nan")
    stages: list[StageResult] = field(default_factory=list)
    solve_time_s: float = 0.0
    backend: str = ""
    force_model: str = ""
    manikin: dict[str, Any] = field(default_factory=dict)
    task: dict[str, Any] = field(default_factory=dict)
    validation: dict[str, Any] = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        """True when ``status == "feasible"``."""
        return self.status == "feasible"

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-compatible)."""
        return asdict(self)

    def to_json(self, **kwargs: Any) -> str:
        """JSON text; NaN and infinities are written as JSON ``null``."""
        return json.dumps(json_safe(self.to_dict()), **kwargs)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PostureResult:
        """Inverse of :meth:`to_dict`."""
        d = dict(data)
        d["contacts"] = [ContactResult(**c) for c in d.get("contacts", [])]
        d["stages"] = [StageResult(**{k: (float("nan") if v is None else v) for k, v in s.items()})
                       for s in d.get("stages", [])]
        for k in ("fsr_margin_m", "equilibrium_margin", "equilibrium_residual", "lambda_overall",
                  "task_position_error_m", "task_angle_error_deg"):
            if d.get(k) is None:
                d[k] = float("nan")
        return cls(**d)

    @classmethod
    def from_json(cls, text: str) -> PostureResult:
        """Inverse of :meth:`to_json`."""
        return cls.from_dict(json.loads(text))


def json_safe(v: Any) -> Any:
    """``v`` with NaN and infinities (at any depth of dicts, lists, tuples) replaced by ``None``."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [json_safe(x) for x in v]
    return v
