"""The three-stage pipeline: IK -> stability -> effort, warm-starting each stage from the last.

``predict_posture`` is the entry point. Problems are cached per structure on a
:class:`PosturePredictor` (one per manikin is kept in the weakly keyed :data:`PREDICTORS`), so
solving the same kind of task again with other numbers does not rebuild anything. The stage
inputs are built in :mod:`~dhm_posture.solve.inputs`, the reason of a failure in
:mod:`~dhm_posture.solve.diagnosis`, the figures of a result in :mod:`~dhm_posture.solve.evaluation`.
"""

from __future__ import annotations

import math
import time
import weakref
from collections import OrderedDict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from dhm_posture.errors import PostureError
from dhm_posture.model.human import HumanModel
import dhm_posture.solve.diagnosis as diagnosis
import dhm_posture.solve.inputs as inputs
from dhm_posture.solve.diagnosis import CONSTRAINT_TOL, KEEP_OUT_TOL, NEARLY_FEASIBLE_TOL, STABILITY_TOL, Verdict
from dhm_posture.solve.evaluation import balance, contact_results, equilibrium, task_errors
from dhm_posture.solve.ik import kinematic_errors, levenberg_marquardt_ik
from dhm_posture.solve.inputs import (
    StageInputs,
    all_supports,
    initial_point,
    root_pose,
    seat_root_pose,
    seated_nominal_q,
    stage_inputs,
    stage_params,
    variable_bounds,
)
from dhm_posture.solve.problem import PostureProblem, StageSolution, structure_key
from dhm_posture.solve.registry import ModelRegistry
from dhm_posture.solve.result import PostureResult, StageResult, dofs_at_limit
from dhm_posture.solve.resolve import (
    ResolveSpec,
    WarmStart,
    check_fits,
    start_of_result,
    task_of_result,
    warm_effort,
)
from dhm_posture.solve.task import KeepOut, SolverOptions, Stance, SupportContact, Task, TaskDefinitionError

__all__ = ["CONTINUATION_STEPS", "CONTINUED", "FRICTION_SCALES", "PREDICTORS", "WARM_STARTS_KEPT", "PosturePredictor",
           "predict_posture", "predictor_for", "root_pose", "seat_root_pose", "seated_nominal_q"]


#: reason codes of a failure from the default starts after which the task is continued from nearer targets
CONTINUED = ("rom", "unstable", "friction", "over-strength", "solver")
#: the targets of the continuation: fractions of the way from the end-effector of the first default
#: starting posture to the target
CONTINUATION_STEPS = (0.8, 0.9, 0.95, 0.98, 1.0)
#: how many feasible results' warm starts a predictor keeps for :meth:`PosturePredictor.resolve`
WARM_STARTS_KEPT = 256
#: friction coefficients' factors of the stage-3 re-solves of a posture outside its contact wrench cones
FRICTION_SCALES = (0.95, 0.85)


@dataclass
class _Solve:
    """One call of :meth:`PosturePredictor.predict`: what every stage and the result need."""

    prob: PostureProblem
    stance: Stance
    task: Task | None
    options: SolverOptions
    inputs: StageInputs
    keep_out: tuple[KeepOut, ...]
    t_start: float
    #: the auxiliary supports as given (``inputs.supports`` adds the stance's own)
    given: tuple[SupportContact, ...] = ()
    diagnose: bool = True   #: whether :meth:`PosturePredictor._reach_failure` diagnoses a failed stage 1
    stages: list[StageResult] = field(default_factory=list)

    @property
    def supports(self) -> tuple[SupportContact, ...]:
        return self.inputs.supports

    def record(self, s: StageSolution, start: int, ok: bool, ev: dict | None = None) -> None:
        lam = float(ev["lambda_overall"][0, 0]) if ev else self.prob.lambda_overall_at(s.x, self.inputs.p)
        self.stages.append(StageResult(s.stage, start, ok, s.return_status, s.iterations, s.wall_time,
                                       s.objective, s.max_violation, lam))


