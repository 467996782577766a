"""The terms the three stage NLPs are stacked from (Selvan & Sen 2023, sec. 2.5, plus the comfort model).

A *term* is one kind of physics or preference — the task, one support, the keep-out half-spaces, the
stability of the root, effort and strength, posture preferences, comfort — written once as a small
function of the problem's :class:`Symbols`. Each returns a :class:`Term`: its objective per stage,
its stage-1 residuals (for the Levenberg-Marquardt pre-solve) and its constraint rows, each row in a
named :data:`GROUPS` group. :class:`~dhm_posture.solve.problem.PostureProblem` only stacks terms:
stage ``s`` minimises the sum of the terms' objectives for ``s`` subject to the rows of the groups
``STAGE_GROUPS[s]``, in :data:`GROUPS` order and, within a group, in the order the terms were added.

All expressions are CasADi SX in the decision vector ``x`` and the parameter vector ``p`` of the
problem's :class:`~dhm_posture.solve.layout.Layout` s; nothing numeric is baked in except the
manikin's constants (ranges of motion, strength, sole geometry) and the comfort model's data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from dhm_posture.contact.forces import force_in_contact_frame, friction_constraints
from dhm_posture.contact.surfaces import PlanarRegion, SupportForm
from dhm_posture.model.comfort import ComfortData
from dhm_posture.model.functions import ManikinFunctions
from dhm_posture.model.human import HumanModel
from dhm_posture.model.statics import GRAVITY
from dhm_posture.solve.layout import Layout
from dhm_posture.solve.task import Stance, SupportContact
from dhm_posture.stability import sole_corners_local

__all__ = ["GROUPS", "N_STAB", "STAGES", "STAGE_GROUPS", "WEIGHT_NAMES", "Row", "Symbols", "Term",
           "comfort_term", "effort_term", "feet_term", "keep_out_term", "standing_root", "posture_term", "seat_root", "stability_term",
           "support_form", "support_term", "task_term"]

STAGES = ("ik", "stability", "effort")
#: constraint groups, in the order their rows are stacked
GROUPS = ("region", "keep_out", "kin_eq", "kin_in", "friction", "stab_in", "stab_eq", "strength")
#: the groups each stage is constrained by
STAGE_GROUPS = {"ik": ("region", "keep_out"),
                "stability": ("region", "keep_out", "kin_eq", "kin_in", "friction", "stab_in", "stab_eq"),
                "effort": GROUPS}
#: stability inequalities: 4 centre-of-pressure half-planes, unilateral, friction, 2 torsion
N_STAB = 8
ZMP_ROWS = slice(0, 5)
FRICTION_ROWS = slice(5, 8)
G = float(-GRAVITY[2])  # [m/s^2], the model's gravity
#: the objective weights, in the order of the ``weights`` parameter block
WEIGHT_NAMES = ("w1", "w2", "w3", "w4", "w5", "w6", "w7", "w8", "w_reg", "w_reg_stability",
                "w_rom", "w_spine", "w_gaze", "w_face")


@dataclass(frozen=True)
class Row:
    """Constraint rows ``lb <= expr <= ub`` of one group."""

    group: str
    expr: ca.SX
    lb: np.ndarray | float
    ub: np.ndarray | float


@dataclass
class Term:
    """What one term adds to the stages: objectives, stage-1 residuals, constraint rows."""

    objective: dict[str, ca.SX] = field(default_factory=dict)
    residuals: list[ca.SX] = field(default_factory=list)
    rows: list[Row] = field(default_factory=list)

    def add(self, stage: str, expr: ca.SX) -> None:
        """Add ``expr`` to the objective of ``stage``."""
        self.objective[stage] = self.objective.get(stage, ca.SX(0)) + expr

    def row(self, group: str, expr: ca.SX, lb: np.ndarray | float = -np.inf, ub: np.ndarray | float = 0.0) -> None:
        """Add constraint rows (default ``expr <= 0``)."""
        if group not in GROUPS:
            raise ValueError(f"unknown constraint group {group!r}")
        self.rows.append(Row(group, expr, lb, ub))


@dataclass
class Symbols:
    """The symbols and kinematics every term is written in."""

    model: HumanModel
    fn: ManikinFunctions
    X: Layout
    P: Layout
    x: ca.SX
    p: ca.SX
    T: ca.SX            # world pose of the root
    Tsites: ca.SX
    Tsegs: ca.SX
    cols: list[ca.SX]   # per site: the external wrench on it (force, moment about the site), world

    @classmethod
    def build(cls, model: HumanModel, fn: ManikinFunctions, X: Layout, P: Layout, x: ca.SX, p: ca.SX,
              T: ca.SX) -> Symbols:
        """Kinematics of ``q = x[X['q']]`` from the root pose ``T``."""
        q = x[X["q"]]
        return cls(model, fn, X, P, x, p, T, fn.sites(q, T), fn.fk(q, T),
                   [ca.SX.zeros(6, 1) for _ in model.site_names])

    @property
    def q(self) -> ca.SX:
        """Joint angles [rad]."""
        return self.x[self.X["q"]]

    @property
    def bw(self) -> float:
        """Body weight [N]: the unit of the force variables."""
        return self.model.total_mass * G

    def w(self, name: str) -> ca.SX:
        """The objective weight ``name`` (a parameter)."""
        return self.p[self.P["weights"]][WEIGHT_NAMES.index(name)]

    def site(self, name: str) -> tuple[ca.SX, ca.SX]:
        """World position and rotation of a site."""
        k = self.model.site_names.index(name)
        return self.Tsites[0:3, 4 * k + 3], self.Tsites[0:3, 4 * k: 4 * k + 3]

    def seg(self, name: str) -> tuple[ca.SX, ca.SX]:
        """World position and rotation of a segment frame."""
        k = self.model.segment_index(name)
        return self.Tsegs[0:3, 4 * k + 3], self.Tsegs[0:3, 4 * k: 4 * k + 3]

    def apply(self, site: str, wrench: ca.SX) -> None:
        """Add an external wrench (force, moment) [N, N m] on ``site``."""
        k = self.model.site_names.index(site)
        self.cols[k] = self.cols[k] + wrench


# ---------------------------------------------------------------------------------- root pose
@dataclass
class SeatFrame:
    """The pelvis root of a seated stance, posed by the seat variables (u, v, psi)."""

    T: ca.SX          # world pose of the pelvis
    origin: ca.SX     # seat point under the pelvis_seat site
    normal: ca.SX     # seat normal
    R_E: ca.SX        # pelvis_seat site frame (x: facing, z: into the seat)
    term: Term


def seat_root(model: HumanModel, stance: Stance, x: ca.SX, p: ca.SX, X: Layout, P: Layout) -> SeatFrame:
    """``T_root = T_seat(u, v, psi) inv(T_pelvis_seat)`` and the seat-patch rows (all in the seat)."""
    seat = stance.seat
    assert seat is not None  # a seated stance has a seat (Stance checks it)
    xr = x[X["root"]]
    n_e = seat.polygon.shape[0]
    o_seat, R_seat, seat_region = PlanarRegion.symbolic_frame(p[P["seat_geom"]], xr[0:2], n_e)
    term = Term()
    term.row("region", seat_region)   # the pelvis_seat site on the seat (implied by the corners below)
    n_seat = R_seat[:, 2]
    ab = p[P["seat_ab"]]
    e_x = ca.cos(xr[2]) * ab[0:3] + ca.sin(xr[2]) * ab[3:6]
    e_z = -n_seat
    R_E = ca.horzcat(e_x, ca.cross(e_z, e_x), e_z)     # pelvis_seat site frame in the world
    st_seat = model.site("pelvis_seat")
    R_s = ca.DM(np.array(st_seat.rotation))
    R_root = ca.mtimes(R_E, R_s.T)
    T = ca.vertcat(ca.horzcat(R_root, o_seat - ca.mtimes(R_root, ca.DM(st_seat.position))), ca.DM([[0, 0, 0, 1]]))
    # the whole seat patch lies on the seat: its 4 corners inside the seat polygon
    sg = p[P["seat_geom"]]
    A_s = ca.reshape(sg[9: 9 + 2 * n_e], 2, n_e).T
    b_s = sg[9 + 2 * n_e: 9 + 3 * n_e]
    xs_, ys_ = sg[3:6], ca.cross(sg[6:9], sg[3:6])
    half = 0.5 * p[P["seat_patch"]]
    for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        off = sx * half[0] * R_E[:, 0] + sy * half[1] * R_E[:, 1]
        uv_c = xr[0:2] + ca.vertcat(ca.dot(xs_, off), ca.dot(ys_, off))
        term.row("region", ca.mtimes(A_s, uv_c) - b_s)
    return SeatFrame(T, o_seat, n_seat, R_E, term)


#: an auto stance keeps the other foot beside the root foot: across 0.12-0.60 m (ankle joint
#: centres, in the root foot's frame), at most 0.50 m ahead or behind, turned at most 40 deg
AUTO_FEET = {"min_across_m": 0.12, "max_across_m": 0.60, "max_along_m": 0.50, "max_turn_deg": 40.0}


def standing_root(x: ca.SX, p: ca.SX, X: Layout, P: Layout) -> ca.SX:
    """World pose of the root foot of an auto stance: the neutral root pose (parameter ``T_root``)
    turned by yaw about z and moved to (x, y) on the floor (decision variables ``root``)."""
    xr = x[X["root"]]
    c, sn = ca.cos(xr[2]), ca.sin(xr[2])
    place = ca.vertcat(ca.horzcat(c, -sn, 0, xr[0]), ca.horzcat(sn, c, 0, xr[1]),
                       ca.horzcat(0, 0, 1, p[P["floor_h"]]), ca.DM([[0, 0, 0, 1]]))
    return ca.mtimes(place, ca.reshape(p[P["T_root"]], 4, 4))


def feet_term(s: Symbols, root_side: str, other_side: str, *, has_target: bool) -> Term:
    """The other foot beside the root foot (:data:`AUTO_FEET`), as region rows (stage 1 too); in
    stage 3, ``w_face (1 - cos)`` of the angle between the feet's mean facing and the horizontal
    direction from the feet to the task target (people face their work)."""
    term = Term()
    o_r, R_r = s.seg(f"{root_side}_foot")
    o_o, R_o = s.seg(f"{other_side}_foot")
    d = ca.mtimes(R_r.T, o_o - o_r)
    side = 1.0 if other_side == "l" else -1.0     # +y is left
    a = AUTO_FEET
    term.row("region", ca.vertcat(a["min_across_m"] - side * d[1], side * d[1] - a["max_across_m"],
                                  d[0] - a["max_along_m"], -d[0] - a["max_along_m"],
                                  math.cos(math.radians(a["max_turn_deg"])) - ca.dot(R_o[:, 0], R_r[:, 0])))
    if has_target:
        facing = (R_r[0:2, 0] + R_o[0:2, 0]) / 2
        to_target = s.p[s.P["t_pos"]][0:2] - (o_r[0:2] + o_o[0:2]) / 2
        cos_f = ca.dot(facing, to_target) / ca.sqrt((ca.sumsqr(facing) + 1e-12) * (ca.sumsqr(to_target) + 1e-4))
        term.add("effort", s.w("w_face") * (1 - cos_f))
    return term


# ---------------------------------------------------------------------------------- task
def task_term(s: Symbols, end_effector: str, *, use_z: bool, use_x: bool) -> Term:
    """The end-effector on the target position, its z/x axes on the target's; the task wrench on it."""
    term = Term()
    Eo, ER = s.site(end_effector)
    p, P = s.p, s.P
    w1, w2, w3 = s.w("w1"), s.w("w2"), s.w("w3")
    tpos, tz, tx = p[P["t_pos"]], p[P["t_z"]], p[P["t_x"]]
    term.add("ik", w1 * ca.sumsqr(Eo - tpos))
    term.residuals.append(ca.sqrt(w1) * (Eo - tpos))
    term.row("kin_eq", Eo - tpos, 0.0, 0.0)
    if use_z:
        term.add("ik", w2 * ca.sumsqr(ER[:, 2] - tz[0:3]))
        term.residuals.append(ca.sqrt(w2) * (ER[:, 2] - tz[0:3]))
        term.row("kin_eq", ca.vertcat(ca.dot(ER[:, 2], tz[3:6]), ca.dot(ER[:, 2], tz[6:9])), 0.0, 0.0)
        term.row("kin_in", 0.5 - ca.dot(ER[:, 2], tz[0:3]))
    if use_x:
        term.add("ik", w3 * ca.sumsqr(ER[:, 0] - tx[0:3]))
        term.residuals.append(ca.sqrt(w3) * (ER[:, 0] - tx[0:3]))
        if use_z:
            term.row("kin_eq", ca.dot(ER[:, 0], ca.cross(tz[0:3], tx[0:3])), 0.0, 0.0)
        else:
            term.row("kin_eq", ca.vertcat(ca.dot(ER[:, 0], tx[3:6]), ca.dot(ER[:, 0], tx[6:9])), 0.0, 0.0)
        term.row("kin_in", 0.5 - ca.dot(ER[:, 0], tx[0:3]))
    s.apply(end_effector, -p[P["t_wrench"]])
    return term


