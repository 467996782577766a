"""Warm re-solves: stage 3 again from a previous solution, its multipliers and its active set.

A target moved by a centimetre, a new task force or a new keep-out leaves the previous optimum
next to the new one, with the same contacts and nearly the same active constraints. The SQP
backend (:class:`~dhm_posture.solve.sqp.SqpSolver`) started there with the previous multipliers
takes its first QP steps on the previous active set without the QP solver and converges in a few
iterations (benchmarks/RESULTS.md, bench_resolve), where IPOPT, an interior-point method, has to
leave the boundary and come back. :meth:`dhm_posture.solve.PosturePredictor.resolve` is the
entry point; this module holds what it keeps of a solution and the warm stage solve, and the
warm start of a result the predictor has not solved (from JSON, from a worker process:
:class:`ResolveSpec`, :func:`start_of_result`): its joint angles and contact forces, the other
variables fitted with the joint angles held, the multipliers by a least-squares KKT fit
(:func:`kkt_multipliers`).
"""

from __future__ import annotations

import warnings
import weakref
from dataclasses import dataclass, replace

import numpy as np

from dhm_posture.errors import PostureError
from dhm_posture.model.human import HumanModel
from dhm_posture.solve.compiled import (CompileError, FunctionBuild, background_enabled, compile_functions,
                                        start_background_functions)
from dhm_posture.solve.inputs import all_supports, initial_point, stage_params, variable_bounds
from dhm_posture.solve.problem import PostureProblem, StageSolution
from dhm_posture.solve.result import PostureResult
from dhm_posture.solve.sqp import SqpOptions, SqpSolver
from dhm_posture.solve.sqp_hessian import ConvexHessian
from dhm_posture.solve.task import KeepOut, SolverOptions, Stance, SupportContact, Target, Task

__all__ = ["ACTIVE_GAP", "FIT_Q_BOX", "WARM_COMPILED", "WARM_LIBRARY", "WARM_MAX_ITER", "ResolveSpec", "WarmStart",
           "active_multipliers", "check_fits", "fitted_start", "kkt_multipliers", "result_point", "start_of_result",
           "task_of_result", "warm_effort", "warm_solver"]

#: iteration limit of a warm re-solve (a 1 cm move takes 3-5; more means the start was not near)
WARM_MAX_ITER = 40
#: the warm SQP's box bound on each step component (as the cold SQP's stages 2 and 3)
WARM_STEP_BOUND = 0.2

#: a row or bound closer than this to its bound counts as active in a warm start's multipliers
#: (IPOPT ends ~1e-6..1e-5 inside its active bounds: with 1e-6 the first warm QP missed some and
#: the re-solve took 4 SQP iterations instead of 3 on bench_resolve (b); 1e-4 gave the same as 1e-5)
ACTIVE_GAP = 1e-5

#: the fit holds the joint angles within this of the result's [rad]
FIT_Q_BOX = 1e-8

_SOLVERS: weakref.WeakKeyDictionary[PostureProblem, SqpSolver] = weakref.WeakKeyDictionary()
#: the warm SQP libraries being compiled in the background (``jit="auto"``), until they are loaded
_BUILDS: weakref.WeakKeyDictionary[PostureProblem, FunctionBuild] = weakref.WeakKeyDictionary()
#: name of the warm SQP's compiled libraries in the cache (:mod:`~dhm_posture.solve.compiled`)
WARM_LIBRARY = "warm_effort"
#: the warm SQP's functions evaluated compiled (``jit``). Not ``derivs`` (with the dense Hessian of the
#: Lagrangian): its 3.4 MB of straight-line C ran no faster than CasADi's virtual machine inside the
#: re-solves of bench_resolve (0.96-1.15 against 0.92-0.96 ms per call, the code fetched from a cold
#: cache each time; 0.13 ms in a hot loop), and it is 85 % of the compile time (~60 s of ~70 s;
#: benchmarks/RESULTS.md)
WARM_COMPILED = ("fg", "first")
#: the exact QP Hessian the warm SQP evaluated at a start without one (solved by IPOPT), for the next re-solves from it
_FIRST_HESSIANS: weakref.WeakKeyDictionary[WarmStart, ConvexHessian] = weakref.WeakKeyDictionary()


