"""Profile: what building the problem structures of a scenario costs (issue 16 item 1).

Solves the scenario once (sequential, uncompiled) to learn which structures it builds, then builds
each again with its three stage solvers (built on a problem's first solve of each stage; here all
three) and prints its time split into IPOPT's derivative generation (``ca.nlpsol``), the
common-subexpression pass (``ca.cse``) and the rest, and the instruction counts of the derivative
functions IPOPT evaluates (gradient, constraint Jacobian, Lagrangian Hessian) per stage. The
instruction counts do not depend on the machine's load; the times do.

Run: ``DHM_POSTURE_JIT=off .venv/bin/python benchmarks/profile_build.py [--scenario b]``
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

import casadi as ca

import dhm_posture.solve.problem as problem

ROOT = Path(__file__).resolve().parents[1]
DERIVATIVES = ("nlp_grad_f", "nlp_jac_g", "nlp_hess_l")


def structures(letter: str) -> tuple[object, list[tuple]]:
    """The built scenario (it holds the manikin the problems refer to) and the constructor
    arguments of every structure its solve builds."""
    from dhm_posture.environment.alternatives import find_postures
    from dhm_posture.scenario import load_scenario

    path = next((ROOT / "environments").glob(f"{letter}_*.yaml"))
    b = load_scenario(path).build()
    seen: list[tuple] = []
    init = problem.PostureProblem.__init__

    def record(self, *a):
        seen.append(a)
        init(self, *a)
    problem.PostureProblem.__init__ = record
    try:
        find_postures(b.model, b.task, b.environment, stance=b.stance, options=b.options, selection=b.selection)
    finally:
        problem.PostureProblem.__init__ = init
    return b, seen


def timed(name: str, acc: dict[str, float]):
    """``casadi.<name>`` wrapped to add its time to ``acc[name]``."""
    fn = getattr(ca, name)

    def wrapper(*a, **k):
        t = time.perf_counter()
        out = fn(*a, **k)
        acc[name] += time.perf_counter() - t
        return out
    return wrapper


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="b", help="letter of the scenario (default b)")
    args = ap.parse_args()
    _scenario, built = structures(args.scenario)   # the scenario keeps the manikin alive
    total = 0
    for a in built:
        acc: dict[str, float] = defaultdict(float)
        real = {n: getattr(ca, n) for n in ("nlpsol", "cse")}
        for n in real:
            setattr(ca, n, timed(n, acc))
        try:
            t = time.perf_counter()
            prob = problem.PostureProblem(*a)
            for st in problem.STAGES:   # the stage solvers are built on first use: all three here
                prob.stage_solver(st)
            wall = time.perf_counter() - t
        finally:
            for n, fn in real.items():
                setattr(ca, n, fn)
        counts = {st: [prob.stage_solver(st).get_function(d).n_instructions() for d in DERIVATIVES]
                  for st in problem.STAGES}
        n = sum(map(sum, counts.values()))
        total += n
        print(f"{len(prob.supports)} supports, {prob.n_keep_out:2d} keep-out slots: build {wall:.3f} s "
              f"(nlpsol {acc['nlpsol']:.3f}, cse {acc['cse']:.3f}, rest {wall - acc['nlpsol'] - acc['cse']:.3f}); "
              f"instructions {n} " + ", ".join(f"{st} {c}" for st, c in counts.items()))
    print(f"{len(built)} structures; {total} instructions in IPOPT's derivative functions "
          f"(grad_f, jac_g, hess_l per stage); scenario ({args.scenario})")


if __name__ == "__main__":
    main()
