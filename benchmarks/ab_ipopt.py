"""In-process interleaved A/B of IPOPT option sets on bench_solver's cases (issue 16 item 3).

Each configuration is its own :class:`PosturePredictor`, built while ``STAGE_IPOPT`` holds that
configuration's options (the stage solvers read them when they are built; compiled libraries are
keyed by the NLP, not by the options, so nothing recompiles). The solves then alternate case by
case (the order of the configurations rotates from case to case), several rounds, so the VM's
slow/fast state flips hit every configuration alike. Per configuration: the median of the
per-case least times, the median and geometric mean of the per-case ratios (wall and process CPU time:
the CPU time is less hit by the other processes on the machine) of the least times against the first
configuration, IPOPT iterations per case, and the optima against the first configuration
(status, lambda_overall, final stage-3 objective: the largest relative differences).

A configuration is ``name=JSON``: ``{"stage": {option: value}}`` merged over ``STAGE_IPOPT``
(stage ``"*"``: every stage), plus the process-wide ``"openblas_threads": n`` (casadi's bundled
OpenBLAS) and ``"numpy_threads": n`` (numpy's and scipy's OpenBLAS), set before each of the
configuration's solves.

Run: ``DHM_POSTURE_CACHE=... .venv/bin/python benchmarks/ab_ipopt.py --cases b --rounds 5
base='{}' pivot5='{"*": {"mumps_pivot_order": 5}}'``
"""

from __future__ import annotations

import argparse
import copy
import ctypes
import json
import math
import os
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import casadi
import numpy as np
import scipy
import scipy.linalg  # noqa: F401  (loads scipy's OpenBLAS)

sys.path.insert(0, str(Path(__file__).parent))
from bench_solver import cases

from dhm_posture import HumanModel
from dhm_posture.solve import PosturePredictor, SolverOptions, Weights
from dhm_posture.solve import problem as problem_module
from dhm_posture.solve.problem import STAGES


#: the process-wide thread settings a configuration may give: casadi's bundled OpenBLAS (MUMPS's
#: BLAS), numpy's and scipy's OpenBLAS; (library, its set- and get-function) as glob patterns
THREADS = {
    "openblas_threads": [(Path(casadi.__file__).parent, "libcasadi-tp-openblas.so", "openblas_%s_num_threads")],
    "numpy_threads": [(Path(np.__file__).parent.parent / "numpy.libs", "libscipy_openblas64_*.so",
                       "scipy_openblas_%s_num_threads64_"),
                      (Path(scipy.__file__).parent.parent / "scipy.libs", "libscipy_openblas-*.so",
                       "scipy_openblas_%s_num_threads")],
}


def thread_setters() -> dict:
    """key -> ``n -> set the thread count of its libraries (n or their starting value)``."""
    out = {}
    for key, libs in THREADS.items():
        fns = []
        for folder, pattern, fn in libs:
            for path in folder.glob(pattern):
                lib = ctypes.CDLL(str(path))
                start = getattr(lib, fn % "get")()
                print(f"{path.name}: {start} threads at start")
                fns.append((getattr(lib, fn % "set"), start))
        out[key] = lambda n, fns=fns: [f(ctypes.c_int(int(n or s))) for f, s in fns]
    return out


@dataclass
class Config:
    """One option set: its predictor and what its solves gave."""

    name: str
    spec: dict
    pred: PosturePredictor | None = None
    times: dict = field(default_factory=dict)
    cpu: dict = field(default_factory=dict)
    out: dict = field(default_factory=dict)


def build(cfg: Config, model: HumanModel, todo: list, options: SolverOptions) -> None:
    """The configuration's predictor, its stage solvers built under its options."""
    saved = copy.deepcopy(problem_module.STAGE_IPOPT)
    over = {k: v for k, v in cfg.spec.items() if k not in THREADS}
    try:
        for stage in STAGES:
            extra = {**over.get("*", {}), **over.get(stage, {})}
            problem_module.STAGE_IPOPT[stage] = {**problem_module.STAGE_IPOPT.get(stage, {}), **extra}
        cfg.pred = PosturePredictor(model)
        for task, sup in todo[:1]:
            cfg.pred.predict(task, supports=sup, options=options)   # builds the problem and its solvers
        for prob in cfg.pred.problems:
            for stage in STAGES:
                prob.stage_solver(stage)
    finally:
        problem_module.STAGE_IPOPT.clear()
        problem_module.STAGE_IPOPT.update(saved)


def solve(cfg: Config, i: int, task, sup, options: SolverOptions, setters: dict) -> None:
    for key, set_threads in setters.items():
        set_threads(cfg.spec.get(key, 0))
    t, c = time.perf_counter(), time.process_time()
    r = cfg.pred.predict(task, supports=sup, options=options)
    cfg.cpu[i] = min(cfg.cpu.get(i, math.inf), time.process_time() - c)
    cfg.times[i] = min(cfg.times.get(i, math.inf), time.perf_counter() - t)
    effort = [s for s in r.stages if s.stage == "effort"]
    cfg.out[i] = (str(r.status), r.lambda_overall, effort[-1].objective if effort else float("nan"),
                  sum(s.iterations for s in r.stages))


def rel(a: float, b: float) -> float:
    if math.isnan(a) and math.isnan(b):
        return 0.0
    return abs(a - b) / max(1.0, abs(b))


def report(cfgs: list[Config], n: int) -> None:
    base = cfgs[0]
    for c in cfgs:
        ratios = [c.times[i] / base.times[i] for i in range(n)]
        cpu = [c.cpu[i] / base.cpu[i] for i in range(n)]
        same_status = sum(c.out[i][0] == base.out[i][0] for i in range(n))
        dlam = max(rel(c.out[i][1], base.out[i][1]) for i in range(n))
        dobj = max(rel(c.out[i][2], base.out[i][2]) for i in range(n))
        iters = statistics.mean(c.out[i][3] for i in range(n))
        print(f"{c.name:<22} median {1000 * statistics.median(c.times.values()):6.2f} ms  ratio median "
              f"{statistics.median(ratios):.3f} geomean {math.exp(statistics.mean(map(math.log, ratios))):.3f} "
              f"(CPU time: {statistics.median(cpu):.3f} {math.exp(statistics.mean(map(math.log, cpu))):.3f})  "
              f"iters {iters:5.1f}  status same {same_status}/{n}  max rel dlambda {dlam:.1e}  dobj {dobj:.1e}",
              flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("configs", nargs="+", help="name=JSON (the first is the reference)")
    ap.add_argument("--cases", default="b")
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--jit", choices=("on", "off"), default="on")
    args = ap.parse_args()
    setters = thread_setters() if any(k in c for c in args.configs for k in THREADS) else {}
    options = SolverOptions(weights=Weights(), jit=args.jit == "on")
    model = HumanModel.from_percentile("male", 50)
    print("load", open("/proc/loadavg").read().strip(), flush=True)
    for kind in args.cases:
        todo = cases(kind, args.n, seed=1 if kind == "a" else 2)
        cfgs = [Config(name, json.loads(spec)) for name, spec in (a.split("=", 1) for a in args.configs)]
        for c in cfgs:
            build(c, model, todo, options)
        for k in range(args.rounds):
            for i, (task, sup) in enumerate(todo):
                m = (i + k) % len(cfgs)
                for c in cfgs[m:] + cfgs[:m]:
                    solve(c, i, task, sup, options, setters)
        print(f"({kind}) {args.n} cases, {args.rounds} rounds, load {os.getloadavg()[0]:.2f}")
        report(cfgs, len(todo))


if __name__ == "__main__":
    main()