@dataclass(frozen=True, eq=False)
class WarmStart:
    """What a re-solve needs of a solved posture: its problem, inputs and stage-3 solution.

    Attributes:
        problem: the built problem (its structure: stance kind, task axes, contact set).
        stance: the stance solved.
        task: the task solved.
        supports: the auxiliary supports given (as passed to ``predict``).
        options: the solver options.
        keep_out: the keep-out half-spaces.
        x: the full decision vector of the solution.
        p: the parameter vector it was solved for.
        lam_g: the multipliers of stage 3's constraint rows (None: unknown, start from 0).
        lam_x: the multipliers of stage 3's variable bounds (free variables only).
        inputs: all supports (the stance's floor soles first) and the variable bounds ``(lbx, ubx)``
            of the solve, which a re-solve keeps (None: computed again).
        g: stage 3's constraint rows at ``x`` for ``p`` (None: evaluated when needed).
        qp_hessian: the warm SQP's first QP Hessian: the last one of the SQP solve that found ``x``
            (None: another solver's; the first re-solve from it evaluates the exact one at ``x``, which
            the later ones from the same start reuse, :data:`_FIRST_HESSIANS`). A quasi-Newton start:
            the solution is that of the exact first-order conditions whichever Hessian the QPs use.

    Compared by identity (``eq=False``: the arrays have no ``==``), so a start can key a weak dict.
    """

    problem: PostureProblem
    stance: Stance
    task: Task | None
    supports: tuple[SupportContact, ...]
    options: SolverOptions
    keep_out: tuple[KeepOut, ...]
    x: np.ndarray
    p: np.ndarray
    lam_g: np.ndarray | None
    lam_x: np.ndarray | None
    inputs: tuple[tuple[SupportContact, ...], np.ndarray, np.ndarray] | None = None
    g: np.ndarray | None = None
    qp_hessian: ConvexHessian | None = None


@dataclass(frozen=True, kw_only=True)
class ResolveSpec:
    """What a result was solved with, for re-solving a result the predictor has not solved itself.

    Attributes:
        stance: the stance (None: the default ``Stance()``).
        supports: the auxiliary supports (as passed to ``predict``).
        options: the solver options (None: the defaults).
        keep_out: the keep-out half-spaces.
    """

    stance: Stance | None = None
    supports: tuple[SupportContact, ...] = ()
    options: SolverOptions | None = None
    keep_out: tuple[KeepOut, ...] = ()


def task_of_result(result: PostureResult) -> Task | None:
    """The task ``result`` was solved for, from its ``task`` record (None: no task, just standing)."""
    t = result.task
    if not t:
        return None
    target = Target(t["target_position"], z_axis=t.get("target_z_axis"), x_axis=t.get("target_x_axis"))
    return Task(t["end_effector"], target, force=t.get("force", (0.0, 0.0, 0.0)), moment=t.get("moment", (0.0, 0.0, 0.0)))


def warm_solver(prob: PostureProblem) -> SqpSolver:
    """The (cached) SQP solver of ``prob``'s stage 3, whatever the problem's own backend; its
    functions are compiled C as ``prob``'s ``options.jit`` says (:func:`_compile_warm`)."""
    solver = _SOLVERS.get(prob)
    if solver is None:
        solver = SqpSolver(prob.nlps["effort"], SqpOptions(max_iter=WARM_MAX_ITER, step_bound=WARM_STEP_BOUND, near=True,
                                                           reuse_hessian=True))
        _SOLVERS[prob] = solver
        _compile_warm(prob, solver)
    build = _BUILDS.get(prob)
    if build is not None and build.ready():
        del _BUILDS[prob]
        try:
            solver.use_compiled(build.poll())
        except RuntimeError as exc:   # the library does not load: stay uncompiled
            warnings.warn(f"warm SQP: compiled functions not loaded ({exc})", RuntimeWarning, stacklevel=2)
    return solver


def _compile_warm(prob: PostureProblem, solver: SqpSolver) -> None:
    """``options.jit`` for the warm SQP's functions, as for the IPOPT stages
    (:mod:`~dhm_posture.solve.compiled`): ``True`` compiles them now (or loads them from the cache),
    ``"auto"`` in a background process, the solver evaluating them uncompiled until the library
    exists; ``False``: never."""
    fs = solver.function_set(WARM_LIBRARY, WARM_COMPILED)
    if prob.jit is True:
        try:
            solver.use_compiled(compile_functions(fs, solver.uncompiled_functions()))
        except (CompileError, OSError, RuntimeError) as exc:
            warnings.warn(f"options.jit: compiled warm SQP unavailable ({exc}); using CasADi's evaluator",
                          RuntimeWarning, stacklevel=3)
    elif prob.jit == "auto" and background_enabled():
        build = start_background_functions(fs)
        if build is not None:
            _BUILDS[prob] = build