class PosturePredictor:
    """Solves posture tasks for one manikin, caching the built problems by structure.

    Args:
        model: the manikin.
        hold_model: keep a strong reference to ``model`` (default). The shared predictors of
            :data:`PREDICTORS` hold theirs weakly, so that the registry does not keep it alive.
    """

    def __init__(self, model: HumanModel, *, hold_model: bool = True) -> None:
        self._model: HumanModel | None = model if hold_model else None
        self._model_ref = weakref.ref(model)
        self._problems: dict[tuple, PostureProblem] = {}
        self._last_x: dict[tuple, np.ndarray] = {}
        #: the warm starts of the latest feasible results, by their values (:func:`_warm_key`: a key
        #: that ``dataclasses.replace``, ``with_verdict`` and a JSON round trip keep)
        self._warm: OrderedDict[tuple[float, ...], WarmStart] = OrderedDict()

    @property
    def model(self) -> HumanModel:
        """The manikin."""
        m = self._model if self._model is not None else self._model_ref()
        if m is None:
            raise PostureError("the manikin of this predictor no longer exists")
        return m

    @property
    def problems(self) -> tuple[PostureProblem, ...]:
        """The problems built so far, one per structure, in the order built."""
        return tuple(self._problems.values())

    def problem(self, stance: Stance, task: Task | None, supports: tuple[SupportContact, ...],
                options: SolverOptions) -> PostureProblem:
        """The (cached) problem of this structure; ``supports`` as from :func:`~dhm_posture.solve.inputs.all_supports`."""
        m = self.model
        key = structure_key(m, stance, task, supports, options)
        if key not in self._problems:
            # a predictor without a strong reference to its manikin lets its problems hold a proxy
            ref = m if self._model is not None else weakref.proxy(m)
            self._problems[key] = PostureProblem(ref, stance, task, supports, options)
        return self._problems[key]

    # ------------------------------------------------------------------ solve
    def _check_inputs(self, task: Task | None, supports: Sequence[SupportContact],
                      keep_out: Sequence[KeepOut]) -> None:
        m = self.model
        if task is not None and not isinstance(task, Task):
            raise TaskDefinitionError(f"task must be a Task or None, got {type(task).__name__}")
        if task is not None:
            m.site(task.end_effector)
        for c in supports:
            if not isinstance(c, SupportContact):
                raise TaskDefinitionError(f"supports must be SupportContact objects, got {type(c).__name__}")
            m.site(c.site)
        for ko in keep_out:
            if not isinstance(ko, KeepOut):
                raise TaskDefinitionError(f"keep_out must hold KeepOut objects, got {type(ko).__name__}")
            m.segment(ko.segment)

    def predict(self, task: Task | None = None, *, stance: Stance | None = None,
                supports: Sequence[SupportContact] = (), options: SolverOptions | None = None,
                initial: np.ndarray | None = None, keep_out: Sequence[KeepOut] = (),
                continuation: bool = True, diagnose: bool = True) -> PostureResult:
        """Predict a posture; see :func:`predict_posture`.

        ``continuation=False`` skips the continuation from nearer targets after a failure from the
        starts (for callers that continue along their own path, e.g.
        :func:`~dhm_posture.assess.capability.max_exertion`); it runs with the IPOPT backend only.
        ``diagnose=False``: a failed stage 1 ends as ``unreachable``, not diagnosed (collision rounds).
        """
        t_start = time.perf_counter()
        stance = stance or Stance()
        options = options or SolverOptions()
        r = self._predict(task, stance, supports, options, initial, keep_out, diagnose)
        # the SQP backend is not continued: it solved bench_solver's 2 x 20 cases and
        # test_solver's 9 from the default starts, and the continuation is built around IPOPT
        if r.feasible or task is None or not continuation or r.reason_code not in CONTINUED \
                or options.backend != "ipopt":
            return r
        return self._continue_from_neighbour(r, task, stance, supports, options, keep_out, t_start)

    def _predict(self, task: Task | None, stance: Stance, supports: Sequence[SupportContact],
                 options: SolverOptions, initial: np.ndarray | None, keep_out: Sequence[KeepOut],
                 diagnose: bool = True) -> PostureResult:
        """One solve from the given and the default starts (no continuation)."""
        t_start = time.perf_counter()
        m = self.model
        self._check_inputs(task, supports, ())
        sup = all_supports(m, stance, supports)
        prob = self.problem(stance, task, sup, options)
        self._check_inputs(None, (), keep_out)
        keep_out = tuple(keep_out)
        warm = self._last_x[prob.key][prob.X["q"]] if options.warm_start and prob.key in self._last_x else None
        inp = stage_inputs(m, prob, stance, task, sup, options, keep_out=keep_out, initial=initial, warm=warm)
        run = _Solve(prob, stance, task, options, inp, keep_out, t_start, tuple(supports), diagnose)
        s1 = self._stage_ik(run)
        if isinstance(s1, PostureResult):
            return s1
        s2 = self._stage_stability(run, s1)
        if isinstance(s2, PostureResult):
            return s2
        return self._stage_effort(run, s2)

    def _continue_from_neighbour(self, failed: PostureResult, task: Task, stance: Stance,
                                 supports: Sequence[SupportContact], options: SolverOptions,
                                 keep_out: Sequence[KeepOut], t_start: float) -> PostureResult:
        """Continuation: solve the task for targets on the way to it, each from the last feasible posture.

        The way runs from the end-effector of the first default starting posture to the target
        (:data:`CONTINUATION_STEPS`); a step that is infeasible from the last posture is skipped,
        and the target itself is tried from every feasible posture of the way, the nearest first. If
        it stays infeasible, the verdict is that of the solve that got furthest (a ``rom`` from the
        default starts becomes the stage-2 or stage-3 reason when a continued start meets the
        targets within the ranges of motion).
        The first step is solved from the default starts: if it is infeasible too, so is the
        task (``failed``, with a note). The result does not depend on what was solved before.
        """
        m = self.model
        starts = inputs.preset_postures(m, stance)
        anchor = m.site_poses(starts[0], root=stance.root, T_root=root_pose(m, stance))[task.end_effector][:3, 3]
        goal = task.target.position
        found: list[np.ndarray] = []    # feasible postures of the steps, nearest the target last
        for alpha in CONTINUATION_STEPS:
            step = task if alpha == 1.0 else replace(task, target=replace(task.target,
                                                                           position=anchor + alpha * (goal - anchor)))
            # the target itself is tried from every feasible posture on the way, the nearest first
            for q0 in (found[::-1] if alpha == 1.0 else found[-1:]) or [None]:
                r = self._predict(step, stance, supports, options, q0, keep_out)
                if r.feasible:
                    break
                if alpha == 1.0 and diagnosis.stage_reached(r) > diagnosis.stage_reached(failed):
                    failed = r   # the target met within the ranges (not rom), or stable: a later stage failed
            if r.feasible:
                if alpha == 1.0:
                    return replace(r, solve_time_s=time.perf_counter() - t_start)
                found.append(np.array([r.joint_angles[n] for n in m.dof_names]))
            elif not found:
                break
        note = "; also when continued from feasible postures of nearer targets"
        return replace(failed, reason=failed.reason + note, solve_time_s=time.perf_counter() - t_start)

    def _solve_ik_from(self, run: _Solve, q0: np.ndarray) -> StageSolution:
        prob, inp = run.prob, run.inputs
        x0 = initial_point(self.model, prob, run.stance, inp.supports, q0)
        fixed = ~prob.free["ik"]
        lb1, ub1 = inp.lbx.copy(), inp.ubx.copy()
        lb1[fixed], ub1[fixed] = x0[fixed], x0[fixed]
        s1 = None
        if run.options.lm_ik:
            # the SQP backend tries the plain projected LM first: its stage 2 stalled (500 iterations)
            # from the active-set LM's point on a case where both meet the targets (tests/test_solver.py)
            sqp = run.options.backend == "sqp"
            s1 = levenberg_marquardt_ik(prob, x0, inp.p, lb1, ub1, active_set=not sqp)
            if s1 is None and sqp:
                s1 = levenberg_marquardt_ik(prob, x0, inp.p, lb1, ub1)
        if s1 is None:
            s1 = prob.solve_stage("ik", x0, inp.p, lb1, ub1)
        elif s1.x is not x0 and s1.return_status == "LM_Constrained":
            s1 = prob.solve_stage("ik", s1.x, inp.p, lb1, ub1)   # LM met the targets but not the keep-outs
        return s1

    def _stage_ik(self, run: _Solve) -> tuple[StageSolution, int] | PostureResult:
        """Stage 1 from each start until one meets the targets; else :meth:`_reach_failure`."""
        tried: list[tuple[float, int, StageSolution]] = []
        for k, q0 in enumerate(run.inputs.starts):
            s1 = self._solve_ik_from(run, q0)
            ok, err = self._ik_met(run, s1)
            run.record(s1, k, ok)
            if ok:
                return s1, k
            tried.append((err, k, s1))
        return self._reach_failure(run, sorted(tried, key=lambda t: (t[0], t[1])))

    def _ik_met(self, run: _Solve, s: StageSolution) -> tuple[bool, float]:
        """Whether a stage-1 point meets the targets within tolerance, and its summed error."""
        err_p, err_a = kinematic_errors(run.prob, s.x, run.inputs.p, run.task, run.supports)
        ok = (err_p <= run.options.position_tol and err_a <= math.radians(run.options.angle_tol_deg)
              and s.max_violation <= CONSTRAINT_TOL)
        return ok, err_p + err_a

    def _reach_failure(self, run: _Solve,
                       tried: list[tuple[float, int, StageSolution]]) -> tuple[StageSolution, int] | PostureResult:
        """No start met the targets: prove the reason, or find a posture after all.

        The relaxed problem (joint angles bounded by +-pi only) is solved from every stage-1
        point, best first, until it meets the targets. If none does, the targets are
        ``unreachable``. If one does, stage 1 is solved once more from that posture brought back
        into the ranges of motion; only if that fails too is the verdict ``rom`` (not diagnosed: ``unreachable``).
        """
        if not run.diagnose:
            r = self._reach_result(run, tried[0][2], reachable_without_rom=False)
            return replace(r, reason=r.reason + " (not diagnosed: the relaxed problem was not solved)")
        prob, p = run.prob, run.inputs.p
        fixed = ~prob.free["ik"]
        lbw, ubw = variable_bounds(self.model, prob, run.supports, run.stance, rom=False)
        best = tried[0][2]
        for _, k, s1 in tried:
            x0 = s1.x.copy()
            lb, ub = lbw.copy(), ubw.copy()
            lb[fixed], ub[fixed] = x0[fixed], x0[fixed]
            sw = prob.solve_stage("ik", x0, p, lb, ub)
            if not self._ik_met(run, sw)[0]:
                continue
            q_in = np.clip(sw.x[prob.X["q"]], run.inputs.lbx[prob.X["q"]], run.inputs.ubx[prob.X["q"]])
            s_in = self._solve_ik_from(run, q_in)
            ok, _ = self._ik_met(run, s_in)
            run.record(s_in, k, ok)
            if ok:
                return s_in, k
            return self._reach_result(run, best, reachable_without_rom=True)
        return self._reach_result(run, best, reachable_without_rom=False)

    def _reach_result(self, run: _Solve, best: StageSolution, *, reachable_without_rom: bool) -> PostureResult:
        err_p, err_a = kinematic_errors(run.prob, best.x, run.inputs.p, run.task, run.supports)
        verdict = diagnosis.reach_verdict(err_p, err_a, len(run.inputs.starts),
                                          reachable_without_rom=reachable_without_rom)
        return self._result(run, best.x, run.inputs.p, "infeasible", verdict)

    def _stage_stability(self, run: _Solve,
                         ik: tuple[StageSolution, int]) -> tuple[np.ndarray, int, bool] | PostureResult:
        """Stage 2 (slacks free) from the stage-1 point: its point with the slacks zeroed, the start
        index and whether it is stable (else only nearly feasible); or a failure."""
        prob, inp = run.prob, run.inputs
        X, p = prob.X, inp.p
        s1, k = ik
        lb2, ub2 = inp.lbx.copy(), inp.ubx.copy()
        ub2[X["s"]] = np.inf
        if "e" in X:
            ub2[X["e"]] = np.inf
        s2 = prob.solve_stage("stability", s1.x, p, lb2, ub2)
        x2 = s2.x.copy()
        x2[X["s"]] = 0.0
        if "e" in X:
            x2[X["e"]] = 0.0
        stab_rows, keep_rows = prob.stability_rows_at(s2.x, p)
        hull = float(np.max(np.abs(s2.x[X["e"]][0:2] - s2.x[X["e"]][2:4]))) if "e" in X else 0.0
        worst = max(float(np.max(stab_rows)), hull)
        stable = s2.max_violation <= CONSTRAINT_TOL and worst <= STABILITY_TOL
        run.record(s2, k, stable)
        # a stage-2 point that is nearly feasible is a start for stage 3, which decides
        if stable or (s2.max_violation <= NEARLY_FEASIBLE_TOL and worst <= STABILITY_TOL):
            return x2, k, stable
        kept = float(np.max(keep_rows)) if keep_rows.size else 0.0
        verdict = (diagnosis.collision_verdict(kept) if kept > KEEP_OUT_TOL else
                   diagnosis.floor_friction_of(run.stance, run.task, run.supports, self.model.total_mass)
                   or diagnosis.stability_verdict(run.stance, stab_rows.ravel(), hull, s2.max_violation))
        return self._result(run, s2.x, p, "infeasible", verdict)

    def _stage_effort(self, run: _Solve, stab: tuple[np.ndarray, int, bool]) -> PostureResult:
        """Stage 3 from the stage-2 point; a feasible result, or why it failed."""
        prob, inp, options = run.prob, run.inputs, run.options
        x2, k, stable = stab
        s3 = prob.solve_stage("effort", x2, inp.p, inp.lbx, inp.ubx)
        ok3 = s3.success and s3.max_violation <= CONSTRAINT_TOL
        run.record(s3, k, ok3, (ev := prob.evaluate(s3.x, inp.p) if ok3 else None))   # the report at s3.x
        if ok3:
            return self._accept(run, s3, k, ev)
        p_relaxed = stage_params(self.model, prob, run.stance, run.task, inp.supports, options, lambda_max=1e3,
                                 keep_out=run.keep_out)
        s3r = prob.solve_stage("effort", x2, p_relaxed, inp.lbx, inp.ubx)
        if s3r.success and s3r.max_violation <= CONSTRAINT_TOL:
            lam = prob.evaluate(s3r.x, p_relaxed)["lambda_dof"].ravel()
            verdict = diagnosis.over_strength_verdict(lam, self.model.dof_names, options.lambda_max)
            return self._result(run, s3r.x, p_relaxed, "infeasible", verdict)
        if not stable:
            return self._result(run, s3.x, inp.p, "infeasible", diagnosis.effort_friction_verdict(s3.max_violation))
        return self._result(run, s3.x, inp.p, "infeasible", diagnosis.solver_verdict("effort", s3.return_status))

    def _accept(self, run: _Solve, s3: StageSolution, k: int, ev: dict | None = None) -> PostureResult:
        """The feasible result of stage 3, if its contacts hold it in their wrench cones.

        The stages bound each contact's friction force and torsional moment separately; the contact wrench
        cone couples them, so a posture using all of a contact's friction can lie just outside. Stage 3 is
        then solved again with the friction coefficients scaled by :data:`FRICTION_SCALES` in turn (forces
        with friction to spare, inside the original cones) until the margin is >= 0; if none is (or a
        re-solve fails), the task is infeasible (``friction``). A posture with a margin >= 0 costs nothing.
        """
        prob, inp = run.prob, run.inputs
        r = self._result(run, s3.x, inp.p, "feasible", Verdict("", ""), ev)   # ev: its report, if evaluated
        if r.equilibrium_margin >= 0.0:
            self._last_x[prob.key] = s3.x
            return self._remember(run, r, s3)
        margin = r.equilibrium_margin
        for scale in FRICTION_SCALES:
            p_t = stage_params(self.model, prob, run.stance, run.task, inp.supports, run.options,
                               keep_out=run.keep_out, friction_scale=scale)
            st = prob.solve_stage("effort", s3.x, p_t, inp.lbx, inp.ubx)
            ok = st.success and st.max_violation <= CONSTRAINT_TOL
            run.record(st, k, ok)
            if not ok:
                break   # less friction will not do either
            r = self._result(run, st.x, inp.p, "feasible", Verdict("", ""))
            if r.equilibrium_margin >= 0.0:
                self._last_x[prob.key] = st.x
                return self._remember(run, r, replace(st, g=None, qp_hessian=None))   # solved for p_t
        return self._result(run, s3.x, inp.p, "infeasible", diagnosis.wrench_cone_verdict(margin))

    # ------------------------------------------------------------------ warm re-solves
    def _remember(self, run: _Solve, r: PostureResult, s: StageSolution) -> PostureResult:
        """Keep the warm start of the feasible result ``r`` (its stage-3 solution ``s``) for :meth:`resolve`."""
        key = _warm_key(r)
        inp = run.inputs
        self._warm[key] = WarmStart(run.prob, run.stance, run.task, run.given, run.options, run.keep_out, s.x.copy(),
                                    inp.p, s.lam_g, s.lam_x, (inp.supports, inp.lbx, inp.ubx), s.g, s.qp_hessian)
        self._warm.move_to_end(key)
        while len(self._warm) > WARM_STARTS_KEPT:
            self._warm.popitem(last=False)
        return r

    def warm_start_of(self, result: PostureResult) -> WarmStart:
        """The warm start kept of ``result``: one of the last :data:`WARM_STARTS_KEPT` feasible
        results of this predictor (or a copy of one: the joint angles and target identify it).

        Raises:
            PostureError: ``result`` is not one of them.
        """
        start = self._warm.get(_warm_key(result))
        if start is None:
            raise PostureError(f"previous_result: not one of the last {WARM_STARTS_KEPT} feasible results of this "
                               "predictor in this process; pass what it was solved with: "
                               "resolve(..., solved_with=ResolveSpec(stance=..., supports=..., options=...))")
        return start

    def start_from(self, result: PostureResult, spec: ResolveSpec) -> WarmStart:
        """A warm start made from ``result`` alone (one this predictor has not solved: from JSON, from
        a worker process): its joint angles and contact forces, the other variables and the
        multipliers estimated (:func:`~dhm_posture.solve.resolve.fitted_start`).

        Raises:
            PostureError: ``result`` is not feasible, or its root and contacts are not those of
                ``spec``'s stance and supports.
        """
        if not result.feasible:
            raise PostureError(f"previous_result: status {result.status!r}; only a feasible result can be re-solved")
        stance, task = spec.stance or Stance(), task_of_result(result)
        self._check_inputs(task, spec.supports, spec.keep_out)
        sup = all_supports(self.model, stance, spec.supports)
        check_fits(result, stance, sup)
        prob = self.problem(stance, task, sup, spec.options or SolverOptions())
        return start_of_result(self.model, prob, result, spec, sup)

    def resolve(self, previous_result: PostureResult, *, task: Task | None = None,
                keep_out: Sequence[KeepOut] | None = None, cold_fallback: bool = True,
                solved_with: ResolveSpec | None = None) -> PostureResult:
        """Solve again from ``previous_result``, its multipliers and active set, the contact set fixed.

        Stage 3 alone is solved, by the SQP backend (:mod:`~dhm_posture.solve.resolve`) started
        at the previous solution with the previous multipliers; stages 1 and 2 are not needed
        next to a solution. If it fails, stage 3 is solved by the problem's own solver from the
        previous solution, and if that fails too, a full :meth:`predict` with the same stance,
        supports and options runs (the result's ``stages`` show which).

        Args:
            previous_result: a feasible result of this predictor (of :meth:`predict` or :meth:`resolve`).
            task: the new task (default: the previous one): the same end-effector and target axes
                (a new target position, axis direction, force or moment).
            keep_out: new keep-out half-spaces (default: the previous ones; at most the slots).
            cold_fallback: after both warm attempts failed, solve from the default starts (a full
                :meth:`predict`); False: return the infeasible result at once (``reason_code``
                ``"solver"``; a drag in the viewer moves on to the next target instead).
            solved_with: the stance, supports, options and keep-out ``previous_result`` was solved
                with, for a result this predictor has not solved (:meth:`start_from`: from JSON,
                from another process); unused when it has.

        Returns:
            The new result; its ``backend`` is ``"sqp"`` when the warm SQP solved it.

        Raises:
            PostureError: ``previous_result`` is not a feasible result of this predictor and
                ``solved_with`` is not given (or does not fit it).
            TaskDefinitionError: ``task`` has another structure than the previous one.
        """
        t_start = time.perf_counter()
        start = self._warm.get(_warm_key(previous_result))
        if start is None:
            start = self.warm_start_of(previous_result) if solved_with is None else \
                self.start_from(previous_result, solved_with)
        prob = start.problem
        task = self._resolve_task(start, task)
        keep = start.keep_out if keep_out is None else tuple(keep_out)
        self._check_inputs(None, (), keep)
        # the supports and bounds do not change in a re-solve (only the task's and keep-out numbers)
        sup, lbx, ubx = start.inputs or self._supports_and_bounds(start)
        p = stage_params(self.model, prob, start.stance, task, sup, start.options, keep_out=keep)
        opts = replace(start.options, backend="sqp")
        run = _Solve(prob, start.stance, task, opts, StageInputs(sup, p, lbx, ubx, ()), keep, t_start,
                     given=start.supports)
        for s3 in self._warm_attempts(start, p, lbx, ubx):
            ok = s3.success and s3.max_violation <= CONSTRAINT_TOL
            run.record(s3, 0, ok)
            if ok:
                r = self._accept(run, s3, 0)
                if r.feasible:
                    return replace(r, solve_time_s=time.perf_counter() - t_start)
            run = replace(run, options=start.options)   # the fallback is the problem's own solver
        if not cold_fallback:
            return self._result(run, s3.x, p, "infeasible", diagnosis.solver_verdict("effort", s3.return_status))
        return self.predict(task, stance=start.stance, supports=start.supports, options=start.options,
                            keep_out=keep)

    def _supports_and_bounds(self, start: WarmStart) -> tuple[tuple[SupportContact, ...], np.ndarray, np.ndarray]:
        sup = all_supports(self.model, start.stance, start.supports)
        return (sup, *variable_bounds(self.model, start.problem, sup, start.stance))

    def _warm_attempts(self, start: WarmStart, p: np.ndarray, lbx: np.ndarray,
                       ubx: np.ndarray) -> Iterator[StageSolution]:
        """The warm SQP's stage 3, then the problem's own solver's, both from the previous solution."""
        yield warm_effort(start, p, lbx, ubx)
        yield start.problem.solve_stage("effort", start.x, p, lbx, ubx)

    def _resolve_task(self, start: WarmStart, task: Task | None) -> Task | None:
        """The task of a re-solve: ``task``, or the previous one; the structure must not change."""
        prob = start.problem
        if task is None:
            return start.task
        self._check_inputs(task, (), ())
        same = (prob.has_task and task.end_effector == prob.task_site
                and (task.target.z_axis is not None) == prob.task_z and (task.target.x_axis is not None) == prob.task_x)
        if not same:
            raise TaskDefinitionError(
                f"task: a re-solve keeps the problem's structure (end_effector={prob.task_site!r}, z_axis "
                f"{'given' if prob.task_z else 'None'}, x_axis {'given' if prob.task_x else 'None'}); "
                "change the numbers only, or solve the new task with predict()")
        return task

    # ------------------------------------------------------------------ result
    def _result(self, run: _Solve, x: np.ndarray, p: np.ndarray, status: str, verdict: Verdict,
                ev: dict[str, np.ndarray] | None = None) -> PostureResult:
        m, prob, stance, task, options = self.model, run.prob, run.stance, run.task, run.options
        ev = prob.evaluate(x, p) if ev is None else ev   # the report at (x, p)
        q = x[prob.X["q"]]
        rows = ev["T_segments"].tolist()   # Python floats once; each segment's 4 x 4 block sliced from them
        frames = {n: [row[4 * k: 4 * k + 4] for row in rows] for k, n in enumerate(m.segment_names)}
        contacts, patches = contact_results(m, prob, x, ev, run.supports)
        bal = balance(m, stance, ev)
        eq = equilibrium(m, stance, task, ev, contacts, patches, bal)
        ep, ea = task_errors(m, task, ev)
        tau = ev["tau"].ravel().tolist()
        lam = ev["lambda_dof"].ravel().tolist()
        lamj = ev["lambda_joint"].ravel().tolist()
        a = m.anthropometry
        return PostureResult(
            status=status, reason=verdict.reason, reason_code=verdict.code,  # type: ignore[arg-type]
            joint_angles=dict(zip(m.dof_names, q.tolist(), strict=True)),
            segment_frames=frames, root=stance.root, contacts=contacts, at_limit=dofs_at_limit(m, q),
            ground_reaction_force=bal.force.tolist(), ground_reaction_free_moment=bal.free_moment,
            zmp=bal.zmp.tolist(), com=ev["com"].ravel().tolist(), base_of_support=bal.base_of_support.tolist(),
            fsr=bal.fsr.tolist(), fsr_margin_m=bal.fsr_margin, equilibrium_margin=eq.margin,
            equilibrium_residual=eq.residual,
            torques=dict(zip(m.dof_names, tau, strict=True)),
            lambda_dof=dict(zip(m.dof_names, lam, strict=True)),
            lambda_joint=dict(zip(m.joint_names, lamj, strict=True)),
            lambda_overall=float(ev["lambda_overall"].ravel()[0]),
            task_position_error_m=ep, task_angle_error_deg=ea, stages=run.stages,
            solve_time_s=time.perf_counter() - run.t_start, backend=options.backend, force_model=options.force_model,
            manikin={"sex": a.sex, "stature_m": a.stature, "mass_kg": a.mass, "source": a.source},
            task={} if task is None else {
                "end_effector": task.end_effector, "target_position": task.target.position.tolist(),
                "target_z_axis": None if task.target.z_axis is None else task.target.z_axis.tolist(),
                "target_x_axis": None if task.target.x_axis is None else task.target.x_axis.tolist(),
                "force": task.force.tolist(), "moment": task.moment.tolist()},
        )