# ---------------------------------------------------------------------------------- supports
@dataclass
class SupportTerm:
    """One support's term and the reaction it puts on the body."""

    term: Term
    force: ca.SX         # world force on the body [N]
    cop: ca.SX           # world point of application
    free_moment: ca.SX   # free (torsional) moment about the surface normal [N m], world


def sole_radius(model: HumanModel, side: str) -> float:
    """Mean radius (2/3 R) of the disc of a sole's area [m]: the torsional friction arm."""
    sl = sole_corners_local(model, side)
    return (2.0 / 3.0) * math.sqrt((sl[1, 0] - sl[0, 0]) * (sl[2, 1] - sl[1, 1]) / math.pi)


def support_form(c: SupportContact, *, general: bool) -> SupportForm:
    """How support ``c``'s surface enters the structure: with ``general``
    (``SolverOptions.general_supports``) a point contact (hand) in the general form, so that a plane
    and a cylinder support share one problem; otherwise, and for area contacts (soles, the stance's
    floor), in the kind's own form."""
    return SupportForm.of(c.surface, general=general and not c.area_contact)


def support_term(s: Symbols, i: int, c: SupportContact, form: SupportForm, force_model: str) -> SupportTerm:
    """Site ``c.site`` on its surface in ``form`` (site z against the normal), its reaction in the friction cone."""
    term = Term()
    x, p, X, P = s.x, s.p, s.X, s.P
    w1, w2 = s.w("w1"), s.w("w2")
    So, SR = s.site(c.site)
    o_t, R_t, region = form.symbolic_frame(p[P[f"geom{i}"]], x[X[f"p{i}"]])
    term.add("ik", w1 * ca.sumsqr(So - o_t) + w2 * ca.sumsqr(SR[:, 2] + R_t[:, 2]))
    term.residuals.append(ca.vertcat(ca.sqrt(w1) * (So - o_t), ca.sqrt(w2) * (SR[:, 2] + R_t[:, 2])))
    term.row("kin_eq", So - o_t, 0.0, 0.0)
    term.row("kin_eq", ca.vertcat(ca.dot(SR[:, 2], R_t[:, 0]), ca.dot(SR[:, 2], R_t[:, 1])), 0.0, 0.0)
    term.row("kin_in", 0.5 + ca.dot(SR[:, 2], R_t[:, 2]))
    if region.numel() > 0:
        term.row("region", region)
    fi = x[X[f"f{i}"]]
    # force variables are in units of body weight (scaling for the solvers)
    f_world = s.bw * ca.mtimes(R_t, force_in_contact_frame(force_model, fi))
    term.row("friction", friction_constraints(force_model, fi, p[P[f"mu{i}"]]))
    if force_model == "cartesian":   # makes the stage-2 feasibility problem well posed in the forces
        term.add("stability", s.w("w_reg_stability") * ca.sumsqr(fi))
    moment, free_moment, cop_world = ca.SX.zeros(3), ca.SX.zeros(3), So
    if c.area_contact:
        cop = x[X[f"cop{i}"]]
        off = SR[:, 0] * cop[0] + SR[:, 1] * cop[1]
        tn = s.bw * x[X[f"tn{i}"]][0]  # variable in body weight x 1 m
        free_moment = tn * R_t[:, 2]
        moment = ca.cross(off, f_world) + free_moment
        cop_world = So + off
        # torsional friction of the sole patch, |tn| <= mu rho f_n (rho as for the root sole)
        rho_c = sole_radius(s.model, c.site[0])
        fn_c = ca.dot(f_world, R_t[:, 2])
        mu_c = p[P[f"mu{i}"]]
        term.row("friction", ca.vertcat(tn - mu_c * rho_c * fn_c, -tn - mu_c * rho_c * fn_c))
    s.apply(c.site, ca.vertcat(f_world, moment))
    return SupportTerm(term, f_world, cop_world, free_moment)


