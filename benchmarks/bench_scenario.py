"""Benchmark: scenario (a) end to end — load the scenario and meshes, extract features, solve the
task without support, select supports and solve every contact set (collision-checked).

Each repetition runs in a fresh process (problem construction is part of the cost a user pays),
``--repeat`` times; the median is reported. Peer, in the same run: one three-stage solve of the
same task without support and without environment, also in a fresh process (so the ratio says
how many "plain solves" the whole chain costs). Goal: <= 5 s end to end.

Run: ``.venv/bin/python benchmarks/bench_scenario.py [--repeat 3]``
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from _common import figure, machine

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "environments" / "a_reach_over_box.yaml"

_CHAIN = """
import json, time
t0 = time.perf_counter()
from dhm_posture.scenario import load_scenario
from dhm_posture.environment.alternatives import find_postures
from dhm_posture.environment.extraction import extract_features
t_import = time.perf_counter() - t0
t = time.perf_counter()
b = load_scenario({path!r}).build()
t_load = time.perf_counter() - t
t = time.perf_counter()
features = extract_features(b.environment)
t_feat = time.perf_counter() - t
t = time.perf_counter()
ps = find_postures(b.model, b.task, b.environment, stance=b.stance, options=b.options,
                   selection=b.selection, features=features)
t_solve = time.perf_counter() - t
print(json.dumps({{"import": t_import, "load": t_load, "features": t_feat, "find_postures": t_solve,
                  "total": t_load + t_feat + t_solve, "n_alternatives": len(ps.alternatives),
                  "n_feasible": len(ps.feasible), "steps": ps.timings_s}}))
"""

_PEER = """
import json, time
from dhm_posture.scenario import load_scenario
from dhm_posture.solve import predict_posture
b = load_scenario({path!r}).build()
t = time.perf_counter()
r = predict_posture(b.model, b.task, stance=b.stance, options=b.options)
print(json.dumps({{"total": time.perf_counter() - t, "status": r.status}}))
"""


def _run(code: str) -> dict:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print("machine:", machine())
    chain, peer = [], []
    for _ in range(args.repeat):
        chain.append(_run(_CHAIN.format(path=str(SCENARIO))))
        peer.append(_run(_PEER.format(path=str(SCENARIO))))
        c = chain[-1]
        print(f"  chain: load {c['load']:.2f} s, features {c['features']:.2f} s, find_postures "
              f"{c['find_postures']:.2f} s ({c['n_feasible']}/{c['n_alternatives']} feasible; steps "
              + ", ".join(f"{k} {v:.2f}" for k, v in c["steps"].items()) + f")  |  peer {peer[-1]['total']:.2f} s")
    total = statistics.median(c["total"] for c in chain)
    p = statistics.median(x["total"] for x in peer)
    print(f"scenario (a) end to end: median {total:.2f} s; one plain solve {p:.2f} s; ratio {total / p:.1f}")
    figure("scenario", "scenario_a_end_to_end", total, "s", "<= 5", "one plain solve: see next figure")
    figure("scenario", "scenario_a_vs_one_plain_solve", total / p, "x", "", "predict_posture, same task, no support")


if __name__ == "__main__":
    main()
