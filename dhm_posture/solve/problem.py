"""Assembly of the three optimisation stages (Selvan & Sen 2023, sec. 2.5) as CasADi NLPs.

One :class:`PostureProblem` is built per *structure* — manikin, stance kind, task end-effector and
which target axes are constrained, the list of (support site, surface form, area contact) — the
surface's kind and edge count, or with ``SolverOptions.general_supports`` a point contact's surface
in the general form that plane and cylinder share (edges padded to a class,
:class:`~dhm_posture.contact.surfaces.SupportForm`) — the force model and backend. Everything numeric (root pose, target, task force, surface
geometry, friction, lambda_max, weights) is a parameter, so a problem is re-solved for new numbers
without being rebuilt.

Decision variables (one layout for all stages; each stage optimises a subset, the rest are fixed
parameters of its NLP). Support forces and free moments are in units of body weight (and body
weight x 1 m), which keeps all variables of order one:
``x = [q (n_dof) | per support: surface params (2), force (3), CoP (2, area contacts only) |
hull weights (8, both-feet stance only) | seat params (u, v, psi) (seated stance only) | slacks]``.

Seated stance: the root is the pelvis and its pose is an expression of the seat variables,
``T_root = T_seat(u, v, psi) inv(T_pelvis_seat)``: the ``pelvis_seat`` site on the seat point,
its z axis against the seat normal, turned by psi about the normal. The stability rows are those
of the root foot with the seat plane for the floor and the seat patch for the sole.

Stability, in the multiplied-out form that needs no division by the normal force: with the root
reaction (F, M about a floor point p0), the ZMP z satisfies ``F_v (z - p0) = n x M``; a half-plane
``a . z <= b`` of the stability region becomes ``a . (n x M) <= (b - a . p0) F_v`` (valid for
F_v >= 0, which is itself a constraint). The paper's a/b friction condition (eq. 1) distributes the
horizontal and the vertical reaction between a and b in the same ratio, so both ratios equal
``|F_h| / F_v``: it is imposed as the friction cone of the root reaction. The vertical-moment
condition bounds the free moment about the ZMP by torsional friction, ``|M_v| <= mu rho F_v`` with
rho the mean radius (2/3 R) of the disc of the sole's area.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from dhm_posture.model.comfort import comfort_data
from dhm_posture.model.functions import FastEvaluator
from dhm_posture.model.human import HumanModel
from dhm_posture.solve.compiled import (BackgroundBuild, background_enabled, compiled_or_none, nlp_function,
                                        start_background_compile)
from dhm_posture.solve.layout import Layout
from dhm_posture.solve.numeric import BufferedFunction, NumericFunctions
from dhm_posture.solve.sqp import SqpOptions, SqpSolver
from dhm_posture.solve.task import SolverOptions, Stance, SupportContact, Task
from dhm_posture.solve.terms import (
    N_STAB,
    STAGE_GROUPS,
    STAGES,
    WEIGHT_NAMES,
    SeatFrame,
    Symbols,
    Term,
    comfort_term,
    effort_term,
    feet_term,
    keep_out_term,
    posture_term,
    root_patch,
    seat_root,
    stability_term,
    standing_root,
    support_form,
    support_term,
    task_term,
)

__all__ = ["STAGES", "Layout", "PostureProblem", "StageSolution", "build_layouts", "structure_key"]

#: per-stage IPOPT options on top of the common ones. Tried and not kept (issue 16 item 3; time
#: ratios on bench_solver (b) compiled, interleaved in one process: benchmarks/ab_ipopt.py):
#: MUMPS without its scalings (mumps_permuting_scaling/mumps_scaling 0) in every stage (0.96-0.97,
#: but another key posture of the two-hand insert cycle: OCRA 3.69 instead of 3.55,
#: tests/test_simulate.py), in stage 3 only (optima hold, 0.98 = an A/A pair's noise); either
#: scaling alone or other values (1.04-1.24); mumps_pivot_order 0/5/6 (1.06-1.07; 2-4 = the
#: default's); mumps_mem_percent 5-200, mumps_pivtol, max_refinement_steps, linear_system_scaling
#: slack-based, OpenBLAS threads 1 (casadi's, numpy's, scipy's): 0.99-1.01; nlp_scaling_method
#: none (1.08-1.10); neg_curv_test_tol 1e-12/1e-11 (1.4); path changes that move the shipped
#: scenarios' optima: first_hessian_perturbation 1 (0.98, (d) 9 %), perturb_inc_fact 4 (0.94-0.97,
#: (b) statuses), perturb_inc_fact_first 10 (0.92-0.98, (d) 9 %), max_soc 0 in stage 2 as well
#: ((b) statuses); bound_push/bound_frac 1e-6 (session 7: other optima in (b)-(d))
STAGE_IPOPT: dict[str, dict[str, Any]] = {
    "stability": {"tol": 1e-4, "acceptable_tol": 1e-3, "mu_strategy": "monotone", "mu_init": 1e-2},
    # no second-order corrections in stage 3 (max_soc 0): 1.1 fewer iterations per case, ~3 % less
    # time on bench_solver (b); the shipped scenarios' optima hold (not so in stage 2 as well)
    "effort": {"mu_strategy": "monotone", "mu_init": 1e-3, "max_soc": 0},
}


#: the SQP backend's stage 3 switches to the near mode below this scaled KKT residual
#: (:class:`~dhm_posture.solve.sqp.SqpSolver`'s ``near_kkt``; 26-44 iterations instead of 36-54 on
#: bench_solver (b)'s first 8 cases)
SQP_EFFORT_NEAR_KKT = 1e-3
#: the SQP backend's stage 1 ends "acceptably" when its objective changed by less than this over 5
#: iterations (the stage only has to meet the targets; with 1e-9 it crawled on through its
#: regularisation for ~100 iterations on bench_solver (b); 1e-6 changed one optimum of 20)
SQP_IK_ACCEPTABLE_CHANGE = 1e-7


def structure_key(model: HumanModel, stance: Stance, task: Task | None, supports: tuple[SupportContact, ...],
                  options: SolverOptions) -> tuple[Any, ...]:
    """Everything that fixes the shape of the NLPs (numbers excluded).

    The manikin is not part of the key: problems are cached per manikin (one
    :class:`~dhm_posture.solve.pipeline.PosturePredictor` each), ``model`` is accepted for the
    callers' convenience only.
    """
    t = None if task is None else (task.end_effector, task.target.z_axis is not None, task.target.x_axis is not None)
    general = options.general_supports
    s = tuple((c.site, support_form(c, general=general).key, bool(c.area_contact)) for c in supports)
    seat = stance.seat.structure_key() if stance.seat is not None else None
    return (stance.kind, seat, stance.both_feet, stance.root_foot, t, s, options.force_model,
            options.backend, options.max_iter, options.verbose, options.jit, options.keep_out_slots)


def build_layouts(model: HumanModel, stance: Stance, task: Task | None, supports: tuple[SupportContact, ...],
                  options: SolverOptions) -> tuple[Layout, Layout]:
    """The decision-variable and parameter layouts of a problem structure."""
    n = model.n_dof
    X = Layout()
    X.add("q", n)
    for i, c in enumerate(supports):
        X.add(f"p{i}", 2)
        X.add(f"f{i}", 3)
        if c.area_contact:
            X.add(f"cop{i}", 2)
            X.add(f"tn{i}", 1)   # free (torsional) moment about the surface normal [N m]
    if stance.standing_on_both_feet:
        X.add("w", 8)
        X.add("e", 4)      # stage-2 slacks (+/-) of the ZMP-in-hull equality (fixed to 0 in stage 3)
    if stance.seated:
        X.add("root", 3)   # seat parameters (u, v) [m] and facing yaw psi [rad] of the pelvis_seat site
    elif stance.auto:
        X.add("root", 3)   # the root foot's floor position (x, y) [m] and yaw [rad]
    X.add("s", N_STAB)     # stage-2 slacks of the stability inequalities (fixed to 0 in stage 3)
    P = Layout()
    for name, size in (("T_root", 16), ("floor_h", 1), ("mu_floor", 1), ("fsr", 1), ("lambda_max", 1),
                       ("q_nom", n), ("weights", len(WEIGHT_NAMES)), ("dev_w", n), ("rom_lo", n), ("rom_hi", n)):
        P.add(name, size)
    if task is not None:
        P.add("t_pos", 3)
        P.add("t_z", 9)   # z, and two unit vectors orthogonal to it
        P.add("t_x", 9)
        P.add("t_wrench", 6)
    for i, c in enumerate(supports):
        P.add(f"geom{i}", support_form(c, general=options.general_supports).n_geometry())
        P.add(f"mu{i}", 1)
    if stance.seat is not None:
        P.add("seat_geom", stance.seat.n_geometry())
        P.add("seat_ab", 6)     # in-plane unit vectors: psi = 0 and psi = 90 deg facing directions
        P.add("seat_patch", 2)  # patch length (pelvis x) and width [m]
        P.add("mu_seat", 1)
    n_seg = len(model.segment_names)
    for j in range(options.keep_out_slots):
        P.add(f"ko{j}", n_seg + 7)   # one-hot segment selector, point (3), normal (3), offset
    return X, P


@dataclass(frozen=True)
class StageSolution:
    """Raw outcome of one stage solve."""

    stage: str
    x: np.ndarray
    objective: float
    success: bool
    return_status: str
    iterations: int
    wall_time: float
    max_violation: float
    #: the solver's multipliers of the stage's constraint rows and of its free variables' bounds
    #: (CasADi's sign convention; None where the solver gives none): a warm re-solve starts from them
    lam_g: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    #: the stage's constraint rows at ``x`` (None: not kept): a warm re-solve from ``x`` reads its active set from them
    g: np.ndarray | None = None
    #: the SQP's last QP Hessian (:class:`~dhm_posture.solve.sqp_hessian.ConvexHessian`; None: another
    #: solver): a warm re-solve from ``x`` starts on it
    qp_hessian: Any = None


def _stack(terms: list[Term], stage: str) -> tuple[ca.SX, ca.SX, np.ndarray, np.ndarray]:
    """A stage's objective and constraint rows ``lb <= g <= ub`` from the terms."""
    f = sum((t.objective[stage] for t in terms if stage in t.objective), ca.SX(0))
    rows = [r for group in STAGE_GROUPS[stage] for t in terms for r in t.rows if r.group == group]
    g = ca.vertcat(*[r.expr for r in rows]) if rows else ca.SX(0, 1)
    lb = np.concatenate([np.broadcast_to(np.asarray(r.lb, float), (r.expr.numel(),)) for r in rows] or [[]])
    ub = np.concatenate([np.broadcast_to(np.asarray(r.ub, float), (r.expr.numel(),)) for r in rows] or [[]])
    return f, g, lb, ub


