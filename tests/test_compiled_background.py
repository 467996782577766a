"""Background compilation of the stage NLPs (``SolverOptions(jit="auto")``, issue 16 item 2).

No real NLP of the manikin is compiled here (a minute or more): a small NLP goes through the
real compiler behind a deliberately slow wrapper, and the manikin's problem is shown to switch to
the libraries once they exist with a stand-in for the background build.
"""

from __future__ import annotations

import os
import stat
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import dhm_posture.solve.problem as problem_module
from dhm_posture.solve import PosturePredictor, SolverOptions, Target, Task
from dhm_posture.solve.compiled import BackgroundBuild, background_enabled, find_compiler, start_background_compile
from dhm_posture.solve.numeric import NumericFunctions

needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")

SLOW_S = 2.0


def _small_solver() -> tuple[dict[str, ca.Function], dict[str, dict]]:
    """Rosenbrock with a parameter and one constraint; its optimum is known analytically (1, 1)."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    nlp = {"x": x, "p": p, "f": (p[0] - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2, "g": x[0] + x[1]}
    opts = {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10}, "print_time": False}
    return {"rosen": ca.nlpsol("rosen", "ipopt", nlp, opts)}, {"rosen": opts}


@pytest.fixture
def slow_cc(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A compiler that waits SLOW_S seconds before running gcc; the cache in tmp_path."""
    real = find_compiler()
    script = tmp_path / "slow-cc"
    script.write_text(f"#!/bin/sh\nsleep {SLOW_S}\nexec {real} \"$@\"\n")
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("CC", str(script))
    monkeypatch.setenv("DHM_POSTURE_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("DHM_POSTURE_JIT", "auto")
    return tmp_path / "cache" / "nlp"


@needs_cc
@pytest.mark.parametrize("given", ["nlpsol", "nlp_function"])
def test_background_compile_returns_at_once_and_the_library_solves_the_same(slow_cc: Path, given: str) -> None:
    solvers, opts = _small_solver()
    t = time.perf_counter()
    nlps = solvers if given == "nlpsol" else {k: s.oracle() for k, s in solvers.items()}   # x, p -> f, g
    build = start_background_compile(nlps, opts)
    started = time.perf_counter() - t
    assert build is not None and build.process is not None
    assert started < 0.5 * SLOW_S           # never waits for the compiler
    assert not build.ready() and build.poll() is None
    assert build.wait(120.0), (slow_cc / "..").resolve()
    assert build.process.wait(30) == 0
    comp = build.poll()
    assert comp is not None and build.libs["rosen"].parent == slow_cc and build.libs["rosen"].exists()
    args = {"x0": [-1.2, 1.0], "p": [1.0], "lbg": -10, "ubg": 10}
    ref = np.asarray(solvers["rosen"](**args)["x"]).ravel()
    got = np.asarray(comp["rosen"](**args)["x"]).ravel()
    assert np.allclose(got, [1.0, 1.0], atol=1e-6)   # the analytic optimum
    assert np.allclose(got, ref, atol=1e-9)
    assert not list(slow_cc.glob("rosen_*.lock")) and not list(slow_cc.glob(".build_*"))   # cleaned up


@needs_cc
def test_a_library_being_compiled_is_not_compiled_twice(slow_cc: Path) -> None:
    solvers, opts = _small_solver()
    first = start_background_compile(solvers, opts)
    second = start_background_compile(solvers, opts)
    assert first is not None and first.process is not None
    assert second is not None and second.process is None   # the first one's lock is seen
    assert second.wait(120.0)
    first.process.wait(30)
    third = start_background_compile(solvers, opts)        # cached: ready at once, nothing started
    assert third is not None and third.process is None and third.ready()


def test_background_is_off_when_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DHM_POSTURE_JIT", "off")
    assert not background_enabled()
    monkeypatch.setenv("DHM_POSTURE_JIT", "auto")
    monkeypatch.setattr("dhm_posture.solve.compiled.find_compiler", lambda: None)
    assert not background_enabled()


class _StandIn(BackgroundBuild):
    """A background build that 'finishes' when told; its 'libraries' are counting wrappers."""

    def __init__(self, solvers: dict[str, ca.Function]) -> None:
        super().__init__({}, {})
        self.solvers, self.done, self.calls = dict(solvers), False, 0

    def ready(self) -> bool:
        return self.done

    def poll(self) -> dict | None:
        if not self.done:
            return None
        def wrap(s: ca.Function):
            def call(**kw):
                self.calls += 1
                return s(**kw)
            call.stats = s.stats
            return call
        return {k: wrap(s) for k, s in self.solvers.items()}


def test_problem_solves_uncompiled_then_uses_the_libraries(male, monkeypatch: pytest.MonkeyPatch) -> None:
    builds: list[_StandIn] = []

    def fake_start(nlps, options, **kw):   # the NLP functions x, p -> f, g: their solvers stand in for the libraries
        builds.append(_StandIn({k: ca.nlpsol(k, "ipopt", f, options[k]) for k, f in nlps.items()}))
        return builds[-1]

    monkeypatch.setattr(problem_module, "background_enabled", lambda: True)
    monkeypatch.setattr(problem_module, "start_background_compile", fake_start)
    pred = PosturePredictor(male)
    task = Task("r_palm", Target([0.45, -0.25, 1.05]))
    t = time.perf_counter()
    r1 = pred.predict(task, options=SolverOptions())       # jit="auto" is the default
    assert len(builds) == 1 and builds[0].calls == 0        # solved uncompiled, without waiting
    (prob,) = pred.problems
    assert not prob.compiled and prob.background is builds[0]
    builds[0].done = True                                  # the compiler has finished
    r2 = pred.predict(task, options=SolverOptions())
    assert builds[0].calls >= 2 and prob.compiled   # stages 2 and 3 (stage 1: the LM step)
    assert prob.background is None
    assert r1.feasible and r2.feasible
    assert abs(r1.lambda_overall - r2.lambda_overall) < 1e-9
    assert time.perf_counter() - t < 60


def test_jit_false_and_env_off_start_nothing(male, monkeypatch: pytest.MonkeyPatch) -> None:
    started = []
    monkeypatch.setattr(problem_module, "start_background_compile", lambda *a, **k: started.append(1))
    monkeypatch.setattr(problem_module, "background_enabled", lambda: True)
    pred = PosturePredictor(male)
    pred.predict(None, options=SolverOptions(jit=False, starts=1))
    assert not started
    monkeypatch.setattr(problem_module, "background_enabled", lambda: os.environ["DHM_POSTURE_JIT"] != "off")
    pred.predict(None, options=SolverOptions(starts=1))
    assert not started    # the suite's DHM_POSTURE_JIT=off


def test_jit_option_is_checked() -> None:
    from dhm_posture.solve.task import TaskDefinitionError
    with pytest.raises(TaskDefinitionError, match="options.jit"):
        SolverOptions(jit="yes")  # type: ignore[arg-type]


@needs_cc
def test_a_failing_compiler_is_not_retried(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bad = tmp_path / "bad-cc"
    bad.write_text("#!/bin/sh\necho 'no space left' >&2\nexit 1\n")
    bad.chmod(bad.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("CC", str(bad))
    monkeypatch.setenv("DHM_POSTURE_CACHE", str(tmp_path / "cache"))
    solvers, opts = _small_solver()
    build = start_background_compile(solvers, opts)
    assert build is not None and build.process is not None
    assert build.process.wait(60) != 0 and not build.ready()
    marker = build.libs["rosen"].with_suffix(".failed")
    assert "no space left" in marker.read_text()
    assert start_background_compile(solvers, opts) is None   # not started again: uncompiled solves


class _NlpsolCalls(list):
    """``casadi.nlpsol`` recording its calls: (name, whether it loaded a library or built a symbolic solver)."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        super().__init__()
        real = ca.nlpsol

        def nlpsol(name, plugin, nlp, *args):
            self.append((name, "library" if isinstance(nlp, str) else "symbolic"))
            return real(name, plugin, nlp, *args)
        monkeypatch.setattr(ca, "nlpsol", nlpsol)


def _reach_problem(male, options: SolverOptions):
    from dhm_posture.solve import Stance, inputs
    from dhm_posture.solve.problem import PostureProblem

    stance = Stance()
    task = Task("r_palm", Target([0.45, -0.25, 1.05]))
    return PostureProblem(male, stance, task, inputs.all_supports(male, stance, []), options)


@pytest.mark.parametrize("backend", ["ipopt", "sqp"])
def test_stage_solvers_are_built_on_first_use(male, monkeypatch: pytest.MonkeyPatch, backend: str) -> None:
    """No stage solver is built with the problem; each on its stage's first solve, once."""
    calls = _NlpsolCalls(monkeypatch)
    real_sqp = problem_module.SqpSolver

    def sqp(nlp, options, **kw):
        calls.append(("sqp", "symbolic"))
        return real_sqp(nlp, options, **kw)
    monkeypatch.setattr(problem_module, "SqpSolver", sqp)
    prob = _reach_problem(male, SolverOptions(jit=False, backend=backend))
    assert not calls
    effort = prob.stage_solver("effort")
    assert prob.stage_solver("effort") is effort
    assert calls == [("effort_ipopt" if backend == "ipopt" else "sqp", "symbolic")]
    prob.build_solvers()                     # before a fork: the other two, once
    prob.build_solvers()
    assert len(calls) == 3 and prob.stage_solver("effort") is effort


def test_a_prediction_builds_only_the_stage_solvers_it_uses(male, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = _NlpsolCalls(monkeypatch)
    pred = PosturePredictor(male)
    task = Task("r_palm", Target([0.45, -0.25, 1.05]))
    r = pred.predict(task, options=SolverOptions(jit=False))
    ipopt_ik = any(s.stage == "ik" and not s.return_status.startswith("LM_") for s in r.stages)
    assert r.feasible
    assert sorted(calls) == sorted([("stability_ipopt", "symbolic"), ("effort_ipopt", "symbolic")]
                                   + ([("ik_ipopt", "symbolic")] if ipopt_ik else []))
    again = pred.predict(task, options=SolverOptions(jit=False))
    assert len(calls) == 2 + ipopt_ik        # built once per problem
    assert again.lambda_overall == r.lambda_overall


def test_cached_libraries_are_loaded_without_a_symbolic_nlpsol(male, tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """``jit=True`` (and "auto") with every library in the cache: the problem loads three compiled
    solvers and builds no symbolic ``nlpsol``. The libraries here are stand-ins (compiling the
    manikin's NLPs takes minutes): the test is about which ``nlpsol`` calls the build makes."""
    import dhm_posture.solve.compiled as compiled

    monkeypatch.setenv("DHM_POSTURE_CACHE", str(tmp_path))
    monkeypatch.setattr(compiled, "compile_command", lambda flags=(): ["cc", "-shared"])
    monkeypatch.setattr(compiled, "_build", lambda todo, cmd, folder, **kw: [lib.touch() for lib, _ in todo.values()])
    loaded: list[str] = []
    monkeypatch.setattr(compiled, "load_nlpsol", lambda name, lib, options: loaded.append(name) or f"lib:{name}")
    # the numeric functions' library is not an nlpsol's (tests/test_numeric_compiled.py)
    monkeypatch.setattr(NumericFunctions, "start", lambda self, jit: None)
    prob = _reach_problem(male, SolverOptions(jit=True))           # fills the cache with the stand-ins
    assert prob.compiled and sorted(loaded) == sorted(problem_module.STAGES)
    libs = sorted(p.name for p in (tmp_path / "nlp").glob("*.so"))
    assert len(libs) == 3
    calls = _NlpsolCalls(monkeypatch)
    monkeypatch.setattr(compiled, "_build", lambda todo, *a, **k: todo and pytest.fail("the libraries are in the cache"))
    for jit in (True, "auto"):
        monkeypatch.setattr(problem_module, "background_enabled", lambda: True)
        prob = _reach_problem(male, SolverOptions(jit=jit))
        assert prob.compiled and prob.background is None and not calls
        assert prob.stage_solver("ik") == "lib:ik" and not calls
    assert sorted(p.name for p in (tmp_path / "nlp").glob("*.so")) == libs   # the same keys
