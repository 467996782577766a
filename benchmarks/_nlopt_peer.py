"""NLopt SLSQP (the Selvan & Sen paper's solver) as a drop-in stage solver, for benchmarks only.

It solves exactly the stage NLPs our :class:`~dhm_posture.solve.problem.PostureProblem` builds,
with gradients either from central finite differences (as a plain NLopt set-up would) or from
CasADi (exact).
"""

from __future__ import annotations

import time

import casadi as ca
import nlopt
import numpy as np


class NloptSlsqp:
    """Callable like a CasADi nlpsol: ``solver(x0=, p=, lbx=, ubx=, lbg=, ubg=)`` -> dict."""

    def __init__(self, nlp: dict[str, ca.SX], *, gradients: str = "exact", max_eval: int = 3000,
                 tol: float = 1e-10) -> None:
        x, p, f, g = nlp["x"], nlp["p"], nlp["f"], nlp["g"]
        self.n = x.numel()
        self._f = ca.Function("f", [x, p], [f])
        self._g = ca.Function("g", [x, p], [g])
        self._df = ca.Function("df", [x, p], [ca.gradient(f, x)])
        self._dg = ca.Function("dg", [x, p], [ca.jacobian(g, x)])
        self.gradients, self.max_eval, self.tol = gradients, max_eval, tol
        self._stats: dict[str, object] = {}

    def stats(self) -> dict[str, object]:
        return self._stats

    def __call__(self, *, x0, p, lbx, ubx, lbg, ubg):
        t0 = time.perf_counter()
        lbg, ubg = np.asarray(lbg, float), np.asarray(ubg, float)
        eq = np.flatnonzero(lbg == ubg)
        up = np.flatnonzero((lbg != ubg) & np.isfinite(ubg))
        lo = np.flatnonzero((lbg != ubg) & np.isfinite(lbg))
        h = 1e-7
        n = self.n
        count = {"f": 0}

        def gval(xv: np.ndarray) -> np.ndarray:
            return np.asarray(self._g(xv, p)).ravel()

        def gjac(xv: np.ndarray) -> np.ndarray:
            if self.gradients == "exact":
                return np.asarray(self._dg(xv, p))
            cols = []
            for k in range(n):
                e = np.zeros(n)
                e[k] = h
                cols.append((gval(xv + e) - gval(xv - e)) / (2 * h))
            return np.column_stack(cols)

        def fobj(xv: np.ndarray, grad: np.ndarray) -> float:
            count["f"] += 1
            if grad.size:
                if self.gradients == "exact":
                    grad[:] = np.asarray(self._df(xv, p)).ravel()
                else:
                    for k in range(n):
                        e = np.zeros(n)
                        e[k] = h
                        grad[k] = (float(self._f(xv + e, p)) - float(self._f(xv - e, p))) / (2 * h)
            return float(self._f(xv, p))

        def cin(result: np.ndarray, xv: np.ndarray, grad: np.ndarray) -> None:
            gv = gval(xv)
            result[:] = np.concatenate([gv[up] - ubg[up], lbg[lo] - gv[lo]])
            if grad.size:
                J = gjac(xv)
                grad[:] = np.vstack([J[up], -J[lo]])

        def ceq(result: np.ndarray, xv: np.ndarray, grad: np.ndarray) -> None:
            gv = gval(xv)
            result[:] = gv[eq] - lbg[eq]
            if grad.size:
                grad[:] = gjac(xv)[eq]

        opt = nlopt.opt(nlopt.LD_SLSQP, n)
        opt.set_lower_bounds(np.where(np.isfinite(lbx), lbx, -1e19))
        opt.set_upper_bounds(np.where(np.isfinite(ubx), ubx, 1e19))
        opt.set_min_objective(fobj)
        if up.size + lo.size:
            opt.add_inequality_mconstraint(cin, np.full(up.size + lo.size, 1e-9))
        if eq.size:
            opt.add_equality_mconstraint(ceq, np.full(eq.size, 1e-9))
        opt.set_ftol_rel(self.tol)
        opt.set_xtol_rel(1e-10)
        opt.set_maxeval(self.max_eval)
        x = np.clip(np.asarray(x0, float), lbx, ubx)
        status = "ok"
        try:
            x = opt.optimize(x)
            code = opt.last_optimize_result()
            success = code > 0
            status = {1: "SUCCESS", 2: "STOPVAL_REACHED", 3: "FTOL_REACHED", 4: "XTOL_REACHED",
                      5: "MAXEVAL_REACHED", 6: "MAXTIME_REACHED"}.get(code, str(code))
            success = code in (1, 3, 4)
        except (nlopt.RoundoffLimited, RuntimeError, ValueError) as exc:
            success, status = False, type(exc).__name__
        self._stats = {"return_status": status, "success": success, "iter_count": count["f"],
                       "t_wall_total": time.perf_counter() - t0}
        return {"x": x, "f": np.array(float(self._f(x, p)))}
