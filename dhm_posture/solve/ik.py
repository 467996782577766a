"""Stage-1 helpers: the projected Levenberg-Marquardt pre-solve and the kinematic errors of a point."""

from __future__ import annotations

import math
import time

import numpy as np

from dhm_posture.solve.problem import PostureProblem, StageSolution
from dhm_posture.solve.task import SupportContact, Task

__all__ = ["angle_between", "kinematic_errors", "levenberg_marquardt_ik"]


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Angle [rad] between two vectors."""
    c = float(np.clip(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0))
    return math.acos(c)


def _lm_step(J: np.ndarray, grad: np.ndarray, free: np.ndarray, mu: float) -> np.ndarray:
    Jf = J[:, free]
    A = Jf.T @ Jf
    # A + mu (diag(A) + 1e-9 I), the damping added on the diagonal alone (the same numbers)
    d = A.reshape(-1)[:: A.shape[0] + 1]   # a view of the diagonal (A is a fresh C-ordered array)
    d += mu * (d + 1e-9)
    step = np.zeros(grad.size)
    step[free] = np.linalg.solve(A, -grad[free])
    return step


def levenberg_marquardt_ik(prob: PostureProblem, x0: np.ndarray, p: np.ndarray, lb: np.ndarray, ub: np.ndarray,
                           *, max_iter: int | None = None, active_set: bool = True) -> StageSolution | None:
    """Projected Levenberg-Marquardt on the stage-1 residuals (CasADi Jacobians).

    From the first iteration the variables that sit on a bound with the descent direction
    pointing outwards are held there (an active set, re-chosen every iteration) and the step is
    solved for the others, then projected onto the bounds. The plain projected step
    (``active_set=False``, at most 60 iterations by default) stalls when a bound blocks it; the
    active-set step converges with supports and active joint limits (bench_solver (a)/(b): 20/20
    each, median 7-8 iterations). A cheap first try at stage 1.

    Returns:
        ``None`` (IPOPT then solves the stage) unless it meets the targets to 1e-9 and keeps every
        region constraint; a solution with ``return_status="LM_Constrained"`` when only keep-out
        rows are violated, else ``"LM_Converged"``.
    """
    t = time.perf_counter()
    idx = prob.ik_index
    x = np.clip(x0, lb, ub)
    mu = 1e-3
    ev = prob.ik_residual_fast  # buffers are reused: copy what is kept
    r, J, cons = (v.copy() for v in ev(x, p))
    r = r.ravel()
    cost = float(r @ r)
    it = 0
    lo, hi = lb[idx], ub[idx]
    lo_in, hi_in = lo + 1e-12, hi - 1e-12   # "at a bound" (the same sums every iteration)
    if max_iter is None:
        max_iter = 80 if active_set else 60
    for it in range(1, max_iter + 1):
        if cost <= 1e-18:
            break
        grad = J.T @ r
        xi = x[idx]
        if active_set:
            # the projected step stalls on variables at a bound that the descent direction
            # pushes outwards; keep those there, solve for the others
            free = ~(((xi <= lo_in) & (grad > 0)) | ((xi >= hi_in) & (grad < 0)))
        else:
            free = np.ones(idx.size, bool)
        xt = x.copy()
        xt[idx] = np.minimum(np.maximum(xi + _lm_step(J, grad, free, mu), lo), hi)   # np.clip's numbers
        rt_buf, Jt_buf, cons_buf = ev(xt, p)
        rt = rt_buf.ravel()
        ct = float(rt @ rt)
        if ct < cost:   # kept: copied out of the reused buffers
            x, r, J, cons, cost, mu = xt, rt.copy(), Jt_buf.copy(), cons_buf.copy(), ct, max(mu / 3, 1e-9)
        else:
            mu *= 4
            if mu > 1e8:
                break
    cons = cons.ravel()   # the region and keep-out rows at x, from its evaluation
    n_keep = prob.n_keep_out
    region, keep = cons[: cons.size - n_keep], cons[cons.size - n_keep:]
    if cost > 1e-12 or (region.size and region.max() > 0):
        return None
    if keep.size and keep.max() > 0:
        return StageSolution("ik", x, cost, False, "LM_Constrained", it, time.perf_counter() - t, float(keep.max()))
    return StageSolution("ik", x, cost, True, "LM_Converged", it, time.perf_counter() - t, 0.0)


def kinematic_errors(prob: PostureProblem, x: np.ndarray, p: np.ndarray, task: Task | None,
                     supports: tuple[SupportContact, ...]) -> tuple[float, float]:
    """Largest position [m] and axis [rad] error of the task and support contacts at ``x``."""
    m = prob.model
    T = prob.site_frames_at(x, p)
    names = m.site_names

    def pose(name: str) -> tuple[np.ndarray, np.ndarray]:
        k = names.index(name)
        return T[:3, 4 * k + 3], T[:3, 4 * k: 4 * k + 3]

    err_p = err_a = 0.0
    if task is not None:
        o, R = pose(task.end_effector)
        err_p = max(err_p, float(np.linalg.norm(o - task.target.position)))
        if task.target.z_axis is not None:
            err_a = max(err_a, angle_between(R[:, 2], task.target.z_axis))
        if task.target.x_axis is not None:
            err_a = max(err_a, angle_between(R[:, 0], task.target.x_axis))
    for i, c in enumerate(supports):
        o, R = pose(c.site)
        ot, Rt = c.surface.frame(x[prob.X[f"p{i}"]])
        err_p = max(err_p, float(np.linalg.norm(o - ot)))
        err_a = max(err_a, angle_between(R[:, 2], -Rt[:, 2]))
    return err_p, err_a