# ---------------------------------------------------------------------------------- keep-out
def keep_out_term(s: Symbols, n_slots: int) -> Term:
    """``n_slots`` half-spaces, each keeping one body point (segment selector, point) out: ``<= 0``."""
    term = Term()
    n_seg = len(s.model.segment_names)
    for j in range(n_slots):
        kp = s.p[s.P[f"ko{j}"]]
        sel, pt, nrm, off = kp[0:n_seg], kp[n_seg:n_seg + 3], kp[n_seg + 3:n_seg + 6], kp[n_seg + 6]
        world = ca.SX.zeros(3)
        for k in range(n_seg):
            world = world + sel[k] * (ca.mtimes(s.Tsegs[0:3, 4 * k: 4 * k + 3], pt) + s.Tsegs[0:3, 4 * k + 3])
        term.row("keep_out", off - ca.dot(nrm, world))
    return term


# ---------------------------------------------------------------------------------- stability
@dataclass
class RootPatch:
    """Where the root reaction acts: its plane, patch axes and size, friction."""

    p0: ca.SX       # point of the support plane the moments are taken about
    normal: ca.SX
    ex: ca.SX
    ey: ca.SX
    length: ca.SX | float
    width: ca.SX | float
    cx: float       # patch centre along ex from ``ref`` [m]
    ref: ca.SX      # patch reference point
    mu: ca.SX


