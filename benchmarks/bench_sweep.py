"""Benchmark: sweeps of scenario (a) (environments/a_reach_over_box.yaml) on local worker processes.

Figures (one JSON line each):

* ``cases_per_s_1_worker`` / ``cases_per_s_2_workers`` and ``speedup_2_over_1`` (goal >= 1.7):
  ``environments/sweeps/a_percentile_table_push.yaml`` (90 cases: 6 manikins x 5 table heights x
  3 push forces), each run from scratch in a fresh run directory (worker start-up and problem
  builds included, as a user pays them), in ``--rounds`` rounds (default 3) of one 1-worker and one
  2-worker run, the order alternating between rounds so that a drift of the machine's speed does
  not favour one side; the figures are the medians over the rounds;
* ``sweep_200_wall_s`` (goal <= 120 s): ``environments/sweeps/a_lhs_200.yaml`` (200 Latin-hypercube
  samples of 6 manikins x table height 0.70-1.10 m x push 20-80 N) on ``--workers`` (default 2);
* what limits the speed-up, from the CPU time of the worker processes (``getrusage(RUSAGE_CHILDREN)``):
  ``pool_efficiency_2_workers`` = CPU(2 workers) / (2 x wall): how busy the runner keeps the two
  workers (start-up, load balance, the parent's share); ``cpu_inflation_2_workers`` = CPU(2 workers)
  / CPU(1 worker) for the same 90 cases: > 1 where the same work costs more CPU when both vCPUs run
  (the cases and their solver iterations are identical, so this is the machine, plus the problems a
  second worker builds again); ``speedup_bound_from_cpu`` = 2 / cpu_inflation; and the share of
  the two vCPUs' time the hypervisor gave to other machines while we ran (``steal`` in
  ``/proc/stat``: ``steal_share_1_worker`` / ``steal_share_2_workers``). The speed-up is about
  pool_efficiency(2) / pool_efficiency(1) x speedup_bound_from_cpu, less the time stolen.

Peer: the machine itself. ``reference_speedup`` is the 1 -> 2 process speed-up of a CPU-bound
pure-Python loop started the same way (spawned processes, same total work), measured in each round
next to the sweeps; ``speedup_vs_reference`` = speedup_2_over_1 / reference_speedup is the share of
what this machine gives two processes at that moment that the sweep runner turns into cases.

Run: ``.venv/bin/python benchmarks/bench_sweep.py [--rounds 3] [--workers 2] [--skip-200]``
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import resource
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Self

sys.path.insert(0, str(Path(__file__).parent))
from _common import figure, machine

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = ROOT / "environments" / "sweeps"
SPEEDUP_SWEEP = SWEEPS / "a_percentile_table_push.yaml"
SWEEP_200 = SWEEPS / "a_lhs_200.yaml"
#: iterations of the reference loop per process (~4 s on this machine)
REFERENCE_ITERATIONS = 25_000_000


def _load() -> str:
    a, b, c = os.getloadavg()
    return f"{a:.2f} {b:.2f} {c:.2f}"


def _proc_stat() -> list[int]:
    """The aggregate ``cpu`` line of /proc/stat (user nice system idle iowait irq softirq steal ...)."""
    with open("/proc/stat") as fh:
        return [int(x) for x in fh.readline().split()[1:]]


@dataclass
class Window:
    """Wall time, CPU time of finished child processes and the hypervisor's steal over a block."""

    wall_s: float = 0.0
    children_cpu_s: float = 0.0
    steal_s: float = 0.0

    def __enter__(self) -> Self:
        self._t = time.perf_counter()
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        self._c = r.ru_utime + r.ru_stime
        self._s = _proc_stat()
        return self

    def __exit__(self, *exc: object) -> None:
        self.wall_s = time.perf_counter() - self._t
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        self.children_cpu_s = r.ru_utime + r.ru_stime - self._c
        ticks = os.sysconf("SC_CLK_TCK")
        self.steal_s = (_proc_stat()[7] - self._s[7]) / ticks

    def steal_share(self, cores: int = 2) -> float:
        """Share of the ``cores`` vCPUs' time taken by the hypervisor [-]."""
        return self.steal_s / (cores * self.wall_s) if self.wall_s > 0 else float("nan")


def _spin(n: int) -> int:
    s = 0
    for i in range(n):
        s += i * i % 7
    return s


def reference_speedup() -> tuple[float, float, float]:
    """(1-process wall, 2-process wall for twice the work, speed-up) of a CPU-bound Python loop."""
    ctx = multiprocessing.get_context("spawn")
    walls = {}
    for n in (1, 2):
        with ctx.Pool(n) as pool:
            pool.map(_spin, [1000] * n)                    # start-up, not timed
            t = time.perf_counter()
            pool.map(_spin, [REFERENCE_ITERATIONS] * n, chunksize=1)
            walls[n] = time.perf_counter() - t
    return walls[1], walls[2], 2 * walls[1] / walls[2]


def _breakdown(run_dir: Path) -> dict[str, object]:
    from dhm_posture.sweep.store import read_run

    _, rows = read_run(run_dir)
    sup = [r["solve_time_s"] for r in rows if r["support_needed"]]
    uns = [r["solve_time_s"] for r in rows if not r["support_needed"]]
    return {"median_supported_s": statistics.median(sup) if sup else float("nan"),
            "median_unsupported_s": statistics.median(uns) if uns else float("nan"),
            "share_supported": len(sup) / len(rows), "sum_case_s": sum(r["solve_time_s"] for r in rows),
            "status": {s: sum(r["status"] == s for r in rows) for s in ("feasible", "infeasible", "error")}}