def warm_effort(start: WarmStart, p: np.ndarray, lbx: np.ndarray, ubx: np.ndarray) -> StageSolution:
    """Stage 3 of ``start.problem`` for the parameters ``p`` by the warm SQP from ``start``.

    Args:
        start: the previous solution and its multipliers.
        p: the new parameter vector (:func:`~dhm_posture.solve.inputs.stage_params`).
        lbx, ubx: the bounds of the full decision vector.

    Returns:
        The stage solution (never raises for a solver failure: ``success`` is then False).
    """
    prob = start.problem
    fr = prob.free["effort"]
    x0 = np.clip(start.x, lbx, ubx)
    lbg, ubg = prob.g_bounds("effort")
    lam_g0, lam_x0 = active_multipliers(start, lbx, ubx)
    solver = warm_solver(prob)
    try:
        sol = solver(x0=x0[fr], p=np.concatenate([p, x0[~fr]]), lbx=lbx[fr], ubx=ubx[fr], lbg=lbg, ubg=ubg,
                     lam_g0=lam_g0, lam_x0=lam_x0, hessian0=start.qp_hessian or _FIRST_HESSIANS.get(start))
    except RuntimeError as exc:   # an evaluation error inside CasADi: a failed stage
        return StageSolution("effort", x0, float("inf"), False, f"error: {exc}".splitlines()[0], -1, 0.0, float("inf"))
    st = solver.stats()
    if start.qp_hessian is None and start not in _FIRST_HESSIANS:
        _FIRST_HESSIANS[start] = solver.first_hessian
    x = x0.copy()
    x[fr] = np.asarray(sol["x"]).ravel()
    g = sol["g"] if sol.get("g") is not None else np.asarray(prob.nlp_constraints("effort", x, p)).ravel()
    viol = float(np.max(np.concatenate([[0.0], lbg - g, g - ubg]))) if g.size else 0.0
    ok = bool(st["success"]) and bool(np.all(np.isfinite(x)))
    return StageSolution("effort", x, float(sol["f"]), ok, str(st["return_status"]), int(st["iter_count"]),
                         float(st["t_wall_total"]), viol, np.asarray(sol["lam_g"]).ravel(),
                         np.asarray(sol["lam_x"]).ravel(), g, solver.last_hessian)