@dataclass
class StabilityTerm:
    """The stability rows and what the report needs of them."""

    term: Term
    rows: ca.SX                                # the N_STAB inequality rows (before slacks)
    floor: tuple[ca.SX, ca.SX, ca.SX]          # total floor force, moment about p0, p0


def root_patch(s: Symbols, stance: Stance, seat: SeatFrame | None, root_side: str) -> RootPatch:
    """The seat patch under the pelvis (seated) or the root sole on the floor."""
    p, P = s.p, s.P
    if seat is not None:
        # the seat reaction about the seat point under the pelvis_seat site, on the seat plane
        L, B = p[P["seat_patch"]][0], p[P["seat_patch"]][1]
        return RootPatch(seat.origin, seat.normal, seat.R_E[:, 0], seat.R_E[:, 1], L, B, 0.0, seat.origin,
                         p[P["mu_seat"]])
    p_r = s.T[0:3, 3]
    R_root = s.T[0:3, 0:3]
    sl = sole_corners_local(s.model, root_side)
    return RootPatch(ca.vertcat(p_r[0], p_r[1], p[P["floor_h"]]), ca.DM([0.0, 0.0, 1.0]), R_root[:, 0],
                     R_root[:, 1], sl[1, 0] - sl[0, 0], sl[2, 1] - sl[1, 1], 0.5 * (sl[0, 0] + sl[1, 0]), p_r,
                     p[P["mu_floor"]])