def _run(spec: object, out: Path, n: int) -> tuple[object, Window]:
    from dhm_posture.sweep import run_sweep

    with Window() as w:
        s = run_sweep(spec, out, workers=n, progress=False)  # type: ignore[arg-type]
    b = _breakdown(s.run_dir)
    print(f"  {s.n_solved} cases on {n} worker(s): {s.wall_time_s:.1f} s wall ({s.cases_per_s:.3f} cases/s), "
          f"worker CPU {w.children_cpu_s:.1f} s, sum of case times {b['sum_case_s']:.1f} s, median case "
          f"{b['median_supported_s']:.2f} s with support / {b['median_unsupported_s']:.2f} s without "
          f"({100 * b['share_supported']:.0f} % need support), status {b['status']}; hypervisor steal "
          f"{w.steal_s:.1f} s ({100 * w.steal_share():.1f} % of 2 vCPUs); load {_load()}", flush=True)
    return s, w


def main() -> None:
    from dhm_posture.sweep import load_sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3, help="rounds of 1- and 2-worker runs (default 3)")
    ap.add_argument("--workers", type=int, default=2, help="workers of the 200-case sweep (default 2)")
    ap.add_argument("--skip-200", action="store_true", help="only the 1- vs 2-worker figures")
    args = ap.parse_args()
    print("machine:", machine())
    print("load average before:", _load())
    spec = load_sweep(SPEEDUP_SWEEP)
    rates: dict[int, list[float]] = {1: [], 2: []}
    cpu: dict[int, list[float]] = {1: [], 2: []}
    steal: dict[int, list[float]] = {1: [], 2: []}
    eff: dict[int, list[float]] = {1: [], 2: []}
    ratios, refs = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.rounds):
            order = (1, 2) if k % 2 == 0 else (2, 1)
            r1, r2, ref = reference_speedup()
            refs.append(ref)
            print(f"round {k + 1}: reference loop 1 process {r1:.2f} s, 2 processes (twice the work) {r2:.2f} s: "
                  f"speed-up {ref:.2f}", flush=True)
            got = {}
            for n in order:
                s, w = _run(spec, Path(tmp) / f"r{k}-w{n}", n)
                got[n] = s.cases_per_s  # type: ignore[attr-defined]
                rates[n].append(got[n])
                cpu[n].append(w.children_cpu_s)
                steal[n].append(w.steal_share())
                eff[n].append(w.children_cpu_s / (n * s.wall_time_s))  # type: ignore[attr-defined]
            ratios.append(got[2] / got[1])
            print(f"round {k + 1}: speed-up {ratios[-1]:.3f} (order {order})", flush=True)
        med = statistics.median
        figure("sweep", "cases_per_s_1_worker", med(rates[1]), "cases/s", "-", "none")
        figure("sweep", "cases_per_s_2_workers", med(rates[2]), "cases/s", "-", "none")
        figure("sweep", "speedup_2_over_1", med(ratios), "x", ">= 1.7", "none")
        figure("sweep", "speedup_bound_from_cpu", med([2 * a / b for a, b in zip(cpu[1], cpu[2])]), "x", "-", "none")
        figure("sweep", "cpu_inflation_2_workers", med([b / a for a, b in zip(cpu[1], cpu[2])]), "x", "-", "none")
        figure("sweep", "pool_efficiency_1_worker", med(eff[1]), "-", "-", "none")
        figure("sweep", "pool_efficiency_2_workers", med(eff[2]), "-", "-", "none")
        figure("sweep", "steal_share_1_worker", 100 * med(steal[1]), "%", "-", "none")
        figure("sweep", "steal_share_2_workers", 100 * med(steal[2]), "%", "-", "none")
        figure("sweep", "reference_speedup", med(refs), "x", "-", "pure-Python loop, 1 -> 2 spawned processes")
        figure("sweep", "speedup_vs_reference", med(ratios) / med(refs), "x", "-",
               "pure-Python loop, 1 -> 2 spawned processes")
        if not args.skip_200:
            s, w = _run(load_sweep(SWEEP_200), Path(tmp) / "lhs200", args.workers)
            b = _breakdown(s.run_dir)  # type: ignore[attr-defined]
            figure("sweep", "sweep_200_wall_s", s.wall_time_s, "s", "<= 120", "none")  # type: ignore[attr-defined]
            figure("sweep", "sweep_200_cases_per_s", s.cases_per_s, "cases/s", ">= 1.67", "none")  # type: ignore[attr-defined]
            figure("sweep", "sweep_200_sum_case_s", float(b["sum_case_s"]), "s", "-", "none")  # type: ignore[arg-type]
            figure("sweep", "sweep_200_worker_cpu_s", w.children_cpu_s, "s", "<= 240 (2 cores x 120 s)", "none")
            figure("sweep", "sweep_200_steal_share", 100 * w.steal_share(), "%", "-", "none")
    print("load average after:", _load())


if __name__ == "__main__":
    main()