def _group(terms: list[Term], group: str) -> ca.SX:
    """All rows of one group, stacked."""
    exprs = [r.expr for t in terms for r in t.rows if r.group == group]
    return ca.vertcat(*exprs) if exprs else ca.SX(0, 1)


class PostureProblem:
    """The three stage NLPs of one problem structure, built once from :mod:`~dhm_posture.solve.terms`."""

    def __init__(self, model: HumanModel, stance: Stance, task: Task | None,
                 supports: tuple[SupportContact, ...], options: SolverOptions) -> None:
        self.model = model
        self.key = structure_key(model, stance, task, supports, options)
        self.has_task = task is not None
        self.task_z = task is not None and task.target.z_axis is not None
        self.task_x = task is not None and task.target.x_axis is not None
        self.task_site = task.end_effector if task is not None else None
        if task is not None:
            model.site(task.end_effector)
        #: the supports of the first build: only their structure holds for every solve of this problem
        #: (a plane and a cylinder hand share one); a solve's own are in its stage inputs
        self.supports = supports
        #: how each support's surface enters the structure (the parameter vectors follow it)
        self.forms = tuple(support_form(c, general=options.general_supports) for c in supports)
        for c in supports:
            model.site(c.site)
        self.seated = stance.seated
        self.auto = stance.auto
        self.both_feet = stance.standing_on_both_feet
        self.root = stance.root
        self.root_side = stance.root_foot
        self.other_side = stance.other_foot
        self.force_model = options.force_model
        self.backend = options.backend
        #: ``options.jit`` (the warm SQP of :mod:`~dhm_posture.solve.resolve` follows it too)
        self.jit = options.jit
        self.n_keep_out = options.keep_out_slots
        self.X, self.P = build_layouts(model, stance, task, supports, options)
        x = ca.SX.sym("x", self.X.size)
        p = ca.SX.sym("p", self.P.size)
        terms, s, outs = self._terms(stance, x, p)
        self._build_stages(terms, x, p, options)
        self._build_report(terms, s, x, p, outs)
        if self.compiled or self.background is not None:   # compiled stage solvers: the numeric functions too
            self.numeric.request(options.jit)

    # ------------------------------------------------------------------ terms
    def _terms(self, stance: Stance, x: ca.SX, p: ca.SX) -> tuple[list[Term], Symbols, dict[str, ca.SX]]:
        """Stack the terms of this structure; also the expressions the report needs."""
        m, X, P = self.model, self.X, self.P
        fn = m.functions(self.root)
        seat: SeatFrame | None = seat_root(m, stance, x, p, X, P) if self.seated else None
        if seat is not None:
            T = seat.T
        elif stance.auto:
            T = standing_root(x, p, X, P)
        else:
            T = ca.reshape(p[P["T_root"]], 4, 4)
        s = Symbols.build(m, fn, X, P, x, p, T)
        terms: list[Term] = [seat.term] if seat is not None else []
        if stance.auto:
            terms.append(feet_term(s, self.root_side, self.other_side, has_target=self.task_site is not None))
        if self.task_site is not None:
            terms.append(task_term(s, self.task_site, use_z=self.task_z, use_x=self.task_x))
        sup = [support_term(s, i, c, f, self.force_model)
               for i, (c, f) in enumerate(zip(self.supports, self.forms, strict=True))]
        terms += [st.term for st in sup]
        aux = None
        if self.both_feet:
            if not sup or self.supports[0].site != f"{self.other_side}_sole":
                raise ValueError("both-feet stance needs the other sole as the first support")
            aux = sup[0]
        W = ca.horzcat(*s.cols)
        tau, _, _, rw = fn.joint_loads(s.q, T, W)
        terms.append(keep_out_term(s, self.n_keep_out))
        patch = root_patch(s, stance, seat, self.root_side)
        stab = stability_term(s, patch, rw, seated=self.seated, aux_floor=aux,
                              sides=(self.root_side, self.other_side))
        eff = effort_term(s, tau)
        terms += [stab.term, eff.term, posture_term(s), comfort_term(s, comfort_data(), self.task_site)]
        self.support_force_exprs = [(st.force, st.cop) for st in sup]
        self.zmp_total_expr = stab.floor
        outs = {"tau": tau, "lambda_dof": eff.lam, "lambda_joint": eff.lam_joint, "lambda_overall": eff.lam_overall,
                "root_wrench": rw, "W": W, "strength": eff.strength, "stab_in": stab.rows, "T_root": T}
        return terms, s, outs

    def _build_stages(self, terms: list[Term], x: ca.SX, p: ca.SX, options: SolverOptions) -> None:
        """One NLP per stage over its free variables (the others enter as parameters); their
        solvers are built on first use (:meth:`stage_solver`), compiled ones loaded now."""
        self._g_bounds: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        #: the stage solvers built, loaded or replaced so far (:meth:`stage_solver` builds the others)
        self._solvers: dict[str, ca.Function | SqpSolver] = {}
        self._solver_lock = threading.Lock()
        self._options = options
        #: per stage: the IPOPT solver last called and its buffered evaluator (:meth:`_call_solver`)
        self._buffered: dict[str, tuple[ca.Function, BufferedFunction, list[str], list[str]]] = {}
        #: the symbolic NLP of each stage (x, p, f, g), for inspection and other solvers
        self.nlps: dict[str, dict[str, ca.SX]] = {}
        self._g_fun: dict[str, ca.Function] = {}
        self.objectives: dict[str, ca.SX] = {}
        self.free = self._free_variables()
        stacked = {stage: _stack(terms, stage) for stage in STAGES}
        # the kinematics is inlined once per Function call (sites, fk, joint loads): merge the
        # common subexpressions of all three stages in one pass before CasADi differentiates the
        # NLPs (one pass over the union costs what the largest stage's alone did: docs/speed.md)
        merged = iter(ca.cse([e for stage in STAGES for e in stacked[stage][:2]]))
        for stage in STAGES:
            f, g, lb, ub = stacked[stage]
            self.objectives[stage] = f
            self._g_bounds[stage] = (lb, ub)
            self.nlps[stage] = self._stage_nlp(stage, next(merged), next(merged), x, p)
            self._g_fun[stage] = ca.Function(f"g_{stage}", [x, p], [g])
        #: whether the stage solvers evaluate compiled C (``options.jit`` and a working compiler)
        self.compiled = False
        #: the libraries compiled in the background (``jit="auto"``), until they are loaded
        self.background: BackgroundBuild | None = None
        if options.backend == "ipopt" and options.jit is not False:
            self._start_compiled(options)

    def _start_compiled(self, options: SolverOptions) -> None:
        """The compiled stage solvers: loaded from the cache (``jit=True``: compiled now where
        missing), or compiled in the background (``jit="auto"``). Either way from the NLP functions
        ``x, p -> f, g`` alone: no symbolic ``nlpsol`` is built for them in this process."""
        nlps = {stage: nlp_function(self.nlps[stage]) for stage in STAGES}
        ipopt_opts = {stage: self._ipopt_options(stage, options) for stage in STAGES}
        if options.jit is True:
            comp = compiled_or_none(nlps, ipopt_opts)
            if comp is not None:
                self._solvers.update(comp)
                self.compiled = True
        elif background_enabled():
            self.background = start_background_compile(nlps, ipopt_opts)
            self._poll_background()

    def _poll_background(self) -> None:
        """Use the libraries compiled in the background once they are all there."""
        comp = self.background.poll() if self.background is not None else None
        if comp is not None:
            self._solvers.update(comp)
            self.compiled, self.background = True, None

    def _early_stop(self, stage: str) -> Any:
        """Stage 2 may stop (SQP backend) once its slacks are zero: the point is then feasible."""
        if stage != "stability":
            return None
        X = self.X
        idx_f = np.flatnonzero(self.free[stage])
        slacks = np.r_[np.arange(X.size)[X["s"]], np.arange(X.size)[X["e"]] if "e" in X else []]
        slack_idx = np.flatnonzero(np.isin(idx_f, slacks))

        def stop(xv: np.ndarray) -> bool:
            return bool(np.max(xv[slack_idx]) <= 1e-6)
        return stop

    def _free_variables(self) -> dict[str, np.ndarray]:
        """Variables each stage optimises (stage 1: q, support and seat parameters; stage 3: no slacks)."""
        X = self.X
        free = {stage: np.zeros(X.size, bool) for stage in STAGES}
        free["ik"][X["q"]] = True
        if "root" in X:
            free["ik"][X["root"]] = True
        for i in range(len(self.supports)):
            free["ik"][X[f"p{i}"]] = True
        free["stability"][:] = True
        free["effort"][:] = True
        free["effort"][X["s"]] = False
        if "e" in X:
            free["effort"][X["e"]] = False
        return free

    def _stage_nlp(self, stage: str, f: ca.SX, g: ca.SX, x: ca.SX, p: ca.SX) -> dict[str, ca.SX]:
        """The stage NLP in its free variables; the fixed ones are appended to the parameters."""
        idx_f, idx_x = np.flatnonzero(self.free[stage]), np.flatnonzero(~self.free[stage])
        xs = ca.SX.sym("x", idx_f.size)
        xf = ca.SX.sym("x_fixed", idx_x.size)
        x_full = ca.SX(self.X.size, 1)
        for k, i in enumerate(idx_f):
            x_full[int(i)] = xs[k]
        for k, i in enumerate(idx_x):
            x_full[int(i)] = xf[k]
        # ``f`` and ``g`` come with their common subexpressions merged; substitution keeps the sharing
        fs, gs = ca.substitute([f, g], [x], [x_full])
        return {"x": xs, "p": ca.vertcat(p, xf), "f": fs, "g": gs}

    def _build_report(self, terms: list[Term], s: Symbols, x: ca.SX, p: ca.SX, outs: dict[str, ca.SX]) -> None:
        """Numeric functions of everything a result reports, and the pipeline's small checks."""
        keep = _group(terms, "keep_out")
        outs = {**outs, "kin_eq": _group(terms, "kin_eq"), "kin_in": _group(terms, "kin_in"),
                "z1": self.objectives["ik"], "z2": self.objectives["stability"], "z3": self.objectives["effort"],
                "T_sites": s.Tsites, "T_segments": s.Tsegs, "com": s.fn.com(s.q, s.T),
                "floor_force": self.zmp_total_expr[0], "floor_moment": self.zmp_total_expr[1],
                "floor_point": self.zmp_total_expr[2], "stab_eq": _group(terms, "stab_eq"), "keep_out": keep}
        for i, (fw, cw) in enumerate(self.support_force_exprs):
            outs[f"srf{i}"] = fw
            outs[f"cop{i}"] = cw
        self.report_names = list(outs)
        # dense outputs: evaluated into NumPy buffers (BufferedFunction), as np.asarray of a DM gives them
        self.report = ca.Function("report", [x, p], [ca.densify(v) for v in outs.values()], ["x", "p"],
                                  self.report_names)
        # small functions for the pipeline's checks between stages (cheaper than the full report)
        self.lambda_overall = ca.Function("lambda_overall", [x, p], [outs["lambda_overall"]])
        self.stability_rows = ca.Function("stability_rows", [x, p], [ca.densify(outs["stab_in"]), ca.densify(keep)])
        res_terms = [r for t in terms for r in t.residuals]
        res = ca.vertcat(*res_terms) if res_terms else ca.SX(0, 1)
        self.ik_index = ik_idx = np.flatnonzero(self.free["ik"])
        xr = ca.vertcat(*[x[int(i)] for i in ik_idx])
        self.ik_residual = ca.Function("ik_residual", [x, p], [ca.densify(res), ca.densify(ca.jacobian(res, xr)),
                                                               ca.densify(ca.vertcat(_group(terms, "region"), keep))])
        self.site_frames = ca.Function("site_frames", [x, p], [s.Tsites])
        frames = ca.Function("site_frames_dense", [x, p], [ca.densify(s.Tsites)])
        #: the numeric functions through NumPy buffers (compiled with ``options.jit``: ``NumericFunctions.request``)
        self.numeric = NumericFunctions({f.name(): f for f in (self.report, self.lambda_overall, self.stability_rows,
                                                                frames, self.ik_residual)})
        self.n_x = self.X.size
        self.n_p = self.P.size

    # ------------------------------------------------------------------ solver construction
    @staticmethod
    def _ipopt_options(stage: str, options: SolverOptions) -> dict[str, Any]:
        opts: dict[str, Any] = {
            "ipopt": {"print_level": 5 if options.verbose else 0, "max_iter": options.max_iter,
                      "tol": 1e-6, "acceptable_tol": 1e-5, "acceptable_iter": 5,
                      "mu_strategy": "adaptive", "sb": "yes",
                      # no residual check / iterative refinement of the KKT solves (MUMPS's are
                      # accurate here): ~7 % less time on bench_solver (b), optima within 1e-14
                      "fast_step_computation": "yes"},
            # nothing uses the multipliers of the parameters (CasADi's extra evaluation after the solve)
            "print_time": False, "error_on_fail": False, "calc_lam_p": False,
        }
        # stages 2 and 3 start next to their solution (warm starts): a monotone barrier from a
        # small mu saves the adaptive strategy's extra linear solves per iteration, and stage 2
        # only has to reach zero slack, not a tight optimum (benchmarks/RESULTS.md, run 7)
        opts["ipopt"].update(STAGE_IPOPT.get(stage, {}))
        return opts

    def _make_solver(self, stage: str, nlp: dict[str, ca.SX], options: SolverOptions,
                     early_stop: Any = None) -> ca.Function | SqpSolver:
        if options.backend == "ipopt":
            return ca.nlpsol(f"{stage}_ipopt", "ipopt", nlp, self._ipopt_options(stage, options))
        # stages 2 and 3 start from a point that meets the targets: take shorter first steps there.
        # Stage 2 (zero slacks: a feasibility problem, its objective linear in the slacks) needs the
        # Hessian shifted on its active rows ("near" mode): with the eigenvalues clipped alone it ran
        # into the iteration limit on 4 of 8 cases of bench_solver (b) (benchmarks/RESULTS.md, issue 22).
        # Stage 3 switches to it near its solution (from the start it took 200-380 iterations on 3 of them)
        return SqpSolver(nlp, SqpOptions(
            max_iter=options.max_iter, verbose=options.verbose, step_bound=0.5 if stage == "ik" else 0.2,
            near=stage == "stability", near_kkt=SQP_EFFORT_NEAR_KKT if stage == "effort" else None,
            acceptable_change=SQP_IK_ACCEPTABLE_CHANGE if stage == "ik" else 1e-9), early_stop=early_stop)

    def stage_solver(self, stage: str) -> Any:
        """The solver of ``stage`` now (an IPOPT ``nlpsol``, compiled or not, an SQP solver, or a
        replacement), built on the first call (an uncompiled ``nlpsol`` derives its NLP's
        gradients, Jacobian and Hessian then: 0.05-1.5 s; the solves call this too)."""
        if self.background is not None:
            self._poll_background()
        solver = self._solvers.get(stage)
        if solver is None:
            with self._solver_lock:   # the viewer solves in threads: one build per stage
                solver = self._solvers.get(stage)
                if solver is None:
                    solver = self._make_solver(stage, self.nlps[stage], self._options, self._early_stop(stage))
                    self._solvers[stage] = solver
        return solver

    def build_solvers(self, stages: tuple[str, ...] = STAGES) -> None:
        """Build the solvers of ``stages`` now rather than on their first solve (a structure
        shared by forked worker processes is built once, before the fork)."""
        for stage in stages:
            self.stage_solver(stage)

    def replace_solver(self, stage: str, solver: Any) -> None:
        """Solve ``stage`` with another solver: a callable taking and returning IPOPT's
        ``nlpsol`` arguments (``x0, p, lbx, ubx, lbg, ubg`` -> ``x, f, g``) with a ``stats()``
        method, built on ``self.nlps[stage]`` (benchmark peers, experiments)."""
        if stage not in STAGES:
            raise ValueError(f"stage must be one of {STAGES}, got {stage!r}")
        self._solvers[stage] = solver
        self.compiled, self.background = False, None

    # ------------------------------------------------------------------ solving
    def solve_stage(self, stage: str, x0: np.ndarray, p: np.ndarray, lbx: np.ndarray,
                    ubx: np.ndarray) -> StageSolution:
        """Solve one stage from ``x0``; never raises for a solver failure."""
        solver = self.stage_solver(stage)
        self.numeric.poll()
        lbg, ubg = self._g_bounds[stage]
        x0c = np.clip(x0, lbx, ubx)
        fr = self.free[stage]
        t = time.perf_counter()
        try:
            sol, stats = self._call_solver(stage, solver, x0=x0c[fr], p=np.concatenate([p, x0c[~fr]]), lbx=lbx[fr],
                                           ubx=ubx[fr], lbg=lbg, ubg=ubg)
            xs = x0c.copy()
            xs[fr] = np.asarray(sol["x"]).ravel()
            g_sol = sol.get("g")   # IPOPT returns g at its solution (saves an evaluation)
            lam_g, lam_x = (None if sol.get(k) is None else np.asarray(sol[k]).ravel() for k in ("lam_g", "lam_x"))
            f = float(np.asarray(sol["f"]).ravel()[0])
            status = str(stats.get("return_status", "unknown"))
            success = bool(stats.get("success", False))
            iters = int(stats.get("iter_count", -1))
        except RuntimeError as exc:  # evaluation errors inside CasADi become a failed stage
            xs, f, status, success, iters = x0c, math.inf, f"error: {exc}".splitlines()[0], False, -1
            g_sol = lam_g = lam_x = None
        wall = time.perf_counter() - t
        if not np.all(np.isfinite(xs)):
            xs, success, status = x0c, False, status + " (non-finite iterate)"
            g_sol = None
        g = np.asarray(g_sol if g_sol is not None else self._g_fun[stage](xs, p)).ravel()
        viol = float(np.max(np.concatenate([[0.0], lbg - g, g - ubg]))) if g.size else 0.0
        return StageSolution(stage, xs, f, success, status, iters, wall, viol, lam_g, lam_x, g)

    def _call_solver(self, stage: str, solver: Any, **args: np.ndarray) -> tuple[dict[str, Any], dict[str, Any]]:
        """The solution and statistics of one solve: an IPOPT ``nlpsol`` evaluated through NumPy
        buffers (CasADi's conversions of its arguments and results cost ~0.5 ms per call), any
        other solver (SQP, a replacement) by its own call."""
        if not isinstance(solver, ca.Function):
            return solver(**args), solver.stats()
        cached = self._buffered.get(stage)
        if cached is None or cached[0] is not solver:   # a new solver: compiled, or replaced
            cached = self._buffered[stage] = (solver, BufferedFunction(solver), solver.name_in(), solver.name_out())
        _, buffered, names_in, names_out = cached
        args = {**args, "lam_x0": np.zeros(args["x0"].size), "lam_g0": np.zeros(args["lbg"].size)}
        outs, stats = buffered.call_with_stats(*(args[name] for name in names_in))
        return dict(zip(names_out, outs, strict=True)), stats

    def nlp_constraints(self, stage: str, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``stage``'s constraint rows at the full decision vector ``x`` and parameters ``p``."""
        return np.asarray(self._g_fun[stage](x, p)).ravel()

    def g_bounds(self, stage: str) -> tuple[np.ndarray, np.ndarray]:
        """The lower and upper bounds of ``stage``'s constraint rows (``self.nlps[stage]["g"]``)."""
        return self._g_bounds[stage]

    def evaluate(self, x: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
        """All reported quantities at ``x`` (numeric)."""
        vals = self.numeric["report"](x, p)
        return dict(zip(self.report_names, vals, strict=True))

    def lambda_overall_at(self, x: np.ndarray, p: np.ndarray) -> float:
        """The overall strength ratio at the full decision vector ``x`` (:attr:`lambda_overall`)."""
        return float(self.numeric["lambda_overall"](x, p)[0][0, 0])

    @property
    def ik_residual_fast(self) -> FastEvaluator:
        """:attr:`ik_residual` through reused NumPy buffers (compiled with ``options.jit``): copy what is kept."""
        return self.numeric.ik_residual

    def site_frames_at(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The world poses of the sites at ``x`` (:attr:`site_frames`, through NumPy buffers)."""
        return self.numeric["site_frames_dense"](x, p)[0]

    def stability_rows_at(self, x: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The stability rows and the keep-out rows at ``x`` (:attr:`stability_rows`), as columns."""
        stab, keep = self.numeric["stability_rows"](x, p)
        return stab, keep