def _rect_rows(patch: RootPatch, Zw0: ca.SX, Fv: ca.SX, scale: ca.SX | float) -> ca.SX:
    """``Fv (z - ref)`` inside the root patch (scaled about its centre), along the patch axes."""
    Zw = Zw0 + Fv * (patch.p0 - patch.ref)
    Zl = ca.vertcat(ca.dot(patch.ex, Zw), ca.dot(patch.ey, Zw))
    L, B, cx = patch.length, patch.width, patch.cx
    return ca.vertcat(Zl[0] - Fv * cx - scale * 0.5 * L * Fv, -(Zl[0] - Fv * cx) - scale * 0.5 * L * Fv,
                      Zl[1] - scale * 0.5 * B * Fv, -Zl[1] - scale * 0.5 * B * Fv)


def stability_term(s: Symbols, patch: RootPatch, root_wrench: ca.SX, *, seated: bool,
                   aux_floor: SupportTerm | None, sides: tuple[str, str]) -> StabilityTerm:
    """ZMP in the functional stability region, unilateral root reaction, its friction cone and torsion.

    Multiplied out so that no division by the normal force is needed (module docstring of
    :mod:`dhm_posture.solve.problem`). With ``aux_floor`` (both-feet stance) each foot's CoP stays in its
    sole and the total ZMP is a convex combination of the FSR-scaled corners of both soles.
    """
    term = Term()
    x, p, X, P, bw = s.x, s.p, s.X, s.P, s.bw
    F_r, M_r = root_wrench[0:3], root_wrench[3:6]
    p_r, p0, n_r = s.T[0:3, 3], patch.p0, patch.normal
    M0 = M_r + ca.cross(p_r - p0, F_r)
    Fv = ca.dot(F_r, n_r)
    Zw0 = ca.cross(n_r, M0)   # Fv (z - p0) = n x M0 for the ZMP / CoP z on the support plane
    fsr = p[P["fsr"]]
    slack = x[X["s"]]
    rows: list[ca.SX] = []
    if aux_floor is not None:
        rows.append(_rect_rows(patch, Zw0, Fv, 1.0) / bw)
        f_aux, cop_aux, m_aux = aux_floor.force, aux_floor.cop, aux_floor.free_moment
        Ft = F_r + f_aux
        M0t = M0 + ca.cross(cop_aux - p0, f_aux) + m_aux
        root_side, other_side = sides
        corners = [ca.mtimes(s.T[0:3, 0:3], ca.DM(cc)) + s.T[0:3, 3] for cc in sole_corners_local(s.model, root_side)]
        fo, fR = s.seg(f"{other_side}_foot")
        corners += [ca.mtimes(fR, ca.DM(cc)) + fo for cc in sole_corners_local(s.model, other_side)]
        C = ca.horzcat(*corners)[0:2, :]
        mean = ca.sum2(C) / 8
        Cs = ca.repmat(mean, 1, 8) + fsr * (C - ca.repmat(mean, 1, 8))
        wv, ev_ = x[X["w"]], x[X["e"]]
        hull = ca.mtimes(Cs, wv) - p0[0:2]
        term.row("stab_eq", (ca.vertcat(-M0t[1], M0t[0]) - Ft[2] * hull) / bw - ev_[0:2] + ev_[2:4], 0.0, 0.0)
        term.row("stab_eq", ca.sum1(wv) - 1, 0.0, 0.0)
        hull_viol = ca.sum1(ev_)
        reg_extra = ca.sumsqr(wv - 1.0 / 8)
        floor = (Ft, M0t, p0)
    else:
        rows.append(_rect_rows(patch, Zw0, Fv, fsr) / bw)
        hull_viol, reg_extra = ca.SX(0), ca.SX(0)
        floor = (F_r, M0, p0)
    # root reaction: unilateral, friction cone, torsional friction
    mu_f, L, B = patch.mu, patch.length, patch.width
    rows.append(-Fv / bw)
    rows.append((ca.sumsqr(F_r - Fv * n_r) - (mu_f * Fv) ** 2) / bw**2)
    rho = (2.0 / 3.0) * (ca.sqrt(L * B / math.pi) if seated else math.sqrt(L * B / math.pi))
    FvMv = Fv * ca.dot(M0, n_r) - ca.dot(ca.cross(Zw0, F_r), n_r)
    rows.append((FvMv - mu_f * rho * Fv**2) / (bw**2 * rho))
    rows.append((-FvMv - mu_f * rho * Fv**2) / (bw**2 * rho))
    stab_rows = ca.vertcat(*rows)
    if stab_rows.numel() != N_STAB:  # internal invariant: the slack layout depends on it
        raise RuntimeError(f"stability rows: {stab_rows.numel()} != {N_STAB}")
    term.row("stab_in", stab_rows - slack)
    # exact (L1) penalty of the slacks: zero violation is reached exactly whenever it is possible
    term.add("stability", s.w("w4") * (ca.sum1(slack[ZMP_ROWS]) + hull_viol) + s.w("w5") * ca.sum1(slack[FRICTION_ROWS]))
    term.add("stability", s.w("w_reg_stability") * reg_extra)
    # the tiny hull-weight term only removes the null space of the weights (not in the paper)
    term.add("effort", 1e-6 * reg_extra)
    return StabilityTerm(term, stab_rows, floor)


