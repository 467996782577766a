"""Contact sets solved in worker processes (issue 16 item 1): the same results as one after the other.

The fast tests check the assignment of jobs to workers and the worker pool on small functions; the
slow one solves the shipped scenarios (a)-(d) both ways (77 s measured at load ~3 on 2 cores, 4.6 min
at load 8-10).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from dhm_posture.solve.parallel import assign, map_grouped

ROOT = Path(__file__).resolve().parents[1]
#: the shipped scenarios that solve contact sets ((e) and (f) need no support: nothing runs in workers)
SCENARIOS = sorted((ROOT / "environments").glob("[a-d]_*.yaml"))


def test_assign_keeps_groups_together_and_balances() -> None:
    # 4 jobs of structure A, 4 of B, 2 workers: each worker gets one structure (one build each)
    groups = ["A", "B", "A", "B", "A", "B", "A", "B"]
    w = assign(groups, 2)
    assert sorted(map(len, w)) == [4, 4]
    assert all(len({groups[i] for i in ws}) == 1 for ws in w)
    # one big group is split when that ends sooner: 6 jobs of A on 2 workers (cost 1 + 3 each)
    w = assign(["A"] * 6, 2, build_cost=1.0)
    assert sorted(map(len, w)) == [3, 3]
    # ... but not when a build costs more than the jobs it saves
    assert assign(["A", "A", "B"], 2, build_cost=5.0) == [[0, 1], [2]]
    assert sorted(i for ws in assign(list("ABCDEFG"), 3) for i in ws) == list(range(7))
    with pytest.raises(ValueError, match="workers"):
        assign(["A"], 0)


def _square_and_pid(x: float) -> tuple[float, int]:
    return x * x, os.getpid()


def test_map_grouped_returns_in_order_from_other_processes() -> None:
    xs = [float(k) for k in range(8)]
    done = []
    out = map_grouped(_square_and_pid, xs, [k % 4 for k in range(8)], workers=2,
                      progress=lambda d, n: done.append((d, n)))
    assert [v for v, _ in out] == [x * x for x in xs]
    pids = {p for _, p in out}
    assert os.getpid() not in pids and len(pids) == 2
    # the jobs of one group ran in one worker (4 groups of 2 on 2 workers: balanced whole)
    for g in range(4):
        assert len({out[k][1] for k in range(g, 8, 4)}) == 1
    assert done[-1] == (8, 8) and len(done) == 8
    assert map_grouped(_square_and_pid, xs[:2], [0, 1], workers=1)[1] == (1.0, os.getpid())


def _fails(x: int) -> int:
    if x == 3:
        raise ValueError("job three is bad")
    return x


def test_map_grouped_reports_a_failing_job() -> None:
    with pytest.raises(RuntimeError, match="job 3 failed.*job three is bad"):
        map_grouped(_fails, list(range(5)), list(range(5)), workers=2)


def _optima(ps) -> list[tuple[str, str, list[str], float, np.ndarray]]:
    return [(a.id, a.result.status, a.supports, a.result.lambda_overall,
             np.array(list(a.result.joint_angles.values()))) for a in ps.alternatives + ps.rejected]


@pytest.mark.slow
@pytest.mark.parametrize("path", SCENARIOS, ids=[p.name[0] for p in SCENARIOS])
def test_parallel_contact_sets_give_the_sequential_optima(path: Path) -> None:
    from dhm_posture.environment.alternatives import find_postures
    from dhm_posture.scenario import load_scenario

    b = load_scenario(path).build()
    kw = dict(stance=b.stance, options=b.options, selection=b.selection)
    seq = _optima(find_postures(b.model, b.task, b.environment, **kw))
    par = _optima(find_postures(b.model, b.task, b.environment, workers=2, **kw))
    assert [x[:3] for x in par] == [x[:3] for x in seq]
    for (_, _, _, lam_s, q_s), (_, _, _, lam_p, q_p) in zip(seq, par, strict=True):
        assert abs(lam_p - lam_s) <= 1e-6 * max(1.0, abs(lam_s))
        assert float(np.max(np.abs(q_p - q_s))) <= 1e-4   # [rad]: the same optimum


def _sleep_then_pid(x: float) -> int:
    import time
    time.sleep(x)
    return os.getpid()


def test_ctrl_c_in_the_parent_ends_the_workers() -> None:
    """The workers ignore SIGINT (the parent handles it) and are ended when the parent stops waiting."""
    import signal
    import threading

    pids: list[int] = []
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    # Python's own handler even when the suite was started with SIGINT ignored (a background job)
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            map_grouped(_sleep_then_pid, [0.2, 0.2, 30.0, 30.0], ["a", "a", "b", "b"], workers=2,
                        progress=lambda d, n: pids.append(d))
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, old)
    import multiprocessing as mp
    assert not [p for p in mp.active_children() if p.is_alive()]


_INTERRUPT_AT_FORK = {"on": False}


def _interrupt_in_parent_after_fork() -> None:
    """An at-fork callback (as logging's): a Ctrl-C landing while it runs cannot raise there."""
    if _INTERRUPT_AT_FORK["on"]:
        _INTERRUPT_AT_FORK["on"] = False
        os.kill(os.getpid(), __import__("signal").SIGINT)
        sum(range(1000))   # byte codes: Python runs the SIGINT handler inside this callback


def test_ctrl_c_while_the_workers_start_is_not_lost() -> None:
    """A SIGINT handled inside an at-fork callback of the parent still ends the map (it was an
    unraisable KeyboardInterrupt and the parent waited 30 s for its workers)."""
    import multiprocessing as mp
    import signal
    import time

    os.register_at_fork(after_in_parent=_interrupt_in_parent_after_fork)
    _INTERRUPT_AT_FORK["on"] = True
    old = signal.signal(signal.SIGINT, signal.default_int_handler)   # also when started with SIGINT ignored
    t = time.perf_counter()
    try:
        with pytest.raises(KeyboardInterrupt):
            map_grouped(_sleep_then_pid, [30.0, 30.0], ["a", "b"], workers=2)
    finally:
        _INTERRUPT_AT_FORK["on"] = False
        signal.signal(signal.SIGINT, old)
    assert time.perf_counter() - t < 10.0
    assert not [p for p in mp.active_children() if p.is_alive()]


def test_default_starts_option_is_checked() -> None:
    from dhm_posture.environment.selection import SelectionError, SelectionOptions

    assert SelectionOptions().default_starts == "always"
    assert SelectionOptions(default_starts="if_needed").default_starts == "if_needed"
    with pytest.raises(SelectionError, match="default_starts"):
        SelectionOptions(default_starts="never")


def test_stage_nlps_equal_the_stacked_terms(male) -> None:
    """The stage NLPs (common subexpressions merged in one pass over all three stages, then the
    fixed variables substituted) evaluate to the terms' own objective and rows, stage by stage.

    The reference is the report's ``z1``-``z3`` and ``nlp_constraints``, both built from the terms
    before any merging; a stage given another stage's expressions differs by orders of magnitude.
    """
    import casadi as ca

    from dhm_posture.contact import PlanarRegion
    from dhm_posture.solve import SolverOptions, Stance, SupportContact, Target, Task
    from dhm_posture.solve import inputs
    from dhm_posture.solve.problem import STAGES, PostureProblem

    table = PlanarRegion.rectangle("table", [0.6, 0.3, 0.9], [0, 0, 1], [1, 0, 0], (0.6, 0.6))
    task = Task("r_palm", Target([0.65, -0.25, 1.1], z_axis=[1, 0, 0]), force=[50, 0, 0])
    stance, opts = Stance(), SolverOptions(jit=False, keep_out_slots=2)
    sup = inputs.all_supports(male, stance, [SupportContact("l_palm", table)])
    prob = PostureProblem(male, stance, task, sup, opts)
    rng = np.random.default_rng(3)
    for k in range(3):
        x, p = 0.3 * rng.standard_normal(prob.n_x), 0.3 * rng.standard_normal(prob.n_p)
        ref = prob.evaluate(x, p)
        for stage, z in zip(STAGES, ("z1", "z2", "z3"), strict=True):
            nlp, fr = prob.nlps[stage], prob.free[stage]
            f, g = ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]])(x[fr], np.r_[p, x[~fr]])
            g_ref = prob.nlp_constraints(stage, x, p)
            assert float(f) == pytest.approx(float(np.asarray(ref[z]).ravel()[0]), rel=1e-12, abs=1e-12)
            np.testing.assert_allclose(np.asarray(g).ravel(), g_ref, rtol=1e-12, atol=1e-12)
            assert g_ref.size == prob.g_bounds(stage)[0].size
