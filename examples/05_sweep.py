# /// script
# requires-python = ">=3.11"
# dependencies = ["dhm_posture"]
# ///
"""05 - A parametric what-if sweep: manikins x target heights x push forces, run on local processes.

Loads ``environments/sweeps/small_free_reach.yaml`` (3 manikins x 2 target heights x 2 forward
pushes = 12 cases of a free-space reach), runs it on a local process pool (one problem build per
manikin and worker, reused by the later cases), prints lambda_overall per case and the summary
table, and writes the sweep-report figures and page. Run it again with the same ``--out`` and the
finished cases are skipped (resume). Use ``--spec environments/sweeps/a_percentile_table_push.yaml``
for the 90-case sweep of scenario (a) (several minutes on two cores).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from dhm_posture.sweep import load_sweep, run_sweep
from dhm_posture.sweep.report import write_sweep_report
from dhm_posture.sweep.store import read_run
from dhm_posture.sweep.summary import factors_of, format_summary

SPEC = Path(__file__).resolve().parents[1] / "environments" / "sweeps" / "small_free_reach.yaml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", type=Path, default=SPEC, help="sweep spec (YAML)")
    parser.add_argument("--out", type=Path, default=None, help="parent folder of the run directory "
                                                               "(default: a temporary folder)")
    parser.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    parser.add_argument("--dask", default=None, help="run on Dask instead: tcp://HOST:PORT or local:N")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        spec = load_sweep(args.spec)
        print(f"{spec.name}: {spec.design.kind} of {', '.join(f.name for f in spec.factors)}")
        s = run_sweep(spec, out, workers=args.workers, dask=args.dask, progress=False)
        print(f"solved {s.n_solved} cases ({s.n_skipped} already done) in {s.wall_time_s:.1f} s on {s.runner}")
        meta, rows = read_run(s.run_dir)
        for r in rows:
            lam = "-" if r["lambda_overall"] is None else f"{r['lambda_overall']:.3f}"
            factors = ", ".join(f"{k}={v}" for k, v in r["factors"].items())
            print(f"{r['case_id']}  {factors:<50} {r['status']:<10} lambda_overall={lam}  "
                  f"most loaded: {r['max_joint']}  supports: {r['support_label'] or '-'}")
        print()
        print(format_summary(rows, factors_of(meta), report=spec.report.model_dump()))
        page = write_sweep_report(s.run_dir)
        print(f"\nreport: {page}" if args.out else "\n(report written to a temporary folder; pass --out to keep it)")


if __name__ == "__main__":
    main()
