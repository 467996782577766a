"""Benchmark: where ``max_exertion``'s time goes, and what a warm SQP re-solve does at its magnitudes.

The six cases of the tests (tests/test_assess_capability.py: the 50th-percentile man's push on a
slippery floor, free and with the left palm on a table; tests/test_human_data.py: the one-hand
pull of the 50th-percentile man and woman, free and braced on a panel). Each search runs as the
library does it (cold ``predict`` solves from the last feasible posture, the fixed-posture LP
lifting the lower bound). At every magnitude after a feasible solve, the warm re-solve
``resolve(best, task=..., cold_fallback=False)`` from the last feasible result is timed first
(its first stage record is the warm SQP's: status, iterations) and compared with the cold verdict
and, where both are feasible, with the cold lambda_overall.

Prints per solve: the magnitude, the cold verdict and CPU time, the warm SQP's status, iterations
and wall time, and the CPU time of the whole ``resolve`` call (after a failed SQP attempt it
solves stage 3 by IPOPT from the last posture); then CPU time by kind of cold solve (the first, the
later feasible ones, the infeasible ones): a warm re-solve can only replace the later feasible
ones (an infeasible magnitude is decided by the cold solve, whose verdict is proved), so their
share bounds what warm re-solves can save.

Run: ``PYTHONPATH=. .venv/bin/python benchmarks/bench_exertion.py``
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine

from dhm_posture import HumanModel
from dhm_posture.assess import max_exertion
from dhm_posture.contact import PlanarRegion
from dhm_posture.solve import PosturePredictor, PostureResult, Stance, SupportContact, Target, Task, root_pose

STANDING = Stance(both_feet=True)


def cases(preds: dict[str, PosturePredictor]) -> list[tuple[str, PosturePredictor, tuple, dict]]:
    """``(name, predictor, (site, target, direction), keywords)`` of the six test cases."""
    table = PlanarRegion.rectangle("table", [0.6, 0.3, 0.9], [0, 0, 1], [1, 0, 0], (0.6, 0.6), mu=0.5)
    push = ("r_palm", Target([0.62, -0.25, 1.1], z_axis=[1, 0, 0]), [1, 0, 0])
    slippery = {"stance": Stance(mu=0.2), "start_N": 100, "max_calls": 5}
    braced = {**slippery, "supports": [SupportContact("l_palm", table)]}
    out = [("male push free", preds["male"], push, slippery),
           ("male push table", preds["male"], push, braced)]
    panel = PlanarRegion.rectangle("panel", [0.60, 0.25, 1.00], [-1, 0, 0], [0, 1, 0], (0.4, 0.4), mu=0.5)
    for sex in ("male", "female"):
        m = preds[sex].model
        T = root_pose(m, STANDING)
        shoulder = m.segment_poses(np.zeros(m.n_dof), root=STANDING.root, T_root=T)["r_upper_arm"][:3, 3]
        pull = ("r_grip", Target([0.55, shoulder[1], 1.0]), [-1, 0, 0])
        out.append((f"{sex} pull free", preds[sex], pull, {"stance": STANDING}))
        out.append((f"{sex} pull braced", preds[sex], pull,
                    {"stance": STANDING, "supports": [SupportContact("l_palm", panel)]}))
    return out


@dataclass
class Trace:
    """The solves of one search: per solve (force [N], cold result, cold CPU [s], warm result,
    warm CPU [s]), and the last feasible result."""

    rows: list[tuple[float, PostureResult, float, PostureResult | None, float]] = field(default_factory=list)
    best: PostureResult | None = None


def traced(pred: PosturePredictor, trace: Trace):
    """``pred.predict`` with a warm re-solve timed before each solve that follows a feasible one."""
    cold = pred.predict

    def predict(task: Task, **kw):
        warm, t_warm = None, 0.0
        if trace.best is not None:
            t0 = time.process_time()
            warm = pred.resolve(trace.best, task=task, cold_fallback=False)
            t_warm = time.process_time() - t0
        t0 = time.process_time()
        r = cold(task, **kw)
        trace.rows.append((float(np.linalg.norm(task.force)), r, time.process_time() - t0, warm, t_warm))
        trace.best = r if r.feasible else trace.best
        return r
    return predict


def report(name: str, trace: Trace, cap) -> dict[str, float]:
    """Print the solves of a search; CPU [s] by kind of cold solve."""
    print(f"== {name}: {cap.max_force_N:.1f} N ({cap.limit}), {cap.solver_calls} solves")
    kinds = {"first": 0.0, "feasible": 0.0, "infeasible": 0.0, "warm": 0.0, "sqp": 0.0}
    for k, (f, r, tc, w, tw) in enumerate(trace.rows):
        kind = "first" if k == 0 else ("feasible" if r.feasible else "infeasible")
        kinds[kind] += tc
        kinds["warm"] += tw
        line = f"  {f:7.1f} N cold {r.status if r.feasible else r.reason_code:12s} {1e3 * tc:6.0f} ms"
        if w is not None:
            s = w.stages[0]
            kinds["sqp"] += s.wall_time_s
            line += (f" | warm SQP {s.return_status} it={s.iterations} {1e3 * s.wall_time_s:.0f} ms"
                     f" (resolve {1e3 * tw:.0f} ms)")
            if w.feasible and w.backend == "sqp" and r.feasible:
                line += f", d lambda {w.lambda_overall / r.lambda_overall - 1:+.1e}"
        print(line)
    return kinds


def main() -> None:
    print("machine:", machine(), "load average:", os.getloadavg())
    preds = {s: PosturePredictor(HumanModel.from_percentile(s, 50)) for s in ("male", "female")}
    total = {"first": 0.0, "feasible": 0.0, "infeasible": 0.0, "warm": 0.0, "sqp": 0.0}
    for name, pred, args, kw in cases(preds):
        trace = Trace()
        pred.predict = traced(pred, trace)
        try:
            cap = max_exertion(pred, *args, **kw)
        finally:
            del pred.predict
        for k, v in report(name, trace, cap).items():
            total[k] += v
    cold = total["first"] + total["feasible"] + total["infeasible"]
    print(f"cold solves CPU {cold:.2f} s: first {total['first']:.2f}, later feasible {total['feasible']:.2f} "
          f"({100 * total['feasible'] / cold:.0f} %: the most warm re-solves could replace), infeasible "
          f"{total['infeasible']:.2f}; the warm re-solves tried {total['warm']:.2f} s (their SQP attempts "
          f"{total['sqp']:.2f} s wall, the rest IPOPT's stage 3 from the last posture); "
          f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
