"""A line-search SQP solver for the posture NLPs (the ``"sqp"`` backend).

CasADi's ``sqpmethod`` (with its Hessian regularisation) and ``blocksqp`` did not converge on
these problems: the exact Hessian of the Lagrangian is strongly indefinite in the redundant
directions of the 41-DOF body, and shifting the whole spectrum makes the steps tiny (see
benchmarks/RESULTS.md). This solver keeps the exact Hessian from CasADi but makes it positive
definite eigenvalue by eigenvalue ("eigenvalue clipping", a modified-Newton SQP), solves the QP
subproblem with CasADi's dense active-set solver ``daqp`` and globalises with the l1 merit function and a backtracking
line search (Nocedal & Wright, *Numerical Optimization*, 2nd ed., Alg. 18.3), with a box bound on the
step that shrinks when the line search fails (a simple trust region against the large
linearisation errors of the kinematic constraints far from a solution).

All derivatives come from CasADi's automatic differentiation.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["SqpSolver", "SqpStats"]


@dataclass
class SqpStats:
    """What a solve did (mirrors the fields CasADi's ``stats()`` gives)."""

    return_status: str = ""
    success: bool = False
    iter_count: int = 0
    t_wall_total: float = 0.0


class SqpSolver:
    """Solve ``min f(x, p) s.t. lbg <= g(x, p) <= ubg, lbx <= x <= ubx``.

    Args:
        nlp: ``{"x", "p", "f", "g"}`` SX expressions.
        max_iter: iteration limit.
        tol_pr: primal feasibility tolerance (max constraint violation).
        tol_du: dual tolerance (scaled KKT stationarity).
        min_eig: smallest eigenvalue kept in the convexified Hessian (relative to its largest).
        early_stop: optional test of a feasible iterate that ends the solve successfully (used by
            the stability stage, whose goal is reached as soon as its slacks are zero).
        step_bound: initial box bound on each component of the step.
    """

    def __init__(self, nlp: dict[str, ca.SX], *, max_iter: int = 300, tol_pr: float = 1e-8,
                 tol_du: float = 1e-6, min_eig: float = 1e-6, verbose: bool = False,
                 early_stop: Callable[[np.ndarray], bool] | None = None, step_bound: float = 0.5) -> None:
        x, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
        self.nx, self.ng = x.numel(), g.numel()
        lam = ca.SX.sym("lam_g", self.ng)
        lag = f + ca.dot(lam, g)
        H, _ = ca.hessian(lag, x)
        self._fg = ca.Function("fg", [x, p], [f, g])
        self._derivs = ca.Function("derivs", [x, p, lam], [f, ca.gradient(f, x), g, ca.jacobian(g, x), H])
        self.max_iter, self.tol_pr, self.tol_du, self.min_eig, self.verbose = max_iter, tol_pr, tol_du, min_eig, verbose
        self.early_stop = early_stop
        self.step_bound = step_bound
        hs = ca.Sparsity.dense(self.nx, self.nx)
        As = ca.Sparsity.dense(self.ng, self.nx)
        self._qp = ca.conic("qp", "daqp", {"h": hs, "a": As}, {"error_on_fail": False})
        self._stats = SqpStats()

    def stats(self) -> dict[str, object]:
        """Statistics of the last solve, as a dict like CasADi's."""
        s = self._stats
        return {"return_status": s.return_status, "success": s.success, "iter_count": s.iter_count,
                "t_wall_total": s.t_wall_total}

    @staticmethod
    def _viol(g: np.ndarray, lbg: np.ndarray, ubg: np.ndarray, x: np.ndarray, lbx: np.ndarray,
              ubx: np.ndarray) -> float:
        return float(np.sum(np.maximum(0, lbg - g)) + np.sum(np.maximum(0, g - ubg))
                     + np.sum(np.maximum(0, lbx - x)) + np.sum(np.maximum(0, x - ubx)))

    def __call__(self, *, x0: np.ndarray, p: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
                 lbg: np.ndarray, ubg: np.ndarray) -> dict[str, np.ndarray]:
        """Solve from ``x0``; returns ``{"x", "f", "lam_g"}`` and records :meth:`stats`."""
        t0 = time.perf_counter()
        x = np.clip(np.asarray(x0, float).ravel(), lbx, ubx)
        lam = np.zeros(self.ng)
        nu = 10.0
        delta = self.step_bound  # box step bound (trust radius) on every variable
        status, success, it = "Maximum_Iterations_Exceeded", False, 0
        f = np.inf
        history: list[float] = []
        for it in range(1, self.max_iter + 1):
            fk, gf, gk, J, H = (np.asarray(v) for v in self._derivs(x, p, lam))
            fk = float(fk.ravel()[0])
            gf, gk = gf.ravel(), gk.ravel()
            # convexify: clip eigenvalues of the (symmetrised) Hessian
            Hs = 0.5 * (H + H.T)
            w, V = np.linalg.eigh(Hs)
            floor = self.min_eig * max(1.0, float(np.abs(w).max()))
            Hc = (V * np.maximum(np.abs(w), floor)) @ V.T
            d = None
            for _attempt in range(6):
                try:
                    sol = self._qp(h=Hc, g=gf, a=J, lba=lbg - gk, uba=ubg - gk, lbx=np.maximum(lbx - x, -delta),
                                   ubx=np.minimum(ubx - x, delta))
                    d = np.asarray(sol["x"]).ravel()
                    if self._qp.stats().get("success", True) and np.all(np.isfinite(d)):
                        break
                except RuntimeError:
                    pass
                d = None
                delta *= 4.0  # the linearised constraints need a longer step than the bound allows
            if d is None:
                status = "QP_Failed"
                break
            lam_qp = np.asarray(sol["lam_a"]).ravel()
            lamx_qp = np.asarray(sol["lam_x"]).ravel()
            # convergence: KKT of the current point with the QP multipliers
            stat = gf + J.T @ lam_qp + lamx_qp
            viol = self._viol(gk, lbg, ubg, x, lbx, ubx)
            scale = max(1.0, float(np.abs(lam_qp).max(initial=0.0)) / 100.0)
            kkt = float(np.abs(stat).max()) / scale
            if kkt <= self.tol_du and viol <= self.tol_pr:
                lam, f = lam_qp, fk
                status, success = "Solve_Succeeded", True
                break
            if self.early_stop is not None and viol <= 1e-6 and self.early_stop(x):
                lam, f = lam_qp, fk
                status, success = "Feasible_Point_Found", True
                break
            history.append(fk)
            if (len(history) > 5 and viol <= self.tol_pr and kkt <= 1e-4
                    and abs(history[-6] - fk) <= 1e-9 * max(1.0, abs(fk))):
                lam, f = lam_qp, fk
                status, success = "Solved_To_Acceptable_Level", True
                break
            # l1 merit line search
            nu = max(nu, 1.1 * float(np.abs(lam_qp).max(initial=0.0)) + 1e-3)
            phi0 = fk + nu * viol
            dphi = float(gf @ d) - nu * viol
            alpha = 1.0
            accepted = False
            while alpha > 1e-8:
                xt = np.clip(x + alpha * d, lbx, ubx)
                ft, gt = (np.asarray(v).ravel() for v in self._fg(xt, p))
                phit = float(ft[0]) + nu * self._viol(gt, lbg, ubg, xt, lbx, ubx)
                if np.isfinite(phit) and phit <= phi0 + 1e-4 * alpha * min(dphi, 0.0):
                    accepted = True
                    break
                if alpha == 1.0:
                    # second-order correction against the Maratos effect: a least-norm step that
                    # removes the constraint violation the full step leaves (N&W eq. 18.38)
                    r = gt - np.clip(gt, lbg, ubg)
                    rows = np.abs(r) > 0
                    if rows.any():
                        corr = np.linalg.lstsq(J[rows], -r[rows], rcond=None)[0]
                        xs_ = np.clip(x + d + corr, lbx, ubx)
                        fs_, gs_ = (np.asarray(v).ravel() for v in self._fg(xs_, p))
                        phis = float(fs_[0]) + nu * self._viol(gs_, lbg, ubg, xs_, lbx, ubx)
                        if np.isfinite(phis) and phis <= phi0 + 1e-4 * min(dphi, 0.0):
                            xt, ft, accepted = xs_, fs_, True
                            break
                alpha *= 0.5
            if not accepted:
                if viol <= self.tol_pr and np.abs(d).max() <= 1e-5:
                    lam, f = lam_qp, fk
                    status, success = "Solved_To_Acceptable_Level", True
                    break
                delta *= 0.25  # shrink the step bound and try again from the same point
                if delta < 1e-8:
                    status = "Search_Direction_Becomes_Too_Small"
                    break
                continue
            if alpha == 1.0 and np.abs(d).max() >= 0.99 * delta:
                delta = min(2.0 * delta, 2.0)
            elif alpha < 0.25:
                delta = max(2.0 * alpha * float(np.abs(d).max()), 1e-6)  # the model was poor this far out
            x = xt
            lam = lam + alpha * (lam_qp - lam)
            f = float(ft[0])
            if self.verbose:
                print(f"sqp {it:4d} f={f:.8e} viol={viol:.2e} kkt={kkt:.2e} |d|={np.abs(d).max():.2e} "
                      f"alpha={alpha:.3g}")
        self._stats = SqpStats(status, success, it, time.perf_counter() - t0)
        return {"x": x, "f": np.array(f), "lam_g": lam}
