"""The numeric functions of a problem (report, checks, stage-1 LM residuals) from a compiled library
(``options.jit``, :mod:`dhm_posture.solve.numeric`): the same numbers as CasADi's evaluator."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dhm_posture.solve import SolverOptions, Stance, Target, Task, inputs
from dhm_posture.solve.compiled import find_compiler
from dhm_posture.solve.ik import levenberg_marquardt_ik
from dhm_posture.solve.numeric import COMPILE_AFTER, NUMERIC_FUNCTIONS, NumericFunctions, numeric_functions
from dhm_posture.solve.problem import PostureProblem


def _same(a, b) -> bool:
    """Equal to the bit (NaN included)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def _points(prob: PostureProblem, inp: inputs.StageInputs, rng: np.random.Generator):
    """Points about a starting posture (and one far off, where some outputs are NaN)."""
    x0 = inputs.initial_point(prob.model, prob, Stance(), inp.supports, inp.starts[0])
    yield from ((x0 + 0.1 * rng.normal(size=prob.n_x), inp.p) for _ in range(3))
    yield rng.normal(size=prob.n_x), rng.normal(size=prob.n_p)


def _problem(male) -> tuple[PostureProblem, inputs.StageInputs]:
    stance = Stance()
    task = Task("r_palm", Target([0.45, -0.25, 1.05], z_axis=[1, 0, 0]))
    sup = inputs.all_supports(male, stance, [])
    prob = PostureProblem(male, stance, task, sup, SolverOptions(jit=False))
    return prob, inputs.stage_inputs(male, prob, stance, task, sup, SolverOptions(jit=False))


def test_the_bundle_rebuilds_the_functions(male) -> None:
    prob, inp = _problem(male)
    fs = prob.numeric.function_set()
    built = numeric_functions(fs.key)
    assert tuple(built) == NUMERIC_FUNCTIONS == fs.names
    for x, p in _points(prob, inp, np.random.default_rng(3)):
        for name in NUMERIC_FUNCTIONS:
            for a, b in zip(prob.numeric.uncompiled[name].call([x, p]), built[name].call([x, p]), strict=True):
                assert _same(a, b)


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_compiled_numeric_functions_give_the_same_numbers(male, tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DHM_POSTURE_CACHE", str(tmp_path))
    prob, inp = _problem(male)
    uncompiled = prob.numeric
    compiled = NumericFunctions(uncompiled.uncompiled)
    compiled.start(True)
    assert compiled.compiled and not uncompiled.compiled
    assert len(list((tmp_path / "nlp").glob("numeric_*.so"))) == 1
    for x, p in _points(prob, inp, np.random.default_rng(4)):
        for name in NUMERIC_FUNCTIONS[:-1]:
            for a, b in zip(uncompiled[name](x, p), compiled[name](x, p), strict=True):
                assert _same(a, b)
        for a, b in zip(uncompiled.ik_residual(x, p), compiled.ik_residual(x, p), strict=True):
            assert _same(a, b)
    # the stage-1 LM through either: the same point to the bit
    x0 = inputs.initial_point(male, prob, Stance(), inp.supports, inp.starts[0])
    lb, ub = inp.lbx.copy(), inp.ubx.copy()
    fixed = ~prob.free["ik"]
    lb[fixed], ub[fixed] = x0[fixed], x0[fixed]
    sols = []
    for nf in (uncompiled, compiled):
        prob.numeric = nf
        sols.append(levenberg_marquardt_ik(prob, x0, inp.p, lb, ub))
    assert sols[0] is not None and np.array_equal(sols[0].x, sols[1].x) and sols[0].iterations == sols[1].iterations
    again = NumericFunctions(uncompiled.uncompiled)
    again.start(True)   # loaded from the cache
    assert again.compiled and len(list((tmp_path / "nlp").glob("numeric_*.so"))) == 1


def test_the_library_is_requested_after_some_stage_solves(male, monkeypatch: pytest.MonkeyPatch) -> None:
    prob, _ = _problem(male)
    started: list[object] = []
    monkeypatch.setattr(NumericFunctions, "start", lambda self, jit: started.append(jit))
    prob.numeric.request("auto")
    for _ in range(COMPILE_AFTER - 1):
        prob.numeric.poll()
    assert not started
    prob.numeric.poll()
    prob.numeric.poll()
    assert started == ["auto"]


@pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
def test_background_library_from_the_builder(male, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``jit="auto"``: the library is compiled in another process from the bundle alone, then used."""
    monkeypatch.setenv("DHM_POSTURE_CACHE", str(tmp_path))
    monkeypatch.setenv("DHM_POSTURE_JIT", "auto")
    prob, inp = _problem(male)
    nf = NumericFunctions(prob.numeric.uncompiled)
    nf.start("auto")
    build = nf.build
    assert build is not None and build.process is not None and not nf.compiled
    assert build.wait(120.0) and build.process.wait(30) == 0
    nf.poll()
    assert nf.compiled
    for x, p in _points(prob, inp, np.random.default_rng(5)):
        for a, b in zip(prob.numeric.ik_residual(x, p), nf.ik_residual(x, p), strict=True):
            assert _same(a, b)
        for a, b in zip(prob.numeric["report"](x, p), nf["report"](x, p), strict=True):
            assert _same(a, b)
