"""Benchmark: sweeps of scenario (a) (environments/a_reach_over_box.yaml) on local worker processes.

Figures (one JSON line each):

* ``cases_per_s_1_worker`` / ``cases_per_s_2_workers``: the same 24-case grid (manikins 5F and 50M
  x table heights 0.75-1.05 m x push 20/50/80 N), each run from scratch in a fresh run directory
  (worker start-up and problem building included, as a user pays them); ``speedup_2_over_1``,
  goal >= 1.7;
* ``sweep_200_wall_s``: ``environments/sweeps/a_lhs_200.yaml`` (200 Latin-hypercube samples of
  6 manikins x table height 0.70-1.10 m x push 20-80 N) with ``--workers`` (default 2), goal <= 120 s;
* what the time goes to: median solve time of a case that needs support and of one that does not,
  and the share of cases needing support (from the stored ``solve_time_s``), and the CPU time of the
  worker processes (``getrusage(RUSAGE_CHILDREN)``), which other users of a shared machine do not
  inflate: ``speedup_bound_from_cpu`` = 2 x CPU(1 worker) / CPU(2 workers) is the speed-up two free
  cores would give (below 2 only by the work the second worker repeats: start-up, problem builds).

Peer: none (no other DHM sweep tool on this machine); the ratio 1 -> 2 workers is the figure that
compares across machines. The machine is shared: the load average is printed before and after.

Run: ``.venv/bin/python benchmarks/bench_sweep.py [--workers 2] [--skip-200]``
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _common import figure, machine

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = ROOT / "environments" / "sweeps"

GRID_24 = {
    "name": "bench_grid_24",
    "base": "../a_reach_over_box.yaml",
    "dimensions": {"table_height_m": {"reference": 0.75,
                                      "moves": ["environment.table.offset_z_m", "task.target.offset_z_m"]}},
    "force_direction": [1, 0, 0],
    "factors": [{"name": "manikin", "values": ["5F", "50M"]},
                {"name": "table_height_m", "values": [0.75, 0.85, 0.95, 1.05]},
                {"name": "push_N", "set": "task.force.magnitude_N", "values": [20, 50, 80]}],
}


def _load() -> str:
    a, b, c = os.getloadavg()
    return f"{a:.2f} {b:.2f} {c:.2f}"


def _children_cpu() -> float:
    """CPU time [s] of the finished (joined) child processes so far: the workers of the local pool."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _breakdown(run_dir: Path) -> dict[str, float]:
    from dhm_posture.sweep.store import read_run

    _, rows = read_run(run_dir)
    sup = [r["solve_time_s"] for r in rows if r["support_needed"]]
    uns = [r["solve_time_s"] for r in rows if not r["support_needed"]]
    return {"median_supported_s": statistics.median(sup) if sup else float("nan"),
            "median_unsupported_s": statistics.median(uns) if uns else float("nan"),
            "share_supported": len(sup) / len(rows), "cpu_s": sum(r["solve_time_s"] for r in rows),
            "status": {s: sum(r["status"] == s for r in rows) for s in ("feasible", "infeasible", "error")}}


def main() -> None:
    from dhm_posture.sweep import load_sweep, parse_sweep, run_sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2, help="workers of the 200-case sweep (default 2)")
    ap.add_argument("--skip-200", action="store_true", help="only the 1- vs 2-worker figures")
    args = ap.parse_args()
    print("machine:", machine())
    print("load average before:", _load())
    spec = parse_sweep(GRID_24, source="bench_grid_24", base_dir=SWEEPS)
    rates = {}
    with tempfile.TemporaryDirectory() as tmp:
        cpu = {}
        for n in (1, 2):
            c0 = _children_cpu()
            s = run_sweep(spec, Path(tmp) / f"w{n}", workers=n, progress=False)
            cpu[n] = _children_cpu() - c0
            rates[n] = s.cases_per_s
            b = _breakdown(s.run_dir)
            print(f"  24 cases on {n} worker(s): {s.wall_time_s:.1f} s wall, worker CPU {cpu[n]:.1f} s, "
                  f"sum of case times {b['cpu_s']:.1f} s, "
                  f"median case {b['median_supported_s']:.2f} s with support / {b['median_unsupported_s']:.2f} s "
                  f"without ({100 * b['share_supported']:.0f} % need support), status {b['status']}; "
                  f"load {_load()}")
            figure("sweep", f"cases_per_s_{n}_worker{'s' if n > 1 else ''}", s.cases_per_s, "cases/s",
                   "-", "none")
        figure("sweep", "speedup_2_over_1", rates[2] / rates[1], "x", ">= 1.7", "none")
        # what 2 cores could give if the machine were not shared: 1-worker CPU over half the 2-worker CPU
        figure("sweep", "speedup_bound_from_cpu", 2 * cpu[1] / cpu[2], "x", ">= 1.7", "none")
        if not args.skip_200:
            spec200 = load_sweep(SWEEPS / "a_lhs_200.yaml")
            c0 = _children_cpu()
            s = run_sweep(spec200, Path(tmp) / "lhs200", workers=args.workers, progress=False)
            cpu200 = _children_cpu() - c0
            b = _breakdown(s.run_dir)
            print(f"  200 cases on {args.workers} workers: {s.wall_time_s:.1f} s wall ({s.cases_per_s:.2f} cases/s), "
                  f"worker CPU {cpu200:.1f} s, "
                  f"sum of case times {b['cpu_s']:.1f} s, median case {b['median_supported_s']:.2f} s with "
                  f"support / {b['median_unsupported_s']:.2f} s without ({100 * b['share_supported']:.0f} % need "
                  f"support), status {b['status']}; load {_load()}")
            figure("sweep", "sweep_200_wall_s", s.wall_time_s, "s", "<= 120", "none")
            figure("sweep", "sweep_200_cases_per_s", s.cases_per_s, "cases/s", ">= 1.67", "none")
            figure("sweep", "sweep_200_sum_case_s", b["cpu_s"], "s", "-", "none")
            figure("sweep", "sweep_200_worker_cpu_s", cpu200, "s", "<= 240 (2 cores x 120 s)", "none")
    print("load average after:", _load())


if __name__ == "__main__":
    main()
