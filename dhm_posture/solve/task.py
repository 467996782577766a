"""Task, support and stance descriptions (the inputs of :func:`dhm_posture.predict_posture`).

All vectors are world-frame, SI units. A task asks an end-effector site to reach a target and
optionally to exert a force; supports name a body site and a surface it may take support on; the
stance says what the primary support (the root of the kinematic tree) is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from dhm_posture.contact.forces import FORCE_MODELS, ForceModel
from dhm_posture.contact.surfaces import Cylinder, PlanarRegion, Surface
from dhm_posture.errors import DhmPostureError

__all__ = ["SolverOptions", "Stance", "SupportContact", "Target", "Task", "TaskDefinitionError", "Weights"]


class TaskDefinitionError(DhmPostureError, ValueError):
    """A task, support, stance or option is malformed; the message names the field."""


def _vec3(name: str, v: object, *, unit: bool = False) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise TaskDefinitionError(f"{name} must be 3 numbers, got {v!r}") from None
    if a.size != 3:
        raise TaskDefinitionError(f"{name} must have shape (3,), got {np.shape(v)}")
    if not np.all(np.isfinite(a)):
        raise TaskDefinitionError(f"{name} must be finite, got {v!r}")
    if unit:
        n = np.linalg.norm(a)
        if n < 1e-9:
            raise TaskDefinitionError(f"{name} must be a non-zero direction")
        a = a / n
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Target:
    """Where the end-effector site must go.

    Attributes:
        position: target position of the site origin [m].
        z_axis: required world direction of the end-effector site's z axis (its outward surface
            normal: ``(0, 0, -1)`` for "palm facing down"), or ``None`` for free.
        x_axis: required world direction of the site's x axis (along the fingers for a palm), or
            ``None``. With both given they must be orthogonal.
    """

    position: np.ndarray
    z_axis: np.ndarray | None = None
    x_axis: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec3("target.position", self.position))
        if self.z_axis is not None:
            object.__setattr__(self, "z_axis", _vec3("target.z_axis", self.z_axis, unit=True))
        if self.x_axis is not None:
            object.__setattr__(self, "x_axis", _vec3("target.x_axis", self.x_axis, unit=True))
        if self.z_axis is not None and self.x_axis is not None and abs(float(self.z_axis @ self.x_axis)) > 1e-6:
            raise TaskDefinitionError("target.z_axis and target.x_axis must be orthogonal")


@dataclass(frozen=True)
class Task:
    """A reach or an exertion.

    Attributes:
        end_effector: body site that must reach the target (e.g. ``"r_grip"``, ``"r_palm"``).
        target: the :class:`Target`.
        force: force the end-effector exerts *on the environment* [N] (world); the body receives
            the opposite. Zero for a reach.
        moment: moment it exerts on the environment [N m] (world), about the site origin.
        name: label for reports.
        look_at: orient the head towards the target (the comfort model's gaze term, weight
            ``Weights.w_gaze``). On by default: people look at where the hand works.
    """

    end_effector: str
    target: Target
    force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    moment: np.ndarray = field(default_factory=lambda: np.zeros(3))
    name: str = "task"
    look_at: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.target, Target):
            raise TaskDefinitionError(f"task.target must be a Target, got {type(self.target).__name__}")
        if not isinstance(self.look_at, bool):
            raise TaskDefinitionError(f"task.look_at={self.look_at!r} must be true or false")
        object.__setattr__(self, "force", _vec3("task.force", self.force))
        object.__setattr__(self, "moment", _vec3("task.moment", self.moment))

    @property
    def kind(self) -> Literal["reach", "exertion"]:
        """``"reach"`` without load, ``"exertion"`` with a force or moment."""
        return "reach" if not (np.any(self.force) or np.any(self.moment)) else "exertion"


@dataclass(frozen=True)
class SupportContact:
    """An auxiliary support: body site ``site`` takes support on ``surface``.

    Attributes:
        site: body contact site (``"l_palm"``, ``"l_sole"``, ``"r_thigh_back"``, ...).
        surface: a :class:`~dhm_posture.contact.PlanarRegion` or :class:`~dhm_posture.contact.Cylinder`.
        mu: friction coefficient; ``None`` takes the surface's.
        max_force: upper bound of the support force magnitude [N].
        area_contact: model the contact as a sole-sized patch whose centre of pressure is a decision
            variable (default: True for soles, False otherwise: a point contact).
        initial: initial surface parameters (default: the region's centre).
    """

    site: str
    surface: Surface
    mu: float | None = None
    max_force: float = 2000.0
    area_contact: bool | None = None
    initial: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.surface, PlanarRegion | Cylinder):
            raise TaskDefinitionError(f"support {self.site!r}: surface must be a PlanarRegion or Cylinder")
        if self.mu is not None and (not math.isfinite(self.mu) or self.mu < 0):
            raise TaskDefinitionError(f"support {self.site!r}: mu={self.mu!r} must be >= 0")
        if not (self.max_force > 0 and math.isfinite(self.max_force)):
            raise TaskDefinitionError(f"support {self.site!r}: max_force must be > 0 [N]")
        if self.area_contact is None:
            object.__setattr__(self, "area_contact", self.site.endswith("_sole"))
        if self.area_contact and not self.site.endswith("_sole"):
            raise TaskDefinitionError(f"support {self.site!r}: area_contact is only available for soles")

    @property
    def friction(self) -> float:
        """The friction coefficient in force."""
        return self.surface.mu if self.mu is None else float(self.mu)


@dataclass(frozen=True)
class KeepOut:
    """A half-space a body point must stay in: ``normal . (T_segment @ point) >= offset``.

    Used to keep the body out of the environment (collision avoidance): a capsule of radius r
    between local points a and b stays on the free side of a plane (n, d) when both end points
    keep ``n . x >= d + r``.

    Attributes:
        segment: body segment the point is fixed to.
        point: the point in the segment frame [m].
        normal: unit normal of the half-space (world), pointing into free space.
        offset: the half-space offset [m] (clearance and radius included).
    """

    segment: str
    point: np.ndarray
    normal: np.ndarray
    offset: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", _vec3(f"keep_out[{self.segment}].point", self.point))
        object.__setattr__(self, "normal", _vec3(f"keep_out[{self.segment}].normal", self.normal, unit=True))
        if not math.isfinite(float(self.offset)):
            raise TaskDefinitionError(f"keep_out[{self.segment}].offset must be finite [m]")
        object.__setattr__(self, "offset", float(self.offset))


#: largest tilt of a seat from the horizontal [deg] (the seated stability rows assume a level seat)
SEAT_MAX_TILT_DEG = 1.0


def seat_axes(seat: PlanarRegion) -> tuple[np.ndarray, np.ndarray]:
    """In-plane unit vectors of the seated facing yaw psi = 0 (world +x projected on the seat) and 90 deg."""
    n = seat.normal
    a = np.array([1.0, 0.0, 0.0]) - n * n[0]
    a /= np.linalg.norm(a)
    return a, np.cross(n, a)


@dataclass(frozen=True)
class Stance:
    """The primary support: one foot or both feet on a horizontal floor, or the pelvis on a seat.

    **Standing** (``kind="standing"``, the default): the root of the kinematic tree is the foot
    ``root_foot`` (``"r"`` or ``"l"``), placed flat on the floor as in the neutral stance translated
    by ``position`` and turned by ``yaw`` about z. With ``both_feet`` the other foot is an auxiliary
    floor support whose placement is optimised within ``free_foot_region`` (a rectangle, [m],
    centred on its neutral placement) and whose centre of pressure is free within its sole; the
    base of support is then the convex hull of both soles.

    **Auto** (``kind="auto"``): where to stand is part of the solution. Both feet stand on the
    floor; the root foot's placement (x, y, yaw) is a decision variable of all three stages, within
    ``step_radius`` [m] of ``position`` (and its yaw within +/- 90 deg of ``yaw``); the other foot is a
    floor support anywhere in the same region, kept beside the root foot (0.12-0.60 m apart across,
    at most 0.50 m ahead or behind, turned at most 40 deg from it). ``position``/``yaw`` are the start
    and the centre of the region; :func:`~dhm_posture.solve.inputs.auto_stance_for` places them in
    front of a task's target. Keep-out constraints (collision rounds of ``find_postures``) keep the feet
    off the workstation's footprints.

    **Seated** (``kind="seated"``): the root is the pelvis. Its ``pelvis_seat`` site lies on
    ``seat`` (a horizontal :class:`~dhm_posture.contact.PlanarRegion`) at surface parameters
    (u, v) and facing yaw psi, all three decision variables (psi within +/- 90 deg of ``yaw``).
    The seat patch (a ``seat_patch`` rectangle centred on the ``pelvis_seat`` site, along the
    pelvis x and y axes) must lie on the seat, so the seat must be at least that large. The seat
    reaction's centre of pressure must lie in the patch scaled by ``fsr_factor``;
    it is unilateral, inside the seat's friction cone (the seat's ``mu``) and its free moment is
    bounded by torsional friction. With ``feet_on_floor`` both soles are auxiliary area supports on
    the floor (z = ``floor_height``, friction ``mu``), each within a ``free_foot_region``
    rectangle in front of the seat. ``both_feet``, ``root_foot`` and ``position`` are not used.

    Attributes:
        both_feet: stand on both feet (True) or on ``root_foot`` only (standing).
        root_foot: ``"r"`` or ``"l"`` (standing).
        position: (x, y) offset of the neutral placement [m] (standing; must stay (0, 0) when seated).
        yaw: rotation about the vertical [rad]: of the stance, or the nominal facing of a seated pelvis.
        floor_height: z of the floor [m].
        mu: floor friction coefficient.
        fsr_factor: the functional stability region is the base of support (the seat patch when
            seated) scaled about its centre by this factor. Default 0.89: the usable share of the
            maximal centre-of-gravity excursion while holding a load (Holbein & Redfern 1997).
        free_foot_region: (length along x, width) of the region a free foot may stand in [m].
        kind: ``"standing"``, ``"seated"`` or ``"auto"`` (the solver places both feet).
        step_radius: half-size of the square floor region the feet of an auto stance may use,
            centred on ``position`` [m].
        seat: the seat surface (seated only); its normal within 1 deg of +z.
        feet_on_floor: seated with both soles on the floor (True) or with the legs free.
        seat_patch: (length along the pelvis x axis, width) of the seat contact patch [m]; the
            default 0.30 x 0.30 m is roughly the buttock-thigh area that carries a seated person
            (an assumption of this library, not a value from the paper).
    """

    both_feet: bool = True
    root_foot: Literal["r", "l"] = "r"
    position: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0
    floor_height: float = 0.0
    mu: float = 0.5
    fsr_factor: float = 0.89
    free_foot_region: tuple[float, float] = (0.40, 0.30)
    kind: Literal["standing", "seated", "auto"] = "standing"
    seat: PlanarRegion | None = None
    feet_on_floor: bool = True
    seat_patch: tuple[float, float] = (0.30, 0.30)
    step_radius: float = 0.6

    def __post_init__(self) -> None:
        if self.root_foot not in ("r", "l"):
            raise TaskDefinitionError(f"stance.root_foot={self.root_foot!r} must be 'r' or 'l'")
        if not (0.1 <= self.fsr_factor <= 1.0):
            raise TaskDefinitionError(f"stance.fsr_factor={self.fsr_factor!r} must be in [0.1, 1]")
        if not (math.isfinite(self.mu) and self.mu >= 0):
            raise TaskDefinitionError(f"stance.mu={self.mu!r} must be >= 0")
        if len(self.position) != 2 or not all(math.isfinite(float(p)) for p in self.position):
            raise TaskDefinitionError("stance.position must be two finite numbers (x, y) [m]")
        if not all(float(s) > 0 for s in self.free_foot_region):
            raise TaskDefinitionError("stance.free_foot_region must be two positive lengths [m]")
        if not math.isfinite(float(self.yaw)):
            raise TaskDefinitionError(f"stance.yaw={self.yaw!r} must be a finite angle [rad]")
        if self.kind not in ("standing", "seated", "auto"):
            raise TaskDefinitionError(f"stance.kind={self.kind!r} must be 'standing', 'seated' or 'auto'")
        if self.kind == "auto":
            if not self.both_feet:
                raise TaskDefinitionError("stance.kind='auto' stands on both feet; give both_feet=True, or a "
                                          "standing stance (kind='standing') for a one-foot stance")
            if not (math.isfinite(self.step_radius) and 0.05 <= self.step_radius <= 5.0):
                raise TaskDefinitionError(f"stance.step_radius={self.step_radius!r} must be in [0.05, 5] m")
        if self.kind in ("standing", "auto"):
            if self.seat is not None:
                raise TaskDefinitionError("stance.seat is only used with kind='seated'; give "
                                          "Stance(kind='seated', seat=...) to sit, or drop the seat")
            return
        if self.seat is None:
            raise TaskDefinitionError("stance.seat is required for kind='seated': give a horizontal PlanarRegion")
        if not isinstance(self.seat, PlanarRegion):
            raise TaskDefinitionError(f"stance.seat must be a PlanarRegion (a flat seat), got "
                                      f"{type(self.seat).__name__}")
        tilt = math.degrees(math.acos(min(1.0, float(self.seat.normal[2]))))
        if tilt > SEAT_MAX_TILT_DEG:
            raise TaskDefinitionError(
                f"stance.seat {self.seat.name!r}: its normal is {tilt:.2f} deg from +z; a seat must be "
                f"horizontal (within {SEAT_MAX_TILT_DEG:g} deg) with its normal pointing up; model a "
                "tilted or upright surface as a SupportContact instead")
        if tuple(float(v) for v in self.position) != (0.0, 0.0):
            raise TaskDefinitionError("stance.position places a standing manikin; a seated one is placed by "
                                      "stance.seat (leave position at (0, 0))")
        if len(self.seat_patch) != 2 or not all(math.isfinite(float(s)) and float(s) > 0 for s in self.seat_patch):
            raise TaskDefinitionError(f"stance.seat_patch={self.seat_patch!r} must be two positive lengths "
                                      "(along the pelvis x axis, width) [m]")
        # the nominal placement (seat centre, facing yaw) must hold the whole patch
        a, b = seat_axes(self.seat)
        ex = math.cos(self.yaw) * a + math.sin(self.yaw) * b
        ey = np.cross(-self.seat.normal, ex)
        A, bb = self.seat.halfplanes()
        c = self.seat.param_center()
        for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            off = 0.5 * (sx * self.seat_patch[0] * ex + sy * self.seat_patch[1] * ey)
            uv = c + np.array([off @ self.seat.x_axis, off @ self.seat.y_axis])
            if np.any(A @ uv - bb > 1e-9):
                raise TaskDefinitionError(
                    f"stance.seat {self.seat.name!r} cannot hold stance.seat_patch={self.seat_patch!r} at its "
                    "centre facing stance.yaw; give a larger seat or a smaller seat_patch [m]")
        if not isinstance(self.feet_on_floor, bool):
            raise TaskDefinitionError(f"stance.feet_on_floor={self.feet_on_floor!r} must be True or False")

    @property
    def seated(self) -> bool:
        """True for a seated stance (pelvis root)."""
        return self.kind == "seated"

    @property
    def standing_on_both_feet(self) -> bool:
        """True for a standing stance on both feet (the other foot is an auxiliary floor support)."""
        return self.kind in ("standing", "auto") and self.both_feet

    @property
    def auto(self) -> bool:
        """True when the solver places the feet (``kind="auto"``)."""
        return self.kind == "auto"

    @property
    def root(self) -> str:
        """Root segment name."""
        return "pelvis" if self.seated else f"{self.root_foot}_foot"

    @property
    def other_foot(self) -> str:
        """Side prefix of the non-root foot."""
        return "l" if self.root_foot == "r" else "r"


@dataclass(frozen=True)
class Weights:
    """Objective weights of the three stages.

    The default is the **comfort model**: the paper's effort objective (Selvan & Sen 2023, sec.
    2.5.3: ``w6 lambda_overall + w7 H_jointdev + w8 H_symmetry``) with a range-normalised,
    per-DOF joint deviation (``comfort=True``), an end-range penalty (``w_rom``), spine coupling
    (``w_spine``) and gaze (``w_gaze``); numbers and sources in ``model/data/comfort.toml``, the
    derivation in ``docs/comfort.md``. :meth:`paper` is the paper's objective exactly (generic tasks:
    w6 = 0.9, w7 = 0.1, w8 = 0); :meth:`paper_symmetric` its symmetric-task variant (0.8, 0.1, 0.1).
    ``w_reg`` / ``w_reg_stability`` are small joint-deviation terms that make stages 1 and 2 well
    posed (not in the paper).
    """

    w1: float = 1.0     # position violation [1/m^2]
    w2: float = 0.1     # z-axis violation
    w3: float = 0.1     # x-axis violation
    w4: float = 1.0e3   # ZMP violation (L1 penalty of the slack) [1/m]
    w5: float = 1.0e3   # friction violation (L1 penalty of the slack)
    w6: float = 0.9     # overall effort
    w7: float = 0.3     # joint deviation ([1/rad^2] with comfort=False; range-normalised with comfort=True)
    w8: float = 0.0     # left-right symmetry [1/rad^2]
    w_reg: float = 1.0e-6            # stage 1 (small: it must not pull the IK off the targets)
    w_reg_stability: float = 1.0e-4  # stage 2 (makes the feasibility problem well posed)
    w_rom: float = 0.1    # end-range penalty (1 per DOF at a range-of-motion limit)
    w_spine: float = 1.0  # spine coupling [1/rad^2]
    w_face: float = 0.5   # auto stance: the feet facing the target (1 - cos of the angle)
    w_gaze: float = 1.0   # gaze (line of sight off the target, beyond the eye cone)
    comfort: bool = True  # per-DOF range-normalised deviation weights (False: the paper's uniform ones)

    def __post_init__(self) -> None:
        for k, v in self.__dict__.items():
            if k == "comfort":
                if not isinstance(v, bool):
                    raise TaskDefinitionError(f"weights.comfort={v!r} must be true or false")
            elif not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise TaskDefinitionError(f"weights.{k}={v!r} must be a finite number >= 0")

    @classmethod
    def paper(cls) -> Weights:
        """The paper's objective for generic tasks: w6 = 0.9, w7 = 0.1, w8 = 0, no comfort terms."""
        return cls(w7=0.1, w_rom=0.0, w_spine=0.0, w_gaze=0.0, w_face=0.0, comfort=False)

    @classmethod
    def paper_symmetric(cls) -> Weights:
        """The paper's weights for symmetric tasks such as sitting: w6 = 0.8, w7 = 0.1, w8 = 0.1."""
        return cls(w6=0.8, w7=0.1, w8=0.1, w_rom=0.0, w_spine=0.0, w_gaze=0.0, w_face=0.0, comfort=False)

    @classmethod
    def symmetric(cls) -> Weights:
        """The comfort model with the paper's symmetric-task effort and symmetry weights (0.8, 0.1)."""
        return cls(w6=0.8, w8=0.1)


