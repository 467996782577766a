"""Independent solves in forked worker processes that keep the problems they build.

:func:`map_grouped` runs ``solve(job)`` for a list of jobs in ``workers`` processes forked from the
caller (so they start with everything the caller holds: the manikin, the environment, the problems
already built) and returns the results in the jobs' order. Jobs with the same *group* (the problem
structure they solve) go to the same worker where the load allows it, so that a structure is built
once per worker rather than once per job. Each worker solves its jobs one after the other and sends
each result back as soon as it has it.

Results do not depend on the number of workers: every job is solved exactly as in the caller (the
solves do not depend on what was solved before unless ``SolverOptions(warm_start=True)``).
Without ``fork`` (not Linux/macOS) or with one worker the jobs run in the calling process.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing as mp
import os
import signal
import queue as _queue
import threading
import traceback
from collections.abc import Callable, Hashable, Iterator, Sequence
from typing import Any, TypeVar

from dhm_posture.interrupts import sigint

__all__ = ["BUILD_COST", "assign", "default_workers", "map_grouped"]

J = TypeVar("J")
R = TypeVar("R")

#: cost of building a problem structure in a worker, in units of one solve (for the assignment)
BUILD_COST = 1.0

#: the function the forked workers run (set by :func:`map_grouped` just before forking)
_TARGET: Callable[[Any], Any] | None = None


def default_workers() -> int:
    """Worker processes to use: the cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def assign(groups: Sequence[Hashable], workers: int, *, build_cost: float = BUILD_COST) -> list[list[int]]:
    """Indices of the jobs for each worker.

    A job costs 1, and a worker pays ``build_cost`` once for every group it solves. Whole groups
    are placed first, the largest on the least loaded worker; then jobs of the most loaded worker's
    largest group move to the least loaded worker while that ends the work sooner. Returns one list
    per worker (empty lists dropped), each in job order.
    """
    if workers < 1:
        raise ValueError(f"workers={workers!r} must be >= 1")
    by_group: dict[Hashable, list[int]] = {}
    for i, g in enumerate(groups):
        by_group.setdefault(g, []).append(i)
    bins: list[dict[Hashable, list[int]]] = [{} for _ in range(workers)]

    def load(b: dict[Hashable, list[int]]) -> float:
        return sum(len(v) + build_cost for v in b.values())

    for g, idx in sorted(by_group.items(), key=lambda kv: -len(kv[1])):
        min(bins, key=load)[g] = list(idx)
    for _ in range(len(groups)):
        hi, lo = max(bins, key=load), min(bins, key=load)
        g = max(hi, key=lambda k: len(hi[k])) if hi else None
        if g is None or hi is lo or len(hi[g]) < 2:
            break
        extra = 0.0 if g in lo else build_cost
        best = min(range(1, len(hi[g])), key=lambda n: max(load(hi) - n, load(lo) + n + extra))
        if max(load(hi) - best, load(lo) + best + extra) >= load(hi):
            break
        lo.setdefault(g, []).extend(hi[g][-best:])
        del hi[g][-best:]
    return [sorted(i for v in b.values() for i in v) for b in bins if any(b.values())]


def _detach_from_terminal_signals() -> None:
    """In a worker: Ctrl-C is the parent's to handle (it ends the workers), and the worker dies
    with its parent (Linux ``PR_SET_PDEATHSIG``), so that no orphan goes on solving."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.set_wakeup_fd(-1)   # the parent's Ctrl-C watchdog pipe (dhm_posture.interrupts)
    except ValueError:   # not the main thread
        pass
    try:
        ctypes.CDLL(None).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


@contextlib.contextmanager
def _ctrl_c_held() -> Iterator[None]:
    """Context: a Ctrl-C is held while the workers are forked and raised when they all run.

    Python runs a SIGINT handler at the next byte code of the main thread, which may be an at-fork
    callback (:mod:`logging`'s); a KeyboardInterrupt raised there cannot propagate and was lost,
    the parent then waiting for its workers to end. Here the handler only records the signal; the
    previous handler is called for it afterwards (outside the main thread, or with SIGINT ignored,
    nothing changes).
    """
    old = signal.getsignal(signal.SIGINT)
    if old in (signal.SIG_IGN, None) or threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    with sigint(lambda signum, frame: held.append(signum)):
        yield
    if held:
        if not callable(old):   # SIG_DFL
            raise KeyboardInterrupt
        old(signal.SIGINT, None)   # Python's default handler raises KeyboardInterrupt


def _worker(jobs: list[tuple[int, Any]], queue: Any, parent: int) -> None:
    _detach_from_terminal_signals()
    assert _TARGET is not None
    for i, job in jobs:
        if os.getppid() != parent:
            return   # the parent is gone
        try:
            queue.put((i, True, _TARGET(job)))
        except Exception as exc:  # noqa: BLE001 - sent to the parent, which raises it
            queue.put((i, False, f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"))
            return


def map_grouped(solve: Callable[[J], R], jobs: Sequence[J], groups: Sequence[Hashable], *, workers: int,
                progress: Callable[[int, int], None] | None = None) -> list[R]:
    """``[solve(j) for j in jobs]``, in up to ``workers`` forked processes.

    Args:
        solve: the function of one job (runs in a worker; its result must pickle).
        jobs: the jobs (they reach the workers through the fork: no pickling).
        groups: a key per job; jobs of one key are kept on one worker where the load allows it.
        workers: processes to use (1: in this process).
        progress: called as ``progress(done, total)`` after each result.

    Raises:
        RuntimeError: a job raised in its worker (its traceback is in the message), or a worker died.
    """
    global _TARGET
    if len(groups) != len(jobs):
        raise ValueError("map_grouped: one group per job")
    n = len(jobs)
    if workers <= 1 or n <= 1 or "fork" not in mp.get_all_start_methods():
        out = []
        for k, j in enumerate(jobs):
            out.append(solve(j))
            if progress is not None:
                progress(k + 1, n)
        return out
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    procs: list[Any] = []
    results: dict[int, Any] = {}
    try:
        _TARGET = solve
        with _ctrl_c_held():
            for idx in assign(groups, workers):
                p = ctx.Process(target=_worker, args=([(i, jobs[i]) for i in idx], queue, os.getpid()), daemon=True)
                p.start()
                procs.append(p)
        _TARGET = None
        while len(results) < n:
            try:
                i, ok, value = queue.get(timeout=1.0)
            except _queue.Empty:
                if not any(p.is_alive() for p in procs) and queue.empty():
                    raise RuntimeError(f"map_grouped: a worker died after {len(results)} of {n} jobs") from None
                continue
            if not ok:
                raise RuntimeError(f"map_grouped: job {i} failed in its worker: {value}")
            results[i] = value
            if progress is not None:
                progress(len(results), n)
    finally:
        _TARGET = None
        for p in procs:
            if p.is_alive() and len(results) < n:
                p.terminate()
            p.join(timeout=5)
    return [results[i] for i in range(n)]
