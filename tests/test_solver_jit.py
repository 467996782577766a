"""Compiled (``SolverOptions(jit=True)``) stage solvers: same solutions, disk cache, clean fallback."""

from __future__ import annotations

import subprocess

import casadi as ca
import numpy as np
import pytest

from dhm_posture import HumanModel
from dhm_posture.solve import PosturePredictor, SolverOptions, Target, Task
from dhm_posture.solve import compiled as comp

pytestmark = pytest.mark.skipif(comp.find_compiler() is None, reason="no C compiler")

_OPTS = {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10}, "print_time": False, "error_on_fail": False}


def _nlp(a: float = 1.0) -> ca.Function:
    """Rosenbrock in 3 variables, parameter p shifts the valley, one nonlinear inequality."""
    x = ca.SX.sym("x", 3)
    p = ca.SX.sym("p")
    f = a * (x[1] - x[0] ** 2) ** 2 + (p - x[0]) ** 2 + (x[2] - x[1]) ** 2
    return ca.nlpsol("s", "ipopt", {"x": x, "p": p, "f": f, "g": ca.sumsqr(x)}, _OPTS)


def _solve(s: ca.Function, p: float) -> np.ndarray:
    return np.asarray(s(x0=[0.1, 0.2, 0.3], p=p, lbg=0, ubg=1.5)["x"]).ravel()


def test_compiled_solver_matches_and_is_cached(tmp_path, monkeypatch):
    s = _nlp()
    out = comp.compile_nlpsols({"demo": s}, {"demo": _OPTS}, folder=tmp_path)
    libs = sorted(tmp_path.glob("demo_*.so"))
    assert len(libs) == 1
    for p in (0.5, 2.0):
        x_ref, x_c = _solve(s, p), _solve(out["demo"], p)
        assert s.stats()["iter_count"] == out["demo"].stats()["iter_count"]
        np.testing.assert_allclose(x_c, x_ref, rtol=0, atol=1e-12)
    # the constraint x.x <= 1.5 is active for p = 2 (unconstrained optimum (2, 4, 4))
    assert abs(float(np.sum(_solve(s, 2.0) ** 2)) - 1.5) < 1e-7
    mtime = libs[0].stat().st_mtime_ns

    def no_compile(*a, **k):
        raise AssertionError("the cached library should be reused")

    monkeypatch.setattr(subprocess, "Popen", no_compile)
    again = comp.compile_nlpsols({"demo": _nlp()}, {"demo": _OPTS}, folder=tmp_path)
    assert libs[0].stat().st_mtime_ns == mtime
    np.testing.assert_allclose(_solve(again["demo"], 0.5), _solve(s, 0.5), atol=1e-12)


def test_cache_key_follows_the_code(tmp_path):
    comp.compile_nlpsols({"demo": _nlp(1.0)}, {"demo": _OPTS}, folder=tmp_path)
    comp.compile_nlpsols({"demo": _nlp(3.0)}, {"demo": _OPTS}, folder=tmp_path)
    assert len(list(tmp_path.glob("demo_*.so"))) == 2
    assert not list(tmp_path.glob(".build_*"))   # temporary build folders are removed


def test_cache_dir_from_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("DHM_POSTURE_CACHE", str(tmp_path / "c"))
    assert comp.cache_dir() == tmp_path / "c" / "nlp"
    monkeypatch.delenv("DHM_POSTURE_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert comp.cache_dir() == tmp_path / "x" / "dhm_posture" / "nlp"


def test_missing_or_failing_compiler(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    assert comp.find_compiler() is None
    with pytest.raises(comp.CompileError, match="no C compiler"):
        comp.compile_nlpsols({"demo": _nlp()}, {"demo": _OPTS}, folder=tmp_path)
    monkeypatch.setenv("CC", "false")   # a "compiler" that always fails
    with pytest.raises(comp.CompileError, match="failed"):
        comp.compile_nlpsols({"demo": _nlp()}, {"demo": _OPTS}, folder=tmp_path)
    with pytest.warns(RuntimeWarning, match="options.jit"):
        assert comp.compiled_or_none({"demo": _nlp()}, {"demo": _OPTS}, folder=tmp_path) is None
    assert not list(tmp_path.glob("*.so"))


def test_jit_without_compiler_falls_back_to_the_same_posture(tmp_path, monkeypatch):
    """A manikin problem with jit=True and no compiler: a warning, then the uncompiled solve."""
    model = HumanModel.from_percentile("male", 50)
    task = Task("r_palm", Target([0.45, -0.25, 1.1]))
    ref = PosturePredictor(model).predict(task, options=SolverOptions())
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("DHM_POSTURE_CACHE", str(tmp_path))
    pred = PosturePredictor(model)
    with pytest.warns(RuntimeWarning, match="compiled NLP solvers unavailable"):
        res = pred.predict(task, options=SolverOptions(jit=True))
    (prob,) = pred._problems.values()
    assert prob.compiled is False
    assert res.feasible and ref.feasible
    assert abs(res.lambda_overall - ref.lambda_overall) <= 1e-9 * ref.lambda_overall
    assert res.task_position_error_m <= 1e-3
