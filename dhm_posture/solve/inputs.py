"""Stage inputs of the posture problems: supports, parameter vector, bounds and starting points.

Everything numeric a :class:`~dhm_posture.solve.problem.PostureProblem` needs to be solved for
one task: the full support list (the floor soles a stance adds), the parameter vector ``p``, the
variable bounds (with or without the ranges of motion), the starting postures and the initial
point of a start. :func:`stage_inputs` assembles them; the pieces are public for tests and for
other drivers of the same problems.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dhm_posture.contact.forces import force_bounds, force_initial
from dhm_posture.contact.surfaces import Cylinder, PlanarRegion
from dhm_posture.frames import tangent_basis
from dhm_posture.model.human import HumanModel
from dhm_posture.model.statics import GRAVITY
from dhm_posture.solve.objective import objective_parameters
from dhm_posture.solve.problem import Layout, PostureProblem
from dhm_posture.solve.task import KeepOut, SolverOptions, Stance, SupportContact, Task, TaskDefinitionError, seat_axes
from dhm_posture.stability import sole_corners_local

__all__ = [
    "STARTS",
    "StageInputs",
    "all_supports",
    "initial_point",
    "project_on_surface",
    "root_pose",
    "seat_root_pose",
    "seated_nominal_q",
    "stage_inputs",
    "stage_params",
    "starting_postures",
    "variable_bounds",
]

_G = float(-GRAVITY[2])  # [m/s^2], the model's gravity
#: the default starting postures of a standing stance [deg] (DOFs not named: 0, clipped to the ROM)
STARTS: tuple[dict[str, float], ...] = (
    {},
    {"lumbar_flexion": 15, "thoracic_flexion": 10, "r_shoulder_flexion": 45, "l_shoulder_flexion": 45,
     "r_elbow_flexion": 30, "l_elbow_flexion": 30, "r_hip_flexion": 10, "l_hip_flexion": 10,
     "r_knee_flexion": 15, "l_knee_flexion": 15, "r_ankle_dorsiflexion": 5, "l_ankle_dorsiflexion": 5},
    {"lumbar_flexion": 30, "thoracic_flexion": 20, "r_shoulder_flexion": 90, "l_shoulder_flexion": 60,
     "r_elbow_flexion": 10, "l_elbow_flexion": 45, "r_hip_flexion": 30, "l_hip_flexion": 30,
     "r_knee_flexion": 30, "l_knee_flexion": 30, "r_ankle_dorsiflexion": 10, "l_ankle_dorsiflexion": 10},
    {"r_shoulder_flexion": 120, "l_shoulder_flexion": 120, "r_shoulder_abduction": 20,
     "l_shoulder_abduction": 20, "lumbar_rotation": 10},
)
#: leg angles [deg] of the nominal seated posture (thighs and shanks at right angles)
SEATED_LEGS: dict[str, float] = {"r_hip_flexion": 90, "l_hip_flexion": 90, "r_knee_flexion": 90,
                                 "l_knee_flexion": 90}


@dataclass(frozen=True)
class StageInputs:
    """What the stages of one solve take besides the problem.

    Attributes:
        supports: all supports, the stance's floor soles first.
        p: the parameter vector.
        lbx, ubx: variable bounds (ranges of motion on q).
        starts: starting postures (joint angles [rad]), in the order they are tried.
    """

    supports: tuple[SupportContact, ...]
    p: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    starts: tuple[np.ndarray, ...]


def seated_presets() -> tuple[dict[str, float], ...]:
    """The starting postures for a seated stance: the standing ones with seated legs [deg]."""
    return tuple({**{k: v for k, v in pre.items() if "hip" not in k and "knee" not in k and "ankle" not in k},
                  **SEATED_LEGS} for pre in STARTS)


def seated_nominal_q(model: HumanModel) -> np.ndarray:
    """Joint angles [rad] of the nominal seated posture: hips and knees flexed 90 deg, all else zero."""
    q = np.zeros(model.n_dof)
    for name, deg in SEATED_LEGS.items():
        q[model.dof_index(name)] = math.radians(deg)
    return q


def seat_root_pose(model: HumanModel, seat: PlanarRegion, uv: Sequence[float], psi: float) -> np.ndarray:
    """World pose of the pelvis seated at seat parameters ``uv`` [m] facing yaw ``psi`` [rad].

    The ``pelvis_seat`` site lies on the seat point with its z axis against the seat normal and
    its x axis along ``cos(psi) a + sin(psi) b`` (``a``: world +x projected on the seat, ``b`` =
    normal x a); the same expression the seated problems use symbolically.
    """
    o, R_t = seat.frame(np.asarray(uv, float))
    a, b = seat_axes(seat)
    ex = math.cos(psi) * a + math.sin(psi) * b
    ez = -R_t[:, 2]
    T_site = np.eye(4)
    T_site[:3, :3] = np.column_stack([ex, np.cross(ez, ex), ez])
    T_site[:3, 3] = o
    st = model.site("pelvis_seat")
    T_s = np.eye(4)
    T_s[:3, :3] = np.array(st.rotation)
    T_s[:3, 3] = st.position
    return T_site @ np.linalg.inv(T_s)


def root_pose(model: HumanModel, stance: Stance) -> np.ndarray:
    """World pose of the stance's root: the neutral stance moved by ``position``/``yaw``/floor.

    For a seated or an auto stance the root pose is a decision variable; this returns its nominal
    value (the start): the pelvis seated on the centre of the seat facing ``yaw``, or the root foot
    at ``position`` facing ``yaw``.
    """
    if stance.seated:
        return seat_root_pose(model, stance.seat, stance.seat.param_center(), stance.yaw)  # type: ignore[arg-type]
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    place = np.array([[c, -s, 0, stance.position[0]], [s, c, 0, stance.position[1]],
                      [0, 0, 1, stance.floor_height], [0, 0, 0, 1.0]])
    return place @ model.neutral_root_pose(stance.root)


def auto_stance_for(model: HumanModel, target: np.ndarray, *, yaw: float = 0.0, step_radius: float = 0.6,
                    floor_height: float = 0.0, mu: float = 0.5, distance: float = 0.45) -> Stance:
    """An auto stance that starts facing ``yaw`` [rad] with the right shoulder ``distance`` [m] behind
    the target ``target`` [m] (world), its feet free within ``step_radius`` [m] of that start (with a
    workstation: :func:`dhm_posture.environment.floor.free_floor_stance` starts on the free floor)."""
    sh = model.segment_poses(np.zeros(model.n_dof), root="r_foot")["r_upper_arm"][:3, 3]
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    start = np.asarray(target, float)[:2] - R @ (sh[:2] + np.array([distance, 0.0]))
    return Stance(kind="auto", position=(float(start[0]), float(start[1])), yaw=yaw, step_radius=step_radius,
                  floor_height=floor_height, mu=mu)


# ---------------------------------------------------------------------- supports
def _check_unique_sites(supports: Sequence[SupportContact]) -> list[str]:
    sites = [c.site for c in supports]
    if len(set(sites)) != len(sites):
        raise TaskDefinitionError(f"supports: each body site can take one support; got {sites}")
    return sites


def _seated_supports(model: HumanModel, stance: Stance, supports: Sequence[SupportContact]) -> list[SupportContact]:
    sites = [c.site for c in supports]
    out = list(supports)
    if "pelvis_seat" in sites:
        raise TaskDefinitionError("supports: pelvis_seat is the root (primary support) of a seated stance")
    if not stance.feet_on_floor:
        return out
    for side in ("r", "l"):
        if f"{side}_sole" in sites:
            raise TaskDefinitionError(
                f"supports: {side}_sole stands on the floor in a seated stance with feet_on_floor; "
                "use Stance(kind='seated', feet_on_floor=False) to put the feet elsewhere")
    soles = model.site_poses(seated_nominal_q(model), root="pelvis", T_root=root_pose(model, stance))
    x_dir = [math.cos(stance.yaw), math.sin(stance.yaw), 0]
    for k, side in enumerate(("r", "l")):
        c = soles[f"{side}_sole"][:3, 3].copy()
        c[2] = stance.floor_height   # the feet of the nominal seated posture, dropped on the floor
        floor = PlanarRegion.rectangle(f"floor_{side}", c, [0, 0, 1], x_dir, stance.free_foot_region, mu=stance.mu)
        out.insert(k, SupportContact(f"{side}_sole", floor, area_contact=True))
    return out


def all_supports(model: HumanModel, stance: Stance, supports: Sequence[SupportContact]) -> tuple[SupportContact, ...]:
    """The stance's floor soles (both-feet stance: the other foot; seated: both feet) and ``supports``.

    Raises:
        TaskDefinitionError: a site is given twice, or a support is put on a site the stance uses.
    """
    sites = _check_unique_sites(supports)
    if stance.seated:
        return tuple(_seated_supports(model, stance, supports))
    out = list(supports)
    if f"{stance.root_foot}_sole" in sites:
        raise TaskDefinitionError(f"supports: {stance.root_foot}_sole is the root (primary support)")
    if stance.both_feet:
        other = f"{stance.other_foot}_sole"
        if other in sites:
            raise TaskDefinitionError(f"supports: {other} stands on the floor in a both-feet stance; "
                                      "use Stance(both_feet=False) to put that foot elsewhere")
        sole_root = model.zero_posture_site_poses(root=stance.root, T_root=root_pose(model, stance))[other]
        # auto stance: the other foot anywhere in the root foot's step region (and beside it)
        centre = (*stance.position, stance.floor_height) if stance.auto else sole_root[:3, 3]
        size = (2 * stance.step_radius + 0.4,) * 2 if stance.auto else stance.free_foot_region
        out.insert(0, _floor_support(other, tuple(float(v) for v in centre), float(stance.yaw),
                                     tuple(float(v) for v in size), float(stance.mu)))
    return tuple(out)


@functools.lru_cache(maxsize=64)
def _floor_support(site: str, centre: tuple[float, ...], yaw: float, size: tuple[float, ...],
                   mu: float) -> SupportContact:
    """The other foot's floor support of a both-feet stance (immutable: one per placement, kept)."""
    floor = PlanarRegion.rectangle("floor", centre, [0, 0, 1], [math.cos(yaw), math.sin(yaw), 0], size, mu=mu)
    return SupportContact(site, floor, area_contact=True)