# ---------------------------------------------------------------------------------- effort
@dataclass
class EffortTerm:
    """Effort objective and strength rows; the effort expressions for the report."""

    term: Term
    lam: ca.SX
    lam_joint: ca.SX
    lam_overall: ca.SX
    strength: ca.SX


def effort_term(s: Symbols, tau: ca.SX) -> EffortTerm:
    """``w6 lambda_overall`` and ``-cap_neg <= tau / lambda_max <= cap_pos`` (paper eq. 10)."""
    term = Term()
    lam, lam_j, lam_o = s.fn.effort(tau)
    dofs = s.model.skeleton.dofs
    cap_pos = ca.DM([d.tau_pos for d in dofs])
    cap_neg = ca.DM([d.tau_neg for d in dofs])
    # strength as one two-sided row per DOF, scaled by the mean capacity
    cap_mid = 0.5 * (cap_pos + cap_neg)
    g_strength = tau / (s.p[s.P["lambda_max"]] * cap_mid)
    term.row("strength", g_strength, -np.asarray(cap_neg / cap_mid).ravel(), np.asarray(cap_pos / cap_mid).ravel())
    term.add("effort", s.w("w6") * lam_o)
    return EffortTerm(term, lam, lam_j, lam_o, g_strength)


# ---------------------------------------------------------------------------------- posture preferences
def posture_term(s: Symbols) -> Term:
    """Joint deviation and left-right symmetry (paper's w7, w8) plus the stage-1/2 regularisers.

    The deviation of stage 3 is ``sum_i g_i (q_i - q_nom,i)^2`` with per-DOF weights ``g`` (parameter
    ``dev_w``): all 1 for the paper's objective, the comfort model's range-normalised weights by
    default. Stages 1 and 2 keep the plain ``sum (q - q_nom)^2`` as a small regulariser.
    """
    term = Term()
    q, m = s.q, s.model
    q_nom = s.p[s.P["q_nom"]]
    dev = ca.sumsqr(q - q_nom)
    dev_w = ca.dot(s.p[s.P["dev_w"]], (q - q_nom) ** 2)
    pairs = [(m.dof_index(d), m.dof_index("l_" + d[2:])) for d in m.dof_names if d.startswith("r_")]
    sym = sum((2 * (q[a] - q[b]) ** 2 for a, b in pairs), ca.SX(0))
    term.add("ik", s.w("w_reg") * dev)
    term.add("stability", s.w("w_reg_stability") * dev)
    term.add("effort", s.w("w7") * dev_w + s.w("w8") * sym)
    return term


