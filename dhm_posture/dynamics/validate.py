"""Time-domain validation of a predicted static posture (De Magistris et al., sec. 3.3-3.6).

:func:`validate` starts a MuJoCo simulation in the predicted posture, applies the task force at
the end-effector site, runs the :class:`~dhm_posture.dynamics.controller.WholeBodyController`
holding the posture for ``hold_s`` seconds, and reports whether the posture holds.

Set-up:

* the MuJoCo model is :func:`~dhm_posture.dynamics.mjcf.build_mujoco` of the manikin and the
  environment (the floor always). Without an environment, every support that is not on the
  floor gets a *pad* (a box of :data:`PAD_SIZE_M`, its top face on the contact, tangent to the
  support surface, with the contact's ``mu``), so that a supported posture can still be checked;
* MuJoCo's foot is a capsule, which rolls on its line contact; a box (heel site to toe site, as
  wide as the capsule, :data:`SOLE_BOX_THICKNESS_M` thick, massless) is added under each foot;
* friction: Coulomb's elliptic cone, ``impratio`` 10 and 5 no-slip iterations (MuJoCo's soft
  friction otherwise creeps by tens of mm under a sustained tangential load);
* the initial state is the predicted posture at rest: joint angles and the pelvis pose of
  ``result.segment_frames``, lowered by :data:`INITIAL_SINK_M` (0.1 mm) so that every sole corner
  is in contact at the first step;
* the contact set: the root sole (standing: the root foot carries the rest of
  ``ground_reaction_force``) and every support of ``result.contacts``. A sole is the four bottom
  corners of its sole box; any other site is one point;
* the palm sites lie inside our hand capsule (it stands for the hand and fingers); for a palm or
  grip support the hand capsule's radius in the MuJoCo model is reduced to the site's distance
  from the capsule axis, so that MuJoCo's contact is made at the site;
* the forearm of a supporting hand does not collide with the world (environment and floor): the
  static model's contact is at the palm site and the forearm capsule may overlap the surface
  near the wrist;
* the task: ``result.task["force"]``/``["moment"]`` are exerted by the body on the
  environment; the body receives the opposite, applied as ``xfrc_applied`` at the site, updated
  every physics step.

Verdict (:class:`ValidationTolerances`): ``"fails"`` when the pelvis drops (a fall), the COM
drifts horizontally, a support slides or loses contact, the end-effector leaves its target, an
actuator stays saturated, or the state becomes non-finite; else ``"holds"``. The reason lists
every failed check.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from dhm_posture.dynamics.controller import (
    ContactPoint,
    ControllerGains,
    ControllerWeights,
    ControlReference,
    EndEffectorTarget,
    WholeBodyController,
    rotation_error,
)
from dhm_posture.dynamics.mjcf import build_mujoco
from dhm_posture.dynamics.stepping import advance
from dhm_posture.errors import DhmPostureError
from dhm_posture.frames import frame_with_z
from dhm_posture.model.human import HumanModel
from dhm_posture.solve.result import PostureResult

if TYPE_CHECKING:
    from dhm_posture.environment.meshes import Environment

__all__ = ["INITIAL_SINK_M", "PAD_SIZE_M", "ValidationError", "ValidationResult", "ValidationTolerances", "validate"]

#: size of the pad put under a non-floor support when no environment is given (length, width, thickness) [m]
PAD_SIZE_M = (0.12, 0.12, 0.04)
#: thickness of the box added under each foot (the capsule alone rolls on its line contact) [m]
SOLE_BOX_THICKNESS_M = 0.02
#: floor friction when the posture names none [-]
DEFAULT_FLOOR_MU = 0.5
#: the body starts this much lower than the predicted posture [m]: its soles lie on the floor at a
#: distance of 0 up to rounding, where MuJoCo may leave a foot out of contact for the first step;
#: the controller then loads a foot that is not there, and the foot lands tilted and slides (the
#: 12 mm slide of the left sole in scenario (a), reported before this offset)
INITIAL_SINK_M = 1e-4


class ValidationError(DhmPostureError, ValueError):
    """Bad input to :func:`validate` (the message names the field and the fix)."""


@dataclass(frozen=True)
class ValidationTolerances:
    """Thresholds of the verdict.

    Attributes:
        fall_drop_m: pelvis height drop that counts as a fall [m].
        com_drift_m: largest horizontal COM drift allowed [m].
        slip_m: largest horizontal displacement of a support site allowed [m].
        contact_lost_n: a support whose normal force stays below this [N]...
        contact_lost_fraction: ...for more than this fraction of the hold has lost its contact.
        ee_error_m: largest end-effector position error allowed [m].
        saturation_fraction: an actuator at its limit for more than this fraction of the hold fails.
        settle_s: time excluded from the contact-loss and saturation counts (initial transient) [s].
    """

    fall_drop_m: float = 0.10
    com_drift_m: float = 0.03
    slip_m: float = 0.01
    contact_lost_n: float = 1.0
    contact_lost_fraction: float = 0.2
    ee_error_m: float = 0.03
    saturation_fraction: float = 0.2
    settle_s: float = 0.1


@dataclass
class ValidationResult:
    """Outcome of :func:`validate`; plain data (JSON via :meth:`to_json`).

    Attributes:
        verdict: ``"holds"`` or ``"fails"``.
        reason: the failed checks (empty when it holds).
        hold_s: simulated time [s] (shorter than asked when the manikin fell: the simulation
            stops at the fall); control_dt_s, physics_dt_s: steps [s].
        com_drift_m: largest horizontal COM displacement from the start [m].
        pelvis_drop_m: largest drop of the pelvis origin [m].
        supports: per support site: ``mu``, ``max_friction_ratio`` (tangential / normal of
            the support's total force, where the normal force > contact_lost_n), ``min_normal_force_n``,
            ``mean_force_n`` (world, on the body), ``reference_force_n``, ``slip_m`` (largest
            horizontal displacement of the site), ``lost_fraction``.
        peak_torques: largest |torque| per DOF over the hold after ``settle_s`` [N m] (the first
            steps carry the transient of the contacts settling).
        capacity_ratio: per DOF, the largest torque / capacity in its direction [-].
        peak_capacity_ratio: the largest of those; saturated_fraction: per saturated DOF, the
            fraction of the hold spent at the limit.
        static_torques: the static solver's torques of the posture [N m] (for comparison).
        ee_error_m: largest end-effector position error [m]; ee_angle_error_deg: orientation error.
        relaxed_steps: control steps whose feedforward QP had to be relaxed.
        other_contact_force_n: largest total force of body-environment contacts outside the
            supports (a knee touching a table...) [N].
        controller_step_s: median wall time of one control step [s].
        initial_penetration_m: deepest penetration of a body part outside the supports into the
            workstation or floor at the start [m] (the static solver's collision model is coarser).
        dof_names, support_names: orders of the series.
        t: times [s] (one per control step); joint_angles, torques (applied), com: series
            (steps x n); contact_forces: per support, (steps x 3) [N] measured in MuJoCo.
    """

    verdict: str
    reason: str
    hold_s: float
    control_dt_s: float
    physics_dt_s: float
    com_drift_m: float
    pelvis_drop_m: float
    supports: dict[str, dict[str, Any]]
    peak_torques: dict[str, float]
    capacity_ratio: dict[str, float]
    peak_capacity_ratio: float
    saturated_fraction: dict[str, float]
    static_torques: dict[str, float]
    ee_error_m: float
    ee_angle_error_deg: float
    relaxed_steps: int
    other_contact_force_n: float
    controller_step_s: float
    initial_penetration_m: float = 0.0
    dof_names: list[str] = field(default_factory=list)
    support_names: list[str] = field(default_factory=list)
    t: list[float] = field(default_factory=list)
    joint_angles: list[list[float]] = field(default_factory=list)
    torques: list[list[float]] = field(default_factory=list)
    contact_forces: dict[str, list[list[float]]] = field(default_factory=dict)
    com: list[list[float]] = field(default_factory=list)

    @property
    def holds(self) -> bool:
        """True when ``verdict == "holds"``."""
        return self.verdict == "holds"

    def summary(self) -> dict[str, Any]:
        """The figures without the time series (what the results folder stores)."""
        d = asdict(self)
        for k in ("t", "joint_angles", "torques", "contact_forces", "com"):
            d.pop(k)
        return _clean(d)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (JSON-compatible, NaN as None)."""
        return _clean(asdict(self))

    def to_json(self, **kwargs: Any) -> str:
        """JSON text."""
        return json.dumps(self.to_dict(), **kwargs)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ValidationResult:
        """Inverse of :meth:`to_dict`."""
        d = {k: (float("nan") if v is None and k in _FLOATS else v) for k, v in data.items()}
        return cls(**d)


_FLOATS = ("com_drift_m", "pelvis_drop_m", "peak_capacity_ratio", "ee_error_m", "ee_angle_error_deg",
           "other_contact_force_n", "controller_step_s")


def _clean(v: Any) -> Any:
    if isinstance(v, float | np.floating):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_clean(x) for x in v]
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    return v


# --------------------------------------------------------------------------- set-up helpers
def _frame(result: PostureResult, segment: str) -> np.ndarray:
    try:
        return np.asarray(result.segment_frames[segment], float).reshape(4, 4)
    except KeyError:
        raise ValidationError(f"result.segment_frames lacks {segment!r}: give a PostureResult of the "
                              "solver (it stores every segment's world frame)") from None


def _supports(result: PostureResult, model: HumanModel) -> list[dict[str, Any]]:
    """``{site, normal, mu, force, position, surface}`` of every support (root sole included)."""
    out = []
    floor_mu = next((c.mu for c in result.contacts if _on_floor(c.surface)), DEFAULT_FLOOR_MU)
    for c in result.contacts:
        out.append({"site": c.site, "normal": np.asarray(c.normal, float), "mu": float(c.mu),
                    "force": np.asarray(c.force, float), "position": np.asarray(c.position, float),
                    "surface": c.surface})
    if result.root in ("r_foot", "l_foot"):
        site = result.root[0] + "_sole"
        floor_sum = sum((np.asarray(c.force, float) for c in result.contacts if _on_floor(c.surface)),
                        np.zeros(3))
        grf = np.asarray(result.ground_reaction_force, float) if result.ground_reaction_force else None
        if grf is None or grf.shape != (3,):
            grf = np.array([0.0, 0.0, model.total_mass * 9.81])
        pos = model.site_poses(_q(result, model), root="pelvis", T_root=_frame(result, "pelvis"))[site][:3, 3]
        out.insert(0, {"site": site, "normal": np.array([0.0, 0.0, 1.0]), "mu": float(floor_mu),
                       "force": grf - floor_sum, "position": pos, "surface": "floor"})
    return out


def _free_qpos_adr(mjm: Any, idx: Any) -> int:
    """``qpos`` address of the pelvis free joint (position x, y, z, then the quaternion)."""
    return int(mjm.jnt_qposadr[int(mjm.dof_jntid[idx.free_dof_adr])])


def _on_floor(surface: str) -> bool:
    """Surfaces of the floor (``floor``, and ``floor_r``/``floor_l`` of a seated stance)."""
    return surface == "floor" or surface.startswith("floor_")


def _q(result: PostureResult, model: HumanModel) -> np.ndarray:
    try:
        return np.array([result.joint_angles[n] for n in model.dof_names], dtype=float)
    except KeyError as e:
        raise ValidationError(f"result.joint_angles lacks DOF {e.args[0]!r} of the model: the posture was "
                              "computed with another manikin; pass that model") from None


def _pads(supports: list[dict[str, Any]]) -> Environment | None:
    import trimesh

    from dhm_posture.environment.meshes import Environment, EnvironmentObject

    objs = []
    for k, s in enumerate(supports):
        if _on_floor(s["surface"]):
            continue
        n = s["normal"] / np.linalg.norm(s["normal"])
        T = np.eye(4)
        T[:3, :3] = frame_with_z(n)
        T[:3, 3] = s["position"] - n * PAD_SIZE_M[2] / 2
        box = trimesh.creation.box(extents=PAD_SIZE_M, transform=T)
        objs.append(EnvironmentObject(f"pad{k}_{s['site']}", box, mu=max(s["mu"], 0.0)))
    return Environment(tuple(objs)) if objs else None


def _contact_points(model: HumanModel, index: Any, supports: list[dict[str, Any]]) -> list[ContactPoint]:
    sk = model.skeleton
    sites = {s.name: s for s in sk.sites}
    pts = []
    for s in supports:
        st = sites[s["site"]]
        body = index.body(st.segment)
        p_site = np.asarray(st.position, float)
        if s["site"].endswith("_sole"):
            (x0, x1), hw, z = _sole_box(model, st.segment)
            for x in (x0, x1):
                for y in (-hw, hw):
                    pts.append(ContactPoint(s["site"], body, np.array([x, y, z]), s["normal"], s["mu"]))
        else:
            pts.append(ContactPoint(s["site"], body, p_site, s["normal"], s["mu"]))
    return pts


def _sole_box(model: HumanModel, foot: str) -> tuple[tuple[float, float], float, float]:
    """``((x_heel, x_toe), half_width, z_sole)`` of the sole box of segment ``foot`` (foot frame) [m]:
    from the heel site to the toe site, as wide as the foot capsule's diameter, bottom at the sole."""
    sites = {s.name: s for s in model.skeleton.sites if s.segment == foot}
    side = foot[0]
    heel, toe = np.asarray(sites[f"{side}_heel"].position, float), np.asarray(sites[f"{side}_toe"].position, float)
    seg = next(s for s in model.skeleton.segments if s.name == foot)
    return (float(heel[0]), float(toe[0])), float(seg.capsule[2]), float(heel[2])


def _build_model(model: HumanModel, env: Environment | None, supports: list[dict[str, Any]], *,
                 physics_dt: float, floor_mu: float, exclude_world: tuple[str, ...] = ()) -> tuple[Any, Any]:
    """The MuJoCo model of the validation: :func:`build_mujoco`'s, plus a sole box on each foot and
    the hand capsules of palm/grip supports thinned to their site (see the module docstring);
    the segments in ``exclude_world`` do not collide with the world (environment and floor)."""
    import mujoco

    from dhm_posture.dynamics.mjcf import BODY_CONAFFINITY, BODY_CONTYPE, to_mjcf

    base, idx = build_mujoco(model, env, timestep=physics_dt, floor_mu=floor_mu)
    spec = mujoco.MjSpec.from_string(to_mjcf(model, environment=env, timestep=physics_dt, floor_mu=floor_mu))
    for foot in ("r_foot", "l_foot"):
        (x0, x1), hw, z = _sole_box(model, foot)
        g = spec.body(foot).add_geom()
        g.name = f"{foot}_sole_box"
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        th = SOLE_BOX_THICKNESS_M / 2
        g.size = [(x1 - x0) / 2, hw, th]
        g.pos = [(x0 + x1) / 2, 0.0, z + th]
        g.contype, g.conaffinity = BODY_CONTYPE, BODY_CONAFFINITY
        g.mass = 0.0
        g.density = 0.0
    sites = {s.name: s for s in model.skeleton.sites}
    segs = {s.name: s for s in model.skeleton.segments}
    for s in supports:
        if _on_floor(s["surface"]) or s["site"].endswith("_sole"):
            continue
        st = sites[s["site"]]
        seg = segs[st.segment]
        p0, p1, r = (np.asarray(seg.capsule[0], float), np.asarray(seg.capsule[1], float), float(seg.capsule[2]))
        p = np.asarray(st.position, float)
        u = p1 - p0
        t = 0.0 if not u.any() else float(np.clip((p - p0) @ u / (u @ u), 0.0, 1.0))
        dist = float(np.linalg.norm(p - (p0 + t * u)))
        if dist < r:
            geom = spec.geom(f"{st.segment}_capsule")
            geom.size = [max(dist, 1e-3), geom.size[1], geom.size[2]]
        parent = seg.parent
        if parent is not None and st.segment.endswith("_hand"):
            ex = spec.add_exclude()
            ex.bodyname1, ex.bodyname2 = parent, "world"
    for seg_name in exclude_world:
        ex = spec.add_exclude()
        ex.bodyname1, ex.bodyname2 = seg_name, "world"
    mjm = spec.compile()
    # the added geoms change no body, joint, site or actuator id: the index stays valid
    if (mjm.nq, mjm.nv, mjm.nu, mjm.nbody, mjm.nsite) != (base.nq, base.nv, base.nu, base.nbody, base.nsite):
        raise ValidationError("internal: the validation model does not match build_mujoco's")  # pragma: no cover
    return mjm, idx


# --------------------------------------------------------------------------- validate
def validate(result: PostureResult, model: HumanModel, environment: Environment | None = None, *,
             hold_s: float = 3.0, task_force: bool = True, control_dt: float = 0.01,
             physics_dt: float = 0.002, weights: ControllerWeights | None = None,
             gains: ControllerGains | None = None, tolerances: ValidationTolerances | None = None,
             solver: str = "daqp", floor_mu: float | None = None, impratio: float = 10.0,
             noslip_iterations: int = 5) -> ValidationResult:
    """Hold the predicted posture in MuJoCo under the controller and judge it.

    Args:
        result: the predicted posture (feasible or the best iterate of an infeasible one).
        model: the manikin it was computed with.
        environment: the workstation (world frame); ``None``: floor, plus a pad under each
            non-floor support (see the module docstring).
        hold_s: simulated time [s].
        task_force: apply the task force/moment of ``result.task`` (False: hold without it).
        control_dt: control step [s] (0.01 as in the paper).
        physics_dt: MuJoCo step [s]; must divide ``control_dt``.
        weights, gains: controller settings (paper defaults).
        tolerances: thresholds of the verdict.
        solver: QP solver (CasADi conic plugin).
        floor_mu: floor friction [-] (default: the posture's floor contacts' mu).
        impratio: MuJoCo's frictional-to-normal impedance ratio (higher: stiffer friction, less creep).
        noslip_iterations: iterations of MuJoCo's no-slip solver (removes the creep of soft friction).

    Returns:
        A :class:`ValidationResult`.

    Raises:
        ValidationError: a result without segment frames or joint angles of this model, a
            seated posture (not supported yet), or bad times.
    """
    import mujoco

    for name, v in (("hold_s", hold_s), ("control_dt", control_dt), ("physics_dt", physics_dt)):
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ValidationError(f"{name} must be a positive number of seconds, got {v!r}")
    nsub = round(control_dt / physics_dt)
    if nsub < 1 or abs(nsub * physics_dt - control_dt) > 1e-9:
        raise ValidationError(f"physics_dt={physics_dt} must divide control_dt={control_dt}")
    tol = tolerances or ValidationTolerances()
    if result.root not in ("r_foot", "l_foot"):
        raise ValidationError(f"result.root={result.root!r}: only standing postures (root r_foot or l_foot) "
                              "can be validated; the seat support of a seated stance is not modelled yet")
    q = _q(result, model)
    Tp = _frame(result, "pelvis")
    supports = _supports(result, model)
    env = environment if environment is not None else _pads(supports)
    fmu = floor_mu if floor_mu is not None else next((s["mu"] for s in supports if _on_floor(s["surface"])),
                                                     DEFAULT_FLOOR_MU)
    mjm, idx = _build_model(model, env, supports, physics_dt=physics_dt, floor_mu=float(fmu))
    # Coulomb's (elliptic) cone and a high impedance ratio: MuJoCo's soft friction creeps under a
    # sustained tangential load with the default impratio=1 (tens of mm in a 2 s hold)
    mjm.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    mjm.opt.impratio = float(impratio)
    mjm.opt.noslip_iterations = int(noslip_iterations)
    d = mujoco.MjData(mjm)
    d.qpos[:] = idx.qpos(model, q, root="pelvis", T_root=Tp, nq=mjm.nq)
    d.qpos[_free_qpos_adr(mjm, idx) + 2] -= INITIAL_SINK_M
    d.qvel[:] = 0.0
    mujoco.mj_forward(mjm, d)
    # deepest penetration of body geoms outside the supports into the world at the start
    sup_bodies = {idx.body(next(st.segment for st in model.skeleton.sites if st.name == s["site"]))
                  for s in supports}
    penetration, pen_body = 0.0, ""
    for con in d.contact[: d.ncon]:
        b1, b2 = int(mjm.geom_bodyid[con.geom1]), int(mjm.geom_bodyid[con.geom2])
        body = b2 if b1 == 0 else b1 if b2 == 0 else -1
        if body > 0 and body not in sup_bodies and -con.dist > penetration:
            penetration = float(-con.dist)
            pen_body = mujoco.mj_id2name(mjm, mujoco.mjtObj.mjOBJ_BODY, body) or ""
    # references
    task = result.task or {}
    ees: list[EndEffectorTarget] = []
    site_id = -1
    F = np.zeros(3)
    Mo = np.zeros(3)
    if task.get("end_effector"):
        site_id = idx.site(task["end_effector"])
        if task_force:
            F = np.asarray(task.get("force") or [0, 0, 0], float)
            Mo = np.asarray(task.get("moment") or [0, 0, 0], float)
        ees.append(EndEffectorTarget(site_id, d.site_xpos[site_id].copy(),
                                     d.site_xmat[site_id].reshape(3, 3).copy(), F, Mo))
    tau_ref = np.array([result.torques.get(n, 0.0) for n in model.dof_names]) if result.torques else None
    if tau_ref is not None and not task_force and np.any(F):
        tau_ref = None
    ref = ControlReference(
        qpos=d.qpos.copy(), com=d.subtree_com[idx.body("pelvis")].copy(),
        thorax_rotation=d.xmat[idx.body("thorax")].reshape(3, 3).copy(),
        head_rotation=d.xmat[idx.body("head")].reshape(3, 3).copy(), end_effectors=tuple(ees),
        support_forces={s["site"]: s["force"] for s in supports} if task_force or not task else {},
        torques=tau_ref)
    pts = _contact_points(model, idx, supports)
    ctrl = WholeBodyController(mjm, idx, pts, ref, weights=weights, gains=gains, solver=solver)
    # support bookkeeping
    sup_names = [s["site"] for s in supports]
    sites = {st.name: st for st in model.skeleton.sites}
    sup_body = {s: idx.body(sites[s].segment) for s in sup_names}
    body_sup = {b: s for s, b in sup_body.items()}

    sup_site = {s: idx.site(s) for s in sup_names}
    p0 = {s: d.site_xpos[sup_site[s]].copy() for s in sup_names}
    pelvis = idx.body("pelvis")
    z0 = float(d.xpos[pelvis][2])
    com0 = d.subtree_com[pelvis].copy()
    ee_body = int(mjm.site_bodyid[site_id]) if site_id >= 0 else -1

    def apply_task() -> None:
        if ee_body < 0:
            return
        p = d.site_xpos[site_id]
        c = d.xipos[ee_body]
        d.xfrc_applied[ee_body, :3] = -F
        d.xfrc_applied[ee_body, 3:] = -Mo + np.cross(p - c, -F)

    nsteps = round(hold_s / control_dt)
    n = model.n_dof
    T_ = np.zeros(nsteps)
    Q_ = np.zeros((nsteps, n))
    TAU_ = np.zeros((nsteps, n))
    COM_ = np.zeros((nsteps, 3))
    CF_ = {s: np.zeros((nsteps, 3)) for s in sup_names}
    SLIP_ = {s: 0.0 for s in sup_names}
    other = np.zeros(nsteps)
    ee_err = ee_ang = 0.0
    relaxed = 0
    times = []
    fbuf = np.zeros(6)
    finite = True
    z_min = z0
    act = idx.actuator_id
    for k in range(nsteps):
        st, finite = advance(mjm, d, ctrl, act, nsub, apply_task)
        times.append(st.wall_time_s)
        relaxed += int(st.relaxed)
        if not finite:
            nsteps = k
            break
        T_[k] = d.time
        Q_[k] = d.qpos[idx.qpos_adr]
        TAU_[k] = st.tau
        COM_[k] = d.subtree_com[pelvis]
        z_min = min(z_min, float(d.xpos[pelvis][2]))
        for c_i in range(d.ncon):
            con = d.contact[c_i]
            b1, b2 = int(mjm.geom_bodyid[con.geom1]), int(mjm.geom_bodyid[con.geom2])
            mujoco.mj_contactForce(mjm, d, c_i, fbuf)
            fw = con.frame.reshape(3, 3).T @ fbuf[:3]  # force on geom2, world
            if b2 != 0 and b1 == 0:
                body, f_on_body = b2, fw
            elif b1 != 0 and b2 == 0:
                body, f_on_body = b1, -fw
            else:
                continue
            s = body_sup.get(body)
            if s is None:
                other[k] += float(np.linalg.norm(f_on_body))
            else:
                CF_[s][k] += f_on_body
        for s in sup_names:
            dp = d.site_xpos[sup_site[s]] - p0[s]
            SLIP_[s] = max(SLIP_[s], float(np.linalg.norm(dp[:2])))
        if z0 - z_min > tol.fall_drop_m:  # fallen: the rest of the hold tells nothing more
            nsteps = k + 1
            break
        if ees:
            ee_err = max(ee_err, float(np.linalg.norm(d.site_xpos[site_id] - ees[0].position)))
            ee_ang = max(ee_ang, math.degrees(float(np.linalg.norm(
                rotation_error(ees[0].rotation, d.site_xmat[site_id].reshape(3, 3))))))
    T_, Q_, TAU_, COM_ = T_[:nsteps], Q_[:nsteps], TAU_[:nsteps], COM_[:nsteps]
    CF_ = {s: v[:nsteps] for s, v in CF_.items()}
    other = other[:nsteps]
    # figures
    fails: list[str] = []
    if not finite:
        fails.append("simulation diverged (non-finite state)")
    com_drift = float(np.max(np.linalg.norm(COM_[:, :2] - com0[:2], axis=1))) if nsteps else float("nan")
    pelvis_drop = float(z0 - z_min)
    com_drop = float(com0[2] - COM_[:, 2].min()) if nsteps else 0.0
    pelvis_drop = max(pelvis_drop, com_drop)
    if pelvis_drop > tol.fall_drop_m:
        fails.append(f"fall: the pelvis/COM dropped {pelvis_drop * 1000:.0f} mm")
    if com_drift > tol.com_drift_m:
        fails.append(f"balance lost: the COM moved {com_drift * 1000:.0f} mm horizontally")
    settle = T_ > tol.settle_s
    sup_out: dict[str, dict[str, Any]] = {}
    for s_d in supports:
        s = s_d["site"]
        Fs = CF_[s]
        nrm = s_d["normal"] / np.linalg.norm(s_d["normal"])
        fn = Fs @ nrm
        ft = np.linalg.norm(Fs - np.outer(fn, nrm), axis=1)
        loaded = fn > tol.contact_lost_n
        ratio = float(np.max(ft[loaded] / fn[loaded])) if loaded.any() else float("nan")
        lost = float(np.mean(~loaded[settle])) if settle.any() else 0.0
        sup_out[s] = {"surface": s_d["surface"], "mu": s_d["mu"], "max_friction_ratio": ratio,
                      "min_normal_force_n": float(fn[settle].min()) if settle.any() else float("nan"),
                      "mean_force_n": Fs[settle].mean(axis=0).tolist() if settle.any() else [],
                      "reference_force_n": s_d["force"].tolist(), "slip_m": SLIP_[s], "lost_fraction": lost}
        if SLIP_[s] > tol.slip_m:
            fails.append(f"{s} slid {SLIP_[s] * 1000:.0f} mm")
        if lost > tol.contact_lost_fraction:
            fails.append(f"{s} lost contact ({lost:.0%} of the hold)")
        elif math.isfinite(ratio) and ratio > s_d["mu"] * 1.02 and SLIP_[s] > 0.5 * tol.slip_m:
            fails.append(f"{s}: friction ratio {ratio:.2f} > mu {s_d['mu']:.2f}")
    names = list(model.dof_names)
    lo, hi = ctrl.tau_lo, ctrl.tau_hi
    peak = np.max(np.abs(TAU_[settle]), axis=0) if settle.any() else np.zeros(n)
    ratio_t = np.where(TAU_ >= 0, TAU_ / np.where(hi > 0, hi, np.inf), TAU_ / np.where(lo < 0, lo, -np.inf))
    cap = np.max(ratio_t, axis=0) if nsteps else np.zeros(n)
    sat = (ratio_t >= 1.0 - 1e-9)[settle] if settle.any() else np.zeros((0, n), bool)
    sat_frac = sat.mean(axis=0) if len(sat) else np.zeros(n)
    saturated = {names[i]: float(sat_frac[i]) for i in range(n) if sat_frac[i] > 0}
    worst_sat = [k for k, v in saturated.items() if v > tol.saturation_fraction]
    if worst_sat:
        fails.append("over-strength: at the torque limit " + ", ".join(worst_sat[:4]))
    if ees and ee_err > tol.ee_error_m:
        fails.append(f"end-effector left the target by {ee_err * 1000:.0f} mm")
    if fails and penetration > 0.005:
        fails.append(f"(the posture starts with the {pen_body} {penetration * 1000:.0f} mm inside the workstation)")
    return ValidationResult(
        verdict="fails" if fails else "holds", reason="; ".join(fails), hold_s=float(nsteps * control_dt),
        control_dt_s=control_dt, physics_dt_s=physics_dt, com_drift_m=com_drift, pelvis_drop_m=pelvis_drop,
        supports=sup_out, peak_torques=dict(zip(names, peak.tolist(), strict=True)),
        capacity_ratio=dict(zip(names, cap.tolist(), strict=True)), peak_capacity_ratio=float(cap.max()),
        saturated_fraction=saturated, static_torques=dict(result.torques), ee_error_m=ee_err if ees else float("nan"),
        ee_angle_error_deg=ee_ang if ees else float("nan"), relaxed_steps=relaxed,
        other_contact_force_n=float(other.max()) if nsteps else 0.0,
        controller_step_s=float(np.median(times)) if times else float("nan"),
        initial_penetration_m=penetration, dof_names=names,
        support_names=sup_names, t=T_.tolist(), joint_angles=Q_.tolist(), torques=TAU_.tolist(),
        contact_forces={s: v.tolist() for s, v in CF_.items()}, com=COM_.tolist())