def active_multipliers(start: WarmStart, lbx: np.ndarray, ubx: np.ndarray
                       ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``start``'s multipliers with those of the rows and bounds not at a bound set to zero.

    An interior-point solution (IPOPT) has small multipliers on every inequality; the warm SQP
    reads its first active set from the nonzero ones (:class:`~dhm_posture.solve.sqp_kkt.ActiveSet`),
    so only the rows within :data:`ACTIVE_GAP` of a bound keep theirs.
    """
    prob = start.problem
    fr = prob.free["effort"]
    if start.lam_g is None:
        return None, None
    lbg, ubg = prob.g_bounds("effort")
    g = start.g if start.g is not None else prob.nlp_constraints("effort", start.x, start.p)
    lam = np.where((g <= lbg + ACTIVE_GAP) | (g >= ubg - ACTIVE_GAP), start.lam_g, 0.0)
    if start.lam_x is None or start.lam_x.size != int(fr.sum()):
        return lam, None
    xf, lo, hi = start.x[fr], lbx[fr], ubx[fr]
    return lam, np.where((xf <= lo + ACTIVE_GAP) | (xf >= hi - ACTIVE_GAP), start.lam_x, 0.0)


def result_point(model: HumanModel, start: WarmStart, result: PostureResult) -> np.ndarray:
    """The full decision vector of ``result`` as far as it tells: its joint angles, contact
    points and forces and free moments; the rest (centres of pressure, hull weights) as a cold start's.

    Args:
        model: the manikin.
        start: the warm start being built (its problem and stance).
        result: a feasible result of that problem (e.g. from JSON, or from a worker process).
    """
    prob = start.problem
    q = np.array([result.joint_angles[n] for n in model.dof_names])
    # the start's own supports: a problem is shared by contact sets of one structure (plane and cylinder)
    supports = start.inputs[0] if start.inputs is not None else all_supports(model, start.stance, start.supports)
    x = initial_point(model, prob, start.stance, supports, q)
    bw = model.total_mass * 9.81
    for i, (c, cr) in enumerate(zip(supports, result.contacts, strict=True)):
        params = np.asarray(cr.surface_params, float)
        x[prob.X[f"p{i}"]] = params
        if prob.force_model != "polar":   # cartesian forces in the surface frame, per body weight
            _, Rt = c.surface.frame(params)
            x[prob.X[f"f{i}"]] = Rt.T @ np.asarray(cr.force, float) / bw
        if f"tn{i}" in prob.X:
            x[prob.X[f"tn{i}"]] = cr.free_moment / bw
    return x


def fitted_start(start: WarmStart, lbx: np.ndarray, ubx: np.ndarray) -> WarmStart:
    """``start`` (its joint angles those of a result, no multipliers) with the other variables and
    the multipliers of stage 3 estimated: the other variables by stage 3 solved by the problem's own
    solver with the joint angles held (within :data:`FIT_Q_BOX`: at the optimum ``q*`` that problem
    has the same solution in the other variables), the multipliers by :func:`kkt_multipliers` with
    the joint angles free. So the warm SQP of :func:`warm_effort` starts as from the result's own
    solve. The start is returned unchanged if the fit fails.
    """
    prob = start.problem
    fr = prob.free["effort"]
    qmask = np.zeros(prob.n_x, bool)
    qmask[prob.X["q"]] = True
    lo, hi = lbx.copy(), ubx.copy()
    x0 = np.clip(start.x, lbx, ubx)
    lo[qmask], hi[qmask] = x0[qmask] - FIT_Q_BOX, x0[qmask] + FIT_Q_BOX
    st = prob.solve_stage("effort", x0, start.p, lo, hi)
    if not st.success or st.lam_g is None or st.lam_x is None:
        return start
    lam_g, lam_x = kkt_multipliers(prob, st.x, start.p, lbx, ubx)
    return replace(start, x=st.x, lam_g=lam_g, lam_x=lam_x)


def kkt_multipliers(prob: PostureProblem, x: np.ndarray, p: np.ndarray, lbx: np.ndarray,
                    ubx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stage 3's multipliers at a (near) optimum ``x``: the least-squares fit of the stationarity
    ``grad f + J_A' lam_A + lam_B = 0`` on the rows ``A`` and bounds ``B`` within :data:`ACTIVE_GAP`
    of a bound, the multipliers of the wrong sign then set to zero (CasADi's convention: > 0 at
    an upper bound, < 0 at a lower one). Returns ``(lam_g, lam_x)`` (``lam_x`` over the free variables).
    """
    fr = prob.free["effort"]
    lbg, ubg = prob.g_bounds("effort")
    xf, lo, hi = x[fr], lbx[fr], ubx[fr]
    _, gf, g, J = warm_solver(prob).first_derivatives(xf, np.concatenate([p, x[~fr]]))
    at_lo, at_hi = g <= lbg + ACTIVE_GAP, g >= ubg - ACTIVE_GAP
    b_lo, b_hi = xf <= lo + ACTIVE_GAP, xf >= hi - ACTIVE_GAP
    rows, bnds = np.flatnonzero(at_lo | at_hi), np.flatnonzero(b_lo | b_hi)
    A = np.hstack([J[rows].T, np.eye(xf.size)[:, bnds]])
    sol = np.linalg.lstsq(A, -gf, rcond=None)[0]
    lam_g, lam_x = np.zeros(g.size), np.zeros(xf.size)
    lam_g[rows], lam_x[bnds] = sol[:rows.size], sol[rows.size:]
    eq = lbg == ubg
    lam_g[~eq & ((at_lo & ~at_hi & (lam_g > 0)) | (at_hi & ~at_lo & (lam_g < 0)))] = 0.0
    lam_x[(b_lo & ~b_hi & (lam_x > 0)) | (b_hi & ~b_lo & (lam_x < 0))] = 0.0
    return lam_g, lam_x


def check_fits(result: PostureResult, stance: Stance, supports: tuple[SupportContact, ...]) -> None:
    """Raise :class:`~dhm_posture.errors.PostureError` unless ``result``'s root and contacts are
    those of ``stance`` and ``supports`` (all supports, the stance's floor soles first)."""
    sites = [c.site for c in result.contacts]
    if result.root != stance.root or sites != [c.site for c in supports]:
        raise PostureError(f"previous_result: root {result.root!r} and contacts {sites} are not those of the "
                           f"stance (root {stance.root!r}) and supports ({[c.site for c in supports]}) given; pass "
                           "the stance and supports it was solved with")


def start_of_result(model: HumanModel, prob: PostureProblem, result: PostureResult, spec: ResolveSpec,
                    supports: tuple[SupportContact, ...]) -> WarmStart:
    """The warm start of ``result`` in ``prob`` (built for ``spec``; ``supports``: all of them):
    :func:`result_point`, then :func:`fitted_start`."""
    stance, options = spec.stance or Stance(), spec.options or SolverOptions()
    task = task_of_result(result)
    p = stage_params(model, prob, stance, task, supports, options, keep_out=spec.keep_out)
    lbx, ubx = variable_bounds(model, prob, supports, stance)
    start = WarmStart(prob, stance, task, tuple(spec.supports), options, tuple(spec.keep_out),
                      np.zeros(prob.n_x), p, None, None)
    return fitted_start(replace(start, x=result_point(model, start, result)), lbx, ubx)
