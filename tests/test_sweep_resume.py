"""Resume, integrity and failure handling of sweeps, on the cheap 12-case free-space sweep
(environments/sweeps/small_free_reach.yaml: one three-stage solve per case, no workstation):

* a sweep subprocess killed with SIGKILL after some cases finished, then resumed: no case lost or
  duplicated, results equal an uninterrupted run's;
* corrupt, truncated and missing posture files (and a left-over temporary file) are detected on
  resume and exactly those cases are solved again;
* failing and infeasible cases are recorded with their reasons and do not stop the sweep;
* the stored numbers agree with a direct solve of the case outside the sweep machinery;
* CSV export and the sweep-report figures and page.
"""

from __future__ import annotations

import csv
import hashlib
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dhm_posture.cli import main
from dhm_posture.environment.alternatives import find_postures
from dhm_posture.scenario import parse_scenario
from dhm_posture.sweep import case_scenario, generate_cases, load_sweep, parse_sweep, run_sweep
from dhm_posture.sweep.store import COMPARED_COLUMNS, read_run
from dhm_posture.sweep.worker import rounded

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = ROOT / "environments" / "sweeps"
SMALL = SWEEPS / "small_free_reach.yaml"
IDS = [f"c{i:05d}" for i in range(12)]


def compared(run_dir: Path) -> list[dict]:
    _, rows = read_run(run_dir)
    return [{c: r[c] for c in ("case_id", "idx", "case_key", "factors", *COMPARED_COLUMNS)} for r in rows]


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An uninterrupted run of the small sweep (2 local workers)."""
    s = run_sweep(load_sweep(SMALL), tmp_path_factory.mktemp("clean"), workers=2, progress=False)
    assert s.n_solved == 12 and s.status == {"feasible": 12}
    return s.run_dir


def test_stored_numbers_equal_a_direct_solve(clean: Path) -> None:
    spec = load_sweep(SMALL)
    case = generate_cases(spec)[5]                    # 50M, target at 0.9 m, 40 N push
    assert case.values == {"manikin": "50M", "target_height_m": 0.9, "push_N": 40}
    b = parse_scenario(case_scenario(spec, case), base_dir=spec.scenario.base_dir).build()
    assert b.task.target.position[2] == pytest.approx(0.9) and list(b.task.force) == [40.0, 0.0, 0.0]
    assert b.model.anthropometry.stature == pytest.approx(1.756, abs=0.002)
    ps = find_postures(b.model, b.task, b.environment, stance=b.stance, options=b.options, selection=b.selection)
    row = next(r for r in read_run(clean)[1] if r["case_id"] == case.id)
    assert row["status"] == ps.status == "feasible"
    best = ps.feasible[0].result
    assert row["lambda_overall"] == rounded(best.lambda_overall)
    assert row["fsr_margin_m"] == rounded(best.fsr_margin_m)
    assert row["support_needed"] == int(ps.support_needed)


def test_kill_and_resume(tmp_path: Path, clean: Path) -> None:
    spec = load_sweep(SMALL)
    run_dir = tmp_path / spec.run_name()
    db = run_dir / "sweep.sqlite"
    proc = subprocess.Popen([sys.executable, "-m", "dhm_posture.cli", "sweep", str(SMALL), "-o", str(tmp_path),
                             "--workers", "1", "--quiet"], start_new_session=True, cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    seen = 0
    try:
        deadline = time.monotonic() + 150
        while time.monotonic() < deadline and proc.poll() is None and seen < 3:
            if db.exists():
                try:
                    with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5) as c:
                        seen = c.execute("SELECT count(*) FROM cases").fetchone()[0]
                except sqlite3.OperationalError:
                    pass   # table not created yet
            time.sleep(0.02)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)   # the sweep and its worker processes (own session)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the sweep finished before it could be killed"
    _, rows = read_run(run_dir)
    k = len(rows)
    assert seen >= 3 and 3 <= k < 12
    assert [r["case_id"] for r in rows] == sorted(r["case_id"] for r in rows)
    s = run_sweep(spec, tmp_path, workers=2, progress=False)
    assert (s.n_skipped, s.n_solved, s.n_rerun) == (k, 12 - k, 0)
    got = compared(run_dir)
    assert [r["case_id"] for r in got] == IDS              # none lost, none duplicated
    assert got == compared(clean)
    assert sorted(p.name for p in (run_dir / "postures").iterdir()) == [f"{i}.json" for i in IDS]
    # a third run has nothing left to do
    s = run_sweep(spec, tmp_path, workers=1, progress=False)
    assert (s.n_skipped, s.n_solved) == (12, 0)


def test_corrupt_and_partial_posture_files_are_rerun(tmp_path: Path, clean: Path) -> None:
    run_dir = tmp_path / clean.name
    shutil.copytree(clean, run_dir)
    p = run_dir / "postures"
    data = (p / "c00003.json").read_bytes()
    (p / "c00003.json").write_bytes(data[: len(data) // 2])              # partially written
    data = bytearray((p / "c00005.json").read_bytes())
    data[100] = ord("7") if data[100] != ord("7") else ord("8")        # silently corrupted, same size
    (p / "c00005.json").write_bytes(bytes(data))
    (p / "c00007.json").unlink()                                         # lost
    (p / ".c00008.json.tmp-999").write_bytes(b"{")                       # left by a kill during a write
    s = run_sweep(load_sweep(SMALL), tmp_path, workers=1, progress=False)
    assert (s.n_rerun, s.n_solved, s.n_skipped) == (3, 3, 9)
    assert compared(run_dir) == compared(clean)
    _, rows = read_run(run_dir)
    for r in rows:
        assert hashlib.sha256((run_dir / r["posture_file"]).read_bytes()).hexdigest() == r["posture_sha256"]
    assert not list(p.glob(".*"))


def test_failed_and_infeasible_cases_are_recorded(tmp_path: Path) -> None:
    data = {
        "name": "fails", "base": "free_reach.yaml",
        "factors": [{"name": "stature", "set": "manikin.stature_m", "values": [1.75]},
                    {"name": "mass", "set": "manikin.mass_kg", "values": [75]},
                    {"name": "dx", "set": "task.target.offset_x_m", "values": [0.0]}],
        "design": {"kind": "list", "cases": [
            {"stature": 3.5, "mass": 75, "dx": 0.0},     # no such manikin: fails when built
            {"stature": 1.75, "mass": 75, "dx": 1.5},    # target 2 m ahead: infeasible
            {"stature": 1.75, "mass": 75, "dx": 0.0}]},  # fine
    }
    spec = parse_sweep(data, source="fails.yaml", base_dir=SWEEPS)
    s = run_sweep(spec, tmp_path, workers=1, progress=False)
    assert s.n_solved == 3 and s.status == {"error": 1, "infeasible": 1, "feasible": 1}
    _, rows = read_run(s.run_dir)
    err, inf, ok = rows
    assert err["status"] == "error" and "stature" in err["reason"] and err["posture_file"] is None
    assert inf["status"] == "infeasible" and inf["reason"].startswith("no feasible posture")
    assert inf["lambda_overall"] is None and inf["posture_file"] is not None
    assert ok["status"] == "feasible" and ok["lambda_overall"] > 0
    s = run_sweep(spec, tmp_path, workers=1, progress=False)
    assert (s.n_skipped, s.n_solved) == (3, 0)            # failures are finished cases...
    s = run_sweep(spec, tmp_path, workers=1, progress=False, retry_errors=True)
    assert (s.n_skipped, s.n_solved) == (2, 1)            # ...unless asked to retry them


def test_csv_export_and_report(tmp_path: Path, clean: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _, rows = read_run(clean)
    with open(clean / "results.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert [t["case_id"] for t in table] == IDS
    for t, r in zip(table, rows, strict=True):
        assert t["f_manikin"] == r["f_manikin"] and float(t["f_push_N"]) == r["f_push_N"]
        assert float(t["lambda_overall"]) == r["lambda_overall"]
        assert float(t["lambda_r_shoulder"]) == r["lambda_joint"]["r_shoulder"]
    out = tmp_path / "report"
    assert main(["sweep-report", str(clean), "-o", str(out)]) == 0
    for name in ("lambda_overall.png", "support_share.png", "supports.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    page = (out / "sweep_report.html").read_text()
    assert all(i in page for i in IDS) and "lambda_overall.png" in page and "postures/c00000.json" in page
    assert main(["sweep-report", str(tmp_path / "nothing")]) == 2
    assert "sweep.sqlite" in capsys.readouterr().err
