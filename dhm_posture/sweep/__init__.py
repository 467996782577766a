"""Parametric what-if sweeps: a base scenario, factors, a design; local or Dask runners; SQLite storage.

``dhm-posture sweep SWEEP.yaml`` runs one (see :mod:`.spec` for the file format), ``dhm-posture
sweep-report RUN_DIR`` plots it. From Python::

    from dhm_posture.sweep import load_sweep, run_sweep
    summary = run_sweep(load_sweep("environments/sweeps/a_percentile_table_push.yaml"), "results/sweeps")

Modules: :mod:`.spec` (the YAML spec), :mod:`.cases` (case generation), :mod:`.worker` (one case in a
worker process), :mod:`.runner` (local pool and Dask, resume, progress), :mod:`.store` (SQLite and
posture files, CSV/Parquet export), :mod:`.summary` (terminal table), :mod:`.report` (plots, HTML).
"""

from __future__ import annotations

from dhm_posture.sweep.cases import Case, case_scenario, generate_cases
from dhm_posture.sweep.runner import SweepSummary, run_sweep
from dhm_posture.sweep.spec import Design, Dimension, Factor, SweepError, SweepSpec, load_sweep, parse_sweep
from dhm_posture.sweep.store import SweepStore
from dhm_posture.sweep.worker import CaseOutcome, CasePayload, run_case

__all__ = [
    "Case", "CaseOutcome", "CasePayload", "Design", "Dimension", "Factor", "SweepError", "SweepSpec", "SweepStore",
    "SweepSummary", "case_scenario", "generate_cases", "load_sweep", "parse_sweep", "run_case", "run_sweep",
]