def comfort_term(s: Symbols, data: ComfortData, end_effector: str | None) -> Term:
    """End-range avoidance, spine coupling and gaze (stage 3; see :mod:`dhm_posture.solve.comfort`)."""
    term = Term()
    term.add("effort", s.w("w_rom") * end_range_penalty(s, data))
    term.add("effort", s.w("w_spine") * spine_coupling_penalty(s, data))
    if end_effector is not None:
        term.add("effort", s.w("w_gaze") * gaze_penalty(s, data))
    return term


def end_range_penalty(s: Symbols, data: ComfortData) -> ca.SX:
    """``sum_i w_lo,i b(d_lo,i) + w_hi,i b(d_hi,i)``, ``b(d) = max(0, 1 - d / band_i)^3`` (C2-smooth).

    ``d`` is the distance [rad] to the lower/upper range-of-motion limit; 1 at the limit, 0 from a
    band's width inside. Per-side weights are parameters (``rom_lo``, ``rom_hi``), so the side a
    neutral posture itself rests on (a straight knee) can be left free.
    """
    q, p, P, m = s.q, s.p, s.P, s.model
    inv = ca.DM(1.0 / data.band_rad(m))
    lo = ca.fmax(0, 1 - (q - ca.DM(m.lower)) * inv) ** 3
    hi = ca.fmax(0, 1 - (ca.DM(m.upper) - q) * inv) ** 3
    return ca.dot(p[P["rom_lo"]], lo) + ca.dot(p[P["rom_hi"]], hi)


