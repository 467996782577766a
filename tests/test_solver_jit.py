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


def _nlp_dict(a: float = 1.0) -> dict[str, ca.SX]:
    """Rosenbrock in 3 variables, parameter p shifts the valley, one nonlinear inequality."""
    x = ca.SX.sym("x", 3)
    p = ca.SX.sym("p")
    f = a * (x[1] - x[0] ** 2) ** 2 + (p - x[0]) ** 2 + (x[2] - x[1]) ** 2
    return {"x": x, "p": p, "f": f, "g": ca.sumsqr(x)}


def _nlp(a: float = 1.0) -> ca.Function:
    return ca.nlpsol("s", "ipopt", _nlp_dict(a), _OPTS)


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


def test_nlp_function_key_and_a_cache_hit_without_a_symbolic_nlpsol(tmp_path, monkeypatch):
    """Libraries are keyed by the NLP function x, p -> f, g: an nlpsol of the same NLP (its oracle)
    has the same key, and a cache hit only loads the library (no symbolic nlpsol is built)."""
    s, nlp = _nlp(), comp.nlp_function(_nlp_dict())
    first = comp.compile_nlpsols({"demo": nlp}, {"demo": _OPTS}, folder=tmp_path)
    (lib,) = tmp_path.glob("demo_*.so")
    real, calls = ca.nlpsol, []
    monkeypatch.setattr(ca, "nlpsol", lambda name, plugin, arg, *a: calls.append(arg) or real(name, plugin, arg, *a))
    monkeypatch.setattr(subprocess, "Popen", lambda *a, **k: pytest.fail("the cached library should be reused"))
    again = comp.compile_nlpsols({"demo": nlp}, {"demo": _OPTS}, folder=tmp_path)
    assert calls == [str(lib)]
    comp.compile_nlpsols({"demo": s}, {"demo": _OPTS}, folder=tmp_path)   # the nlpsol: the same key
    assert list(tmp_path.glob("demo_*.so")) == [lib]
    for p in (0.5, 2.0):
        np.testing.assert_allclose(_solve(again["demo"], p), _solve(s, p), rtol=0, atol=1e-12)
        np.testing.assert_allclose(_solve(first["demo"], p), _solve(s, p), rtol=0, atol=1e-12)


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
    (prob,) = pred.problems
    assert prob.compiled is False
    assert res.feasible and ref.feasible
    assert abs(res.lambda_overall - ref.lambda_overall) <= 1e-9 * ref.lambda_overall
    assert res.task_position_error_m <= 1e-3


def _fake_lib(folder, name: str, size: int, used: float):
    """A cache entry of ``size`` bytes last used at ``used`` [s since the epoch]."""
    import os

    lib = folder / f"{name}.so"
    lib.write_bytes(b"\0" * size)
    os.utime(lib, (used, used))
    return lib


def test_prune_cache_deletes_the_least_recently_used_down_to_the_limit(tmp_path):
    now = 1_000_000.0
    day = 86400.0
    _fake_lib(tmp_path, "old", 400, now - 3 * day)
    _fake_lib(tmp_path, "mid", 300, now - 2 * day)
    _fake_lib(tmp_path, "new", 200, now - 1 * day)
    _fake_lib(tmp_path, "busy", 500, now - 60)          # used a minute ago: kept whatever the size
    stale = tmp_path / ".build_x"
    stale.mkdir()
    import os

    os.utime(stale, (now - day, now - day))
    assert comp.cache_info(tmp_path).total_bytes == 1400
    info = comp.prune_cache(800, folder=tmp_path, now=now)
    # 1400 -> delete old (1000), mid (700 <= 800): stop; busy and new stay
    assert sorted(p.name for p in tmp_path.glob("*.so")) == ["busy.so", "new.so"]
    assert set(info.removed) == {"old.so", "mid.so", ".build_x"} and info.freed_bytes == 700
    assert (info.n_libraries, info.total_bytes) == (2, 700)
    # a limit of 0 keeps only what was used in the last hour; None deletes nothing
    assert comp.prune_cache(None, folder=tmp_path, now=now).removed == []
    comp.prune_cache(0, folder=tmp_path, now=now)
    assert [p.name for p in tmp_path.glob("*.so")] == ["busy.so"]
    with pytest.raises(ValueError, match="max_bytes"):
        comp.prune_cache(-1, folder=tmp_path)


def test_cache_use_is_recorded_and_builds_prune(tmp_path, monkeypatch):
    """A cache hit marks the library as used (access time; the modification time stays the build's),
    and a build prunes the cache to $DHM_POSTURE_CACHE_MAX_MB."""
    import os

    comp.compile_nlpsols({"demo": _nlp(1.0)}, {"demo": _OPTS}, folder=tmp_path)
    (lib,) = tmp_path.glob("demo_*.so")
    os.utime(lib, (1_000.0, 2_000.0))                  # long unused
    comp.compile_nlpsols({"demo": _nlp(1.0)}, {"demo": _OPTS}, folder=tmp_path)   # a hit
    st = lib.stat()
    assert st.st_mtime == 2_000.0 and st.st_atime > 1e9
    old = _fake_lib(tmp_path, "old_entry", 10_000, 1_000.0)
    monkeypatch.setenv("DHM_POSTURE_CACHE_MAX_MB", "0.001")   # 1000 bytes
    comp.compile_nlpsols({"demo": _nlp(2.0)}, {"demo": _OPTS}, folder=tmp_path)   # a build
    assert not old.exists() and lib.exists() and len(list(tmp_path.glob("demo_*.so"))) == 2
    monkeypatch.setenv("DHM_POSTURE_CACHE_MAX_MB", "lots")
    with pytest.raises(comp.DhmPostureError, match="DHM_POSTURE_CACHE_MAX_MB"):
        comp.cache_max_bytes()
    with pytest.warns(RuntimeWarning, match="not pruned"):
        comp.compile_nlpsols({"demo": _nlp(4.0)}, {"demo": _OPTS}, folder=tmp_path)


def test_cache_command(tmp_path, monkeypatch, capsys):
    from dhm_posture.cli import main

    monkeypatch.setenv("DHM_POSTURE_CACHE", str(tmp_path))
    (tmp_path / "nlp").mkdir()
    _fake_lib(tmp_path / "nlp", "a", 3_000_000, 1_000.0)
    _fake_lib(tmp_path / "nlp", "b", 2_000_000, 2_000.0)
    assert main(["cache"]) == 0
    assert "2 libraries, 5.0 MB (limit 2000 MB)" in capsys.readouterr().out
    assert main(["cache", "--prune", "--max-mb", "2.5"]) == 0
    out = capsys.readouterr().out
    assert "removed 1 item(s), 3.0 MB" in out and "1 libraries, 2.0 MB (limit 2.5 MB)" in out
    assert main(["cache", "--prune", "--max-mb", "-3"]) == 2
    assert "--max-mb" in capsys.readouterr().err