@dataclass(frozen=True)
class SolverOptions:
    """Options of :func:`dhm_posture.predict_posture`.

    Attributes:
        backend: ``"ipopt"`` (default) or ``"sqp"`` (the library's own line-search SQP,
            :mod:`dhm_posture.solve.sqp`: exact CasADi Hessian made positive definite, DAQP QPs;
            less reliable cold than IPOPT, the fast path of warm re-solves, see docs/solvers.md).
        force_model: ``"cartesian"`` (default; see benchmarks/RESULTS.md) or ``"polar"``.
        lambda_max: strength limit on every normalised torque component (paper eq. 10).
        weights: objective weights.
        position_tol: kinematic position tolerance [m] for a reach to count as achieved.
        angle_tol_deg: kinematic axis tolerance [deg].
        max_iter: iteration limit per stage and start.
        starts: how many starting postures to try when a stage fails.
        warm_start: start from the last solution of the same problem structure first. Faster for
            sweeps over nearby parameters, but the (local) optimum found then depends on what was
            solved before; off by default so that results are reproducible.
        lm_ik: try a projected Levenberg-Marquardt on the stage-1 residuals before the NLP solver
            (much cheaper when it meets the targets; the NLP solver runs when it does not).
        keep_out_slots: room for this many :class:`KeepOut` half-spaces in every stage (part of
            the problem structure; unused slots are inactive). 0: no collision constraints.
        jit: evaluate the stage NLPs as compiled C (IPOPT backend; system C compiler, ``gcc -O1``):
            ~1.5x faster solves; the same for the functions of the warm SQP of
            ``PosturePredictor.resolve`` (a library of their own). The libraries are cached on disk
            (``$DHM_POSTURE_CACHE``, default ``~/.cache/dhm_posture/nlp``), so later builds, in any
            process, only load them.
            ``"auto"`` (default): where a compiler exists, a structure not yet in the cache is
            solved uncompiled while a detached low-priority process compiles it (a few minutes);
            solves after it has finished use the library (``$DHM_POSTURE_JIT=off``: never compile).
            ``True``: compile now, waiting for the compiler (about a minute per structure; without
            a working compiler the solvers run uncompiled, with a ``RuntimeWarning``).
            ``False``: never compiled.
        verbose: print the solver's iteration log.
        general_supports: point-contact supports (hands) in one general form for planes and
            cylinders (:class:`~dhm_posture.contact.surfaces.SupportForm`; polygons padded to a
            multiple of 4 edges): contact sets that differ only in a hand's surface kind then share
            one problem structure, each solve taking ~7 % longer. ``find_postures`` turns it on
            when its contact sets mix surface forms at a site.
    """

    backend: Literal["ipopt", "sqp"] = "ipopt"
    force_model: ForceModel = "cartesian"
    lambda_max: float = 1.0
    weights: Weights = field(default_factory=Weights)
    position_tol: float = 1.0e-3
    angle_tol_deg: float = 0.5
    max_iter: int = 500
    starts: int = 3
    warm_start: bool = False
    lm_ik: bool = True
    keep_out_slots: int = 0
    jit: bool | Literal["auto"] = "auto"
    verbose: bool = False
    general_supports: bool = False

    def __post_init__(self) -> None:
        if self.backend not in ("ipopt", "sqp"):
            raise TaskDefinitionError(f"options.backend={self.backend!r} must be 'ipopt' or 'sqp'")
        if self.force_model not in FORCE_MODELS:
            raise TaskDefinitionError(f"options.force_model={self.force_model!r} must be one of {FORCE_MODELS}")
        if not (self.lambda_max > 0):
            raise TaskDefinitionError(f"options.lambda_max={self.lambda_max!r} must be > 0")
        if not (isinstance(self.keep_out_slots, int) and self.keep_out_slots >= 0):
            raise TaskDefinitionError(f"options.keep_out_slots={self.keep_out_slots!r} must be an integer >= 0")
        if self.jit not in (True, False, "auto") or not isinstance(self.jit, (bool, str)):
            raise TaskDefinitionError(f"options.jit={self.jit!r} must be True, False or 'auto'")
        if self.starts < 1 or self.max_iter < 1:
            raise TaskDefinitionError("options.starts and options.max_iter must be >= 1")