# ---------------------------------------------------------------------- parameters
def _keep_out_rows(model: HumanModel, prob: PostureProblem, keep_out: Sequence[KeepOut]) -> list[np.ndarray]:
    n_seg = len(model.segment_names)
    if len(keep_out) > prob.n_keep_out:
        raise TaskDefinitionError(f"keep_out: {len(keep_out)} half-spaces but options.keep_out_slots="
                                  f"{prob.n_keep_out}; raise keep_out_slots")
    rows = []
    for j in range(prob.n_keep_out):
        v = np.zeros(n_seg + 7)
        if j < len(keep_out):
            ko = keep_out[j]
            v[model.segment_index(ko.segment)] = 1.0
            v[n_seg:n_seg + 3] = ko.point
            v[n_seg + 3:n_seg + 6] = ko.normal
            v[n_seg + 6] = ko.offset
        else:
            v[n_seg + 6] = -1.0   # inactive: -1 - 0 <= 0
        rows.append(v)
    return rows


def _task_params(p: np.ndarray, P: Layout, task: Task) -> None:
    p[P["t_pos"]] = task.target.position
    if task.target.z_axis is not None:
        p[P["t_z"]] = np.concatenate([task.target.z_axis, *tangent_basis(task.target.z_axis)])
    if task.target.x_axis is not None:
        p[P["t_x"]] = np.concatenate([task.target.x_axis, *tangent_basis(task.target.x_axis)])
    p[P["t_wrench"]] = np.concatenate([task.force, task.moment])