def spine_coupling_penalty(s: Symbols, data: ComfortData) -> ca.SX:
    """``sum_pairs ((q_a R_b - q_b R_a) / (R_a + R_b))^2`` [rad^2]: neighbouring spine regions share a
    motion ``q_a + q_b`` in the ratio of their regional ranges ``R`` (White & Panjabi 1990); the
    residual is how far region ``a`` is off its share."""
    q, m = s.q, s.model
    out = ca.SX(0)
    for a, b, ra, rb in data.spine_pairs():
        out = out + ((q[m.dof_index(a)] * rb - q[m.dof_index(b)] * ra) / (ra + rb)) ** 2
    return out


def gaze_penalty(s: Symbols, data: ComfortData) -> ca.SX:
    """``(max(0, cos(cone) - cos(angle)) / sin(cone))^2`` [~rad^2]: the line of sight towards the target.

    The line of sight is the head's forward axis turned ``data.sight_below_deg`` down; within a cone
    of ``data.eye_cone_deg`` the eyes alone cover the target (no cost); just outside it the penalty
    is about the square of the angle beyond the cone [rad].
    """
    o, R = s.seg("head")
    L = s.model.segment("head").length
    eye = o + ca.mtimes(R, ca.DM(data.eye_point(L)))
    a = math.radians(data.sight_below_deg)
    d = math.cos(a) * R[:, 0] - math.sin(a) * R[:, 2]
    e = s.p[s.P["t_pos"]] - eye
    cos_t = ca.dot(d, e) / ca.sqrt(ca.sumsqr(e) + 1e-12)
    cone = math.radians(data.eye_cone_deg)
    return (ca.fmax(0, math.cos(cone) - cos_t) / math.sin(cone)) ** 2