def _warm_key(r: PostureResult) -> tuple[float, ...]:
    """What identifies a solved posture among a predictor's warm starts: its joint angles and target."""
    target = r.task.get("target_position") if r.task else None
    return (*r.joint_angles.values(), *(target or ()))


#: the shared predictor of each manikin (weakly keyed; the predictors hold their manikin weakly)
PREDICTORS: ModelRegistry[PosturePredictor] = ModelRegistry(lambda model: PosturePredictor(model, hold_model=False))


def predictor_for(model: HumanModel) -> PosturePredictor:
    """The shared predictor of ``model`` (:data:`PREDICTORS`)."""
    return PREDICTORS.get(model)


def predict_posture(model: HumanModel, task: Task | None = None, *, stance: Stance | None = None,
                    supports: Sequence[SupportContact] = (), options: SolverOptions | None = None,
                    initial: np.ndarray | None = None, predictor: PosturePredictor | None = None,
                    keep_out: Sequence[KeepOut] = ()) -> PostureResult:
    """Predict a feasible static posture (Selvan & Sen 2023, sec. 2).

    Args:
        model: the manikin.
        task: the reach or exertion (``None``: just stand).
        stance: the primary support (default: both feet, root at the right foot, at the origin;
            ``Stance(kind="seated", seat=...)`` sits the pelvis on a seat, the pelvis then the root).
        supports: auxiliary supports (hand on a table, foot on a box, ...).
        options: solver options.
        initial: a first starting posture to try (joint angles [rad]).
        predictor: a :class:`PosturePredictor` to reuse built problems; by default one kept with
            the model is used (:func:`predictor_for`).
        keep_out: half-spaces body points must stay in (collision avoidance); needs
            ``options.keep_out_slots >= len(keep_out)``.

    Returns:
        A :class:`PostureResult`. An infeasible task is a normal result with ``status="infeasible"``
        and ``reason``; only malformed input raises (``TaskDefinitionError``, ``UnknownSite``, ...).
    """
    if predictor is None:
        predictor = predictor_for(model)
    elif predictor.model is not model:
        raise PostureError("predictor was built for another manikin")
    return predictor.predict(task, stance=stance, supports=supports, options=options, initial=initial,
                             keep_out=keep_out)