def stage_params(model: HumanModel, prob: PostureProblem, stance: Stance, task: Task | None,
                 supports: tuple[SupportContact, ...], options: SolverOptions, *, lambda_max: float | None = None,
                 keep_out: Sequence[KeepOut] = (), friction_scale: float = 1.0) -> np.ndarray:
    """The parameter vector ``p`` of ``prob`` for this task.

    Args:
        model, prob, stance, task: the manikin, its built problem, the stance and the task.
        supports: all supports (:func:`all_supports`).
        options: the weights come from here.
        lambda_max: the strength limit (default ``options.lambda_max``).
        keep_out: the keep-out half-spaces (at most ``prob.n_keep_out``).
        friction_scale: factor on every friction coefficient (floor, seat, supports; < 1 asks
            the solver for forces with friction to spare).

    Raises:
        TaskDefinitionError: more keep-out half-spaces than slots.
    """
    P = prob.P
    p = np.zeros(prob.n_p)
    # auto stance: the placement is a decision variable; the parameter is the neutral root pose
    T0 = model.neutral_root_pose(stance.root) if stance.auto else root_pose(model, stance)
    p[P["T_root"]] = T0.ravel(order="F")
    p[P["floor_h"]] = stance.floor_height
    p[P["mu_floor"]] = friction_scale * stance.mu
    p[P["fsr"]] = stance.fsr_factor
    p[P["lambda_max"]] = options.lambda_max if lambda_max is None else lambda_max
    if stance.seated:
        seat = stance.seat
        p[P["seat_geom"]] = seat.geometry_vector()  # type: ignore[union-attr]
        p[P["seat_ab"]] = np.concatenate(seat_axes(seat))  # type: ignore[arg-type]
        p[P["seat_patch"]] = stance.seat_patch
        p[P["mu_seat"]] = friction_scale * seat.mu  # type: ignore[union-attr]
        # the nominal posture of the joint-deviation term is the seated one (thighs and shanks at 90 deg)
        p[P["q_nom"]] = seated_nominal_q(model)
    for name, value in objective_parameters(model, options.weights, p[P["q_nom"]], task).items():
        p[P[name]] = value
    if task is not None:
        _task_params(p, P, task)
    for i, c in enumerate(supports):
        p[P[f"geom{i}"]] = prob.forms[i].vector(c.surface)
        p[P[f"mu{i}"]] = friction_scale * c.friction
    for j, row in enumerate(_keep_out_rows(model, prob, keep_out)):
        p[P[f"ko{j}"]] = row
    return p


# ---------------------------------------------------------------------- bounds and starts
def variable_bounds(model: HumanModel, prob: PostureProblem, supports: tuple[SupportContact, ...], stance: Stance,
                    *, rom: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the decision variables.

    Args:
        rom: bound the joint angles by the ranges of motion (False: by +-pi only, the relaxed
            problem of the reach diagnosis).
    """
    X = prob.X
    bw = model.total_mass * _G
    lb, ub = np.full(prob.n_x, -np.inf), np.full(prob.n_x, np.inf)
    if rom:
        lb[X["q"]], ub[X["q"]] = model.lower, model.upper
    else:
        lb[X["q"]], ub[X["q"]] = -math.pi, math.pi
    for i, c in enumerate(supports):
        lb[X[f"p{i}"]], ub[X[f"p{i}"]] = c.surface.param_bounds()
        lb[X[f"f{i}"]], ub[X[f"f{i}"]] = force_bounds(prob.force_model, c.max_force / bw)
        if c.area_contact:
            sl = sole_corners_local(model, c.site[0])
            half_l = 0.5 * (sl[1, 0] - sl[0, 0])
            half_b = 0.5 * (sl[2, 1] - sl[1, 1])
            lb[X[f"cop{i}"]], ub[X[f"cop{i}"]] = [-half_l, -half_b], [half_l, half_b]
            lb[X[f"tn{i}"]], ub[X[f"tn{i}"]] = -c.max_force / bw, c.max_force / bw
    if "w" in X:
        lb[X["w"]], ub[X["w"]] = 0.0, 1.0
        lb[X["e"]], ub[X["e"]] = 0.0, 0.0
    if "root" in X:
        if stance.auto:
            lo = np.asarray(stance.position, float) - stance.step_radius
            hi = np.asarray(stance.position, float) + stance.step_radius
        else:
            lo, hi = stance.seat.param_bounds()  # type: ignore[union-attr]
        lb[X["root"]] = [lo[0], lo[1], stance.yaw - 0.5 * math.pi]
        ub[X["root"]] = [hi[0], hi[1], stance.yaw + 0.5 * math.pi]
    lb[X["s"]], ub[X["s"]] = 0.0, 0.0
    return lb, ub


def project_on_surface(surface: PlanarRegion | Cylinder, point: np.ndarray) -> np.ndarray:
    """Surface parameters of the point of ``surface`` nearest ``point`` [m] (a planar region's pulled
    10 % towards its centre, so that a start lies strictly inside a convex polygon)."""
    lo, hi = surface.param_bounds()
    if isinstance(surface, PlanarRegion):
        d = point - surface.origin
        uv = np.array([d @ surface.x_axis, d @ surface.y_axis])
        c = surface.param_center()
        return np.clip(c + 0.9 * (np.clip(uv, lo, hi) - c), lo, hi)
    d = point - surface.p1
    s = float(np.clip(d @ surface.axis, lo[0], hi[0]))
    r = d - surface.axis * (d @ surface.axis)
    e1 = surface.reference()
    e2 = np.cross(surface.axis, e1)
    psi = math.atan2(float(r @ e2), float(r @ e1)) if np.linalg.norm(r) > 1e-9 else 0.0
    return np.array([s, float(np.clip(psi, lo[1], hi[1]))])


def initial_point(model: HumanModel, prob: PostureProblem, stance: Stance, supports: tuple[SupportContact, ...],
                  q0: np.ndarray) -> np.ndarray:
    """The full starting vector of a start ``q0`` [rad]: contacts at the surface points nearest the
    sites (or ``SupportContact.initial``), a share of body weight on each support."""
    X = prob.X
    x = np.zeros(prob.n_x)
    x[X["q"]] = q0
    sites = model.site_poses(q0, root=stance.root, T_root=root_pose(model, stance))
    bw = model.total_mass * _G
    for i, c in enumerate(supports):
        x[X[f"p{i}"]] = c.initial if c.initial is not None else project_on_surface(c.surface, sites[c.site][:3, 3])
        share = 0.5 * bw if c.area_contact else 0.05 * bw
        x[X[f"f{i}"]] = force_initial(prob.force_model, min(share, c.max_force) / bw)
    if "w" in X:
        x[X["w"]] = 1.0 / 8
    if "root" in X:
        centre = stance.position if stance.auto else stance.seat.param_center()  # type: ignore[union-attr]
        x[X["root"]] = [*centre, stance.yaw]
    return x


def preset_postures(model: HumanModel, stance: Stance) -> list[np.ndarray]:
    """The default starting postures of ``stance`` [rad], clipped to the ranges of motion (new arrays;
    the model keeps their values: they follow from :data:`STARTS` and its ranges alone)."""
    kept = model.derived(("preset_postures", stance.seated), lambda: _preset_postures(model, stance.seated))
    return [q.copy() for q in kept]


def _preset_postures(model: HumanModel, seated: bool) -> tuple[np.ndarray, ...]:
    out = []
    for preset in (seated_presets() if seated else STARTS):
        q = np.zeros(model.n_dof)
        for name, deg in preset.items():
            q[model.dof_index(name)] = math.radians(deg)
        out.append(np.clip(q, model.lower, model.upper))
    return tuple(out)


def starting_postures(model: HumanModel, stance: Stance, options: SolverOptions, *,
                      initial: np.ndarray | None = None, warm: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """The starting postures in the order tried: ``initial``, ``warm`` (the last solution of the
    same structure), then ``options.starts`` of the defaults.

    Raises:
        DhmPostureError: ``initial`` is not a joint vector of the model.
    """
    starts: list[np.ndarray] = []
    if initial is not None:
        starts.append(model.check_q(initial, field_name="initial"))
    if warm is not None:
        starts.append(warm)
    starts += preset_postures(model, stance)[: options.starts]
    return tuple(starts)


def stage_inputs(model: HumanModel, prob: PostureProblem, stance: Stance, task: Task | None,
                 supports: tuple[SupportContact, ...], options: SolverOptions, *,
                 keep_out: Sequence[KeepOut] = (), initial: np.ndarray | None = None,
                 warm: np.ndarray | None = None) -> StageInputs:
    """Parameters, bounds and starting postures of one solve (see the functions above)."""
    p = stage_params(model, prob, stance, task, supports, options, keep_out=keep_out)
    lbx, ubx = variable_bounds(model, prob, supports, stance)
    starts = starting_postures(model, stance, options, initial=initial, warm=warm)
    return StageInputs(supports, p, lbx, ubx, starts)
