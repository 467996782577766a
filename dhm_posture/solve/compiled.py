"""IPOPT solvers whose NLP functions are compiled C, built once per machine and cached on disk.

CasADi evaluates SX functions in a virtual machine; the same functions generated as C and compiled
by the system compiler evaluate ~2-3x faster (the effort stage's Lagrangian Hessian: 1.3 -> 0.5 ms,
``gcc -O1``). Compiling the stage NLPs of one problem structure takes tens of seconds, so the
shared libraries are kept in a cache directory, named by a hash of what fixes the generated C
code (the NLP, the CasADi version; see :func:`_key`) and of the compiler command: the cost is paid
once per machine, later builds of the same structure (in any process) only hash the NLP function
``x, p -> f, g`` (:func:`nlp_function`) and load the libraries (~1-10 ms each): no symbolic
``nlpsol`` (whose derivatives take 0.1-1.5 s per stage to build) is built then.

Cache directory: ``$DHM_POSTURE_CACHE`` if set, else ``$XDG_CACHE_HOME/dhm_posture`` (default
``~/.cache/dhm_posture``), sub-folder ``nlp``. Compiler: ``$CC`` if set, else ``gcc``, else ``cc``.
Without a working compiler the callers fall back on the uncompiled solvers (with a warning).

Background compilation (``SolverOptions(jit="auto")``, the default): :func:`start_background_compile`
returns at once; the libraries not yet in the cache are compiled by a detached, low-priority
(``nice 19``) Python process (``python -m dhm_posture.solve.compiled JOB``) that writes each library
into the cache folder by an atomic rename. Meanwhile the problem solves uncompiled; the first solve
after the libraries exist loads and uses them (:meth:`BackgroundBuild.poll`). The background
processes of a machine compile one library at a time (a lock file, ``.compile.lock``), and a library
that another process is already compiling (``<library>.lock``, younger than :data:`PRUNE_MIN_AGE_S`)
is not compiled twice. ``$DHM_POSTURE_JIT=off`` turns background compilation off ("auto" then means
uncompiled; the test suite sets it).

Plain functions (:class:`FunctionSet`): the warm SQP of :mod:`~dhm_posture.solve.resolve` evaluates
its own functions (``fg``, ``derivs``, ``first``: :class:`~dhm_posture.solve.sqp.SqpSolver`), not an
``nlpsol``'s; :func:`compile_functions` and :func:`start_background_functions` put them in one
library of the same cache, compiled with the same command, keyed by the serialised function they
are built from (the NLP ``fg``), the builder, its version and the functions chosen; the background
process rebuilds them with the builder (``"module:function"``) from that function. Loaded with
``casadi.external``; the same values to the last bit on bench_resolve.

Size: a library is ~1-6 MB (one per stage and problem structure; every manikin and contact set is a
structure of its own). After each build the least recently used libraries are deleted until the
cache holds at most ``$DHM_POSTURE_CACHE_MAX_MB`` (default :data:`DEFAULT_CACHE_MAX_MB`); a library used or built in the last :data:`PRUNE_MIN_AGE_S` seconds is never deleted (another
process may be loading it). :func:`cache_info` and :func:`prune_cache` do the same on demand
(``dhm-posture cache [--prune] [--max-mb N]``).
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import importlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca

from dhm_posture.errors import DhmPostureError
from dhm_posture.solve.nlp_cache import (DEFAULT_CACHE_MAX_MB, PRUNE_MIN_AGE_S, CacheInfo, cache_dir, cache_info,
                                         cache_max_bytes, mark_used, prune_after_build, prune_cache)

__all__ = ["DEFAULT_CACHE_MAX_MB", "BackgroundBuild", "CacheInfo", "CompileError", "FunctionBuild", "FunctionSet",
           "background_enabled", "cache_dir", "cache_info", "cache_max_bytes", "compile_functions", "compile_nlpsols",
           "compiled_or_none", "find_compiler", "load_functions", "load_nlpsol", "nlp_function", "prune_cache",
           "start_background_compile", "start_background_functions"]

#: the functions ``nlpsol`` loads from a compiled library (CasADi's ``generate_dependencies`` set)
_NLP_FUNCTIONS = ("nlp_f", "nlp_g", "nlp_grad", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
#: -O1: ~3x faster evaluation than CasADi's virtual machine; -O2 takes > 6x longer to compile
#: the effort stage (minutes, 2 GB) for no measured gain
DEFAULT_FLAGS: tuple[str, ...] = ("-O1",)
#: bump when the generated library's layout or its key changes (invalidates the cache; 2: keyed by
#: the NLP function, not an ``nlpsol``'s oracle, the C generated from an ``nlpsol`` with default options)
_FORMAT = "dhm_posture-nlp-2"
#: the same for the libraries of plain functions (:class:`FunctionSet`)
_FORMAT_FUNCTIONS = "dhm_posture-functions-1"


class CompileError(DhmPostureError, RuntimeError):
    """The C compiler failed or is missing (the caller falls back on the uncompiled solver)."""


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else ``gcc``, else ``cc`` on the PATH; ``None`` if none."""
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc)
    return shutil.which("gcc") or shutil.which("cc")


def compile_command(flags: Sequence[str] = DEFAULT_FLAGS) -> list[str] | None:
    """The command that builds a shared library from generated C with ``flags`` (libraries are keyed
    by it), or ``None`` without a C compiler."""
    cc = find_compiler()
    return None if cc is None else [cc, "-fPIC", "-shared", *flags]


def nlp_function(nlp: dict[str, ca.SX]) -> ca.Function:
    """The NLP ``x, p -> f, g`` of an ``nlpsol`` problem dict, as the ``nlpsol`` would build it (its
    oracle): its serialisation keys the compiled library (:func:`_key`), and the background
    compiler builds the ``nlpsol`` from it; no derivative is computed here (cheap)."""
    return ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]], ["x", "p"], ["f", "g"])


def _oracle(nlp: ca.Function) -> ca.Function:
    """The NLP function ``x, p -> f, g`` of an NLP function or of an ``nlpsol`` (its oracle)."""
    return nlp.oracle() if nlp.is_a("Nlpsol", True) else nlp


def _source(nlp: ca.Function) -> str:
    """C code of the NLP functions of the IPOPT ``nlpsol`` of an NLP function ``x, p -> f, g`` (built
    here with default options: the generated functions do not depend on the solver's options, and
    the same NLP gives the same C in every process)."""
    solver = ca.nlpsol("dhm_posture_nlp", "ipopt", nlp, {})
    cg = ca.CodeGenerator("dhm_posture_nlp", {"with_header": False})
    cg.add(solver.oracle())
    for name in _NLP_FUNCTIONS:
        cg.add(solver.get_function(name))
    return cg.dump()


def _key(nlp: ca.Function, cmd: list[str]) -> str:
    """Cache key of the compiled library of an NLP function ``x, p -> f, g``.

    The generated C code is a function of the NLP, the set of derivative functions and the CasADi
    version; hashing the serialised NLP function instead of the C code gives the same key without
    building the ``nlpsol`` and generating megabytes of C (seconds) on every cache hit.
    """
    return _hash(_FORMAT, nlp.serialize(), ",".join(_NLP_FUNCTIONS), " ".join(cmd), ca.__version__)


def load_nlpsol(name: str, lib: Path, options: dict[str, Any]) -> ca.Function:
    """The IPOPT ``nlpsol`` that evaluates the NLP functions of a compiled library (~1-10 ms)."""
    mark_used(lib)
    return ca.nlpsol(f"{name}_compiled", "ipopt", str(lib), options)


def _hash(*parts: str) -> str:
    h = hashlib.sha256()
    for part in parts:
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:24]


def compile_nlpsols(nlps: dict[str, ca.Function], options: dict[str, dict[str, Any]], *,
                    flags: Sequence[str] = DEFAULT_FLAGS, folder: Path | None = None) -> dict[str, ca.Function]:
    """Compiled IPOPT ``nlpsol`` solvers of NLPs (a cache hit builds no symbolic ``nlpsol``).

    Libraries not yet in the cache are generated and compiled, in parallel (one compiler process
    per core).

    Args:
        nlps: name -> the NLP, an SX function ``x, p -> f, g`` (:func:`nlp_function`) or an IPOPT
            ``nlpsol`` built from one (its oracle is used).
        options: name -> the ``nlpsol`` options of the solver.
        flags: compiler flags (the library is keyed by them too).
        folder: cache folder (default :func:`cache_dir`).

    Returns:
        name -> a new ``nlpsol`` that evaluates the NLP functions from the compiled library.

    Raises:
        CompileError: no compiler, or it failed (its output is in the message).
    """
    cmd = compile_command(flags)
    if cmd is None:
        raise CompileError("no C compiler found (set CC or install gcc)")
    folder = folder or cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    todo: dict[str, tuple[Path, ca.Function]] = {}
    libs: dict[str, Path] = {}
    for name, nlp in nlps.items():
        oracle = _oracle(nlp)
        lib = folder / f"{name}_{_key(oracle, cmd)}.so"
        libs[name] = lib
        if not lib.exists():
            todo[name] = (lib, functools.partial(_source, oracle))
    _build(todo, cmd, folder)
    if todo:
        prune_after_build(folder)
    return {name: load_nlpsol(name, libs[name], options[name]) for name in nlps}


def _build(todo: dict[str, tuple[Path, Callable[[], str]]], cmd: list[str], folder: Path, *,
           n_par: int | None = None) -> None:
    """Compile the missing libraries (name -> the library and a function giving its C code), at
    most ``n_par`` processes (default one per core); atomic renames into the cache."""
    pending = list(todo.items())
    running: list[tuple[str, Path, Path, subprocess.Popen[bytes], Path]] = []
    n_par = n_par or max(1, os.cpu_count() or 1)
    errors: list[str] = []
    with tempfile.TemporaryDirectory(dir=folder, prefix=".build_") as tmp:
        while pending or running:
            while pending and len(running) < n_par:
                name, (lib, source) = pending.pop(0)
                src = Path(tmp) / f"{name}.c"
                src.write_text(source())
                out = Path(tmp) / f"{name}.so"
                proc = subprocess.Popen([*cmd, str(src), "-o", str(out)], stdout=subprocess.PIPE,
                                        stderr=subprocess.STDOUT)
                running.append((name, lib, out, proc, src))
            name, lib, out, proc, src = running.pop(0)
            log, _ = proc.communicate()
            if proc.returncode != 0 or not out.exists():
                errors.append(f"{name}: {' '.join(cmd)} failed ({proc.returncode}): {log.decode(errors='replace')[:500]}")
                continue
            os.replace(out, lib)   # atomic: another process may be building the same library
            src.unlink(missing_ok=True)
    if errors:
        raise CompileError("; ".join(errors))


def compiled_or_none(nlps: dict[str, ca.Function], options: dict[str, dict[str, Any]],
                     **kwargs: Any) -> dict[str, ca.Function] | None:
    """:func:`compile_nlpsols`, or ``None`` with a warning when compiling is not possible."""
    try:
        return compile_nlpsols(nlps, options, **kwargs)
    except (CompileError, OSError, RuntimeError) as exc:
        warnings.warn(f"options.jit: compiled NLP solvers unavailable ({exc}); using CasADi's evaluator",
                      RuntimeWarning, stacklevel=3)
        return None


# ---------------------------------------------------------------------------- background compilation
#: values of ``$DHM_POSTURE_JIT`` that turn background compilation off
_OFF = ("off", "0", "false", "no")


def background_enabled() -> bool:
    """Whether ``SolverOptions(jit="auto")`` compiles in the background: a C compiler is found and
    ``$DHM_POSTURE_JIT`` is not ``off``."""
    return os.environ.get("DHM_POSTURE_JIT", "auto").strip().lower() not in _OFF and find_compiler() is not None


def wait_until(ready: Callable[[], bool], timeout: float) -> bool:
    """Poll ``ready`` every 50 ms for up to ``timeout`` [s]; its last answer."""
    end = time.monotonic() + timeout
    while not ready():
        if time.monotonic() > end:
            return False
        time.sleep(0.05)
    return True


@dataclass
class BackgroundBuild:
    """Compiled libraries of a set of solvers that are (or are being) built in the background.

    Attributes:
        libs: solver name -> its library in the cache (it exists once compiled).
        options: solver name -> the ``nlpsol`` options to load it with.
        process: the background compiler process this process started (None: none was needed, or
            another process is compiling the libraries).
    """

    libs: dict[str, Path]
    options: dict[str, dict[str, Any]]
    process: subprocess.Popen[bytes] | None = None

    def ready(self) -> bool:
        """Whether every library is in the cache."""
        return all(lib.exists() for lib in self.libs.values())

    def poll(self) -> dict[str, ca.Function] | None:
        """The compiled solvers once every library exists (loaded on this call), else ``None``."""
        if not self.ready():
            return None
        return {name: load_nlpsol(name, lib, self.options[name]) for name, lib in self.libs.items()}

    def wait(self, timeout: float) -> bool:
        """Wait up to ``timeout`` [s] for the libraries; whether they are ready (for tests, benchmarks)."""
        return wait_until(self.ready, timeout)


def _take_lock(lock: Path) -> bool:
    """Create ``lock`` (a library being compiled); False if another process holds a fresh one."""
    try:
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        try:
            if time.time() - lock.stat().st_mtime <= PRUNE_MIN_AGE_S:
                return False
            lock.unlink()   # stale: its compiler was killed
        except FileNotFoundError:
            pass
        return _take_lock(lock)
    os.write(fd, str(os.getpid()).encode())
    os.close(fd)
    return True


def start_background_compile(nlps: dict[str, ca.Function], options: dict[str, dict[str, Any]], *,
                             flags: Sequence[str] = DEFAULT_FLAGS, folder: Path | None = None) -> BackgroundBuild | None:
    """Compile the NLPs' IPOPT functions in a detached process (which builds their ``nlpsol``s from
    the serialised NLP functions); returns at once.

    Args:
        nlps: name -> the NLP, an SX function ``x, p -> f, g`` (:func:`nlp_function`) or an IPOPT
            ``nlpsol`` built from one (its oracle is used).
        options: name -> the ``nlpsol`` options to load the compiled solver with.
        flags: compiler flags (the library is keyed by them too).
        folder: cache folder (default :func:`cache_dir`).

    Returns:
        The libraries to poll (:meth:`BackgroundBuild.poll`), or ``None`` without a compiler or
        when the cache folder cannot be written.
    """
    cmd = compile_command(flags)
    if cmd is None:
        return None
    folder = folder or cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        oracles = {name: _oracle(nlp) for name, nlp in nlps.items()}
        libs = {name: folder / f"{name}_{_key(o, cmd)}.so" for name, o in oracles.items()}
        if any(_failed_recently(lib) for lib in libs.values()):
            return None   # its compiler failed: not tried again for a while (the log is in the marker)
        todo = {name: lib for name, lib in libs.items() if not lib.exists() and _take_lock(lib.with_suffix(".lock"))}
        build = BackgroundBuild(libs, options)
        if todo:
            build.process = _spawn_job(cmd, folder, {name: (lib, oracles[name], {})
                                                     for name, lib in todo.items()})
    except OSError as exc:
        warnings.warn(f"compiled NLP solvers: background compilation not started ({exc})", RuntimeWarning,
                      stacklevel=3)
        return None
    return build


def _spawn_job(cmd: list[str], folder: Path, todo: dict[str, tuple[Path, ca.Function, dict[str, Any]]]
               ) -> subprocess.Popen[bytes]:
    """Start the background compiler on ``todo``: name -> (library, the function its C code follows
    from, ``{}`` for an NLP function ``x, p -> f, g`` or a :class:`FunctionSet`'s ``builder`` and ``names``)."""
    job_dir = Path(tempfile.mkdtemp(dir=folder, prefix=".build_"))
    jobs = []
    for name, (lib, source_fn, extra) in todo.items():
        oracle = job_dir / f"{name}.casadi"
        oracle.write_text(source_fn.serialize())
        jobs.append({"name": name, "oracle": str(oracle), "lib": str(lib), **extra})
    job = job_dir / "job.json"
    job.write_text(json.dumps({"cmd": cmd, "folder": str(folder), "jobs": jobs}))
    with open(job_dir / "log.txt", "wb") as log:
        return subprocess.Popen([sys.executable, "-m", "dhm_posture.solve.compiled", str(job)],
                                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)


#: a background compile that failed is not tried again for this long [s]
FAILED_RETRY_S = 86400.0


def _failed_marker(lib: Path) -> Path:
    return lib.with_suffix(".failed")


def _failed_recently(lib: Path) -> bool:
    try:
        return time.time() - _failed_marker(lib).stat().st_mtime < FAILED_RETRY_S
    except OSError:
        return False


def _job_source(job: dict[str, Any]) -> Callable[[], str]:
    """The C code of one library of a background job (see :func:`_spawn_job`)."""
    oracle = ca.Function.deserialize(Path(job["oracle"]).read_text())
    if job.get("builder"):
        built = _built_functions(job["builder"], oracle)
        return functools.partial(_functions_source, {name: built[name] for name in job["names"]})
    return functools.partial(_source, oracle)


def _run_job(job_file: Path) -> int:
    """The background compiler: the libraries of one job, one at a time, at the lowest priority."""
    job = json.loads(job_file.read_text())
    folder, cmd = Path(job["folder"]), list(job["cmd"])
    try:
        os.nice(19)
    except OSError:
        pass
    try:
        with open(folder / ".compile.lock", "a") as machine_lock:
            fcntl.flock(machine_lock, fcntl.LOCK_EX)   # one background compile at a time per machine
            todo = {}
            for j in job["jobs"]:
                lib = Path(j["lib"])
                if not lib.exists():
                    todo[j["name"]] = (lib, _job_source(j))
            try:
                _build(todo, cmd, folder, n_par=1)
            except CompileError as exc:
                for lib, _ in todo.values():
                    if not lib.exists():
                        _failed_marker(lib).write_text(str(exc))
                raise
        prune_after_build(folder)
    finally:   # a failed job's folder (its log) stays until pruning removes it
        for j in job["jobs"]:
            Path(j["lib"]).with_suffix(".lock").unlink(missing_ok=True)
    shutil.rmtree(job_file.parent, ignore_errors=True)
    return 0


# ---------------------------------------------------------------------------- libraries of plain functions
@dataclass(frozen=True, kw_only=True)
class FunctionSet:
    """Plain CasADi functions (not an ``nlpsol``'s) to evaluate from one compiled library, e.g. the
    warm SQP's (:meth:`~dhm_posture.solve.sqp.SqpSolver.function_set`).

    Attributes:
        name: the library's name (before its key).
        key: the function the others are built from (e.g. the NLP ``x, p -> f, g``); its
            serialisation keys the library, as an NLP function's does (:func:`_key`).
        builder: ``"module:function"`` that builds the functions from ``key`` (name -> Function);
            the background compiler imports it.
        version: the builder's version: bump it when what the builder computes changes.
        names: the builder's functions the library holds (the others are not compiled).
    """

    name: str
    key: ca.Function
    builder: str
    version: str
    names: tuple[str, ...]


def _functions_source(functions: dict[str, ca.Function]) -> str:
    cg = ca.CodeGenerator("dhm_posture_functions", {"with_header": False})
    for fn in functions.values():
        cg.add(fn)
    return cg.dump()


def _built_functions(builder: str, key: ca.Function) -> dict[str, ca.Function]:
    module, _, attr = builder.partition(":")
    return getattr(importlib.import_module(module), attr)(key)


def _functions_library(fs: FunctionSet, cmd: list[str], folder: Path) -> Path:
    key = _hash(_FORMAT_FUNCTIONS, fs.key.serialize(), fs.builder, fs.version, ",".join(fs.names), " ".join(cmd),
                ca.__version__)
    return folder / f"{fs.name}_{key}.so"


def load_functions(lib: Path, names: Sequence[str]) -> dict[str, ca.Function]:
    """The functions ``names`` of a compiled library (``casadi.external``)."""
    mark_used(lib)
    return {name: ca.external(name, str(lib)) for name in names}


def compile_functions(fs: FunctionSet, functions: dict[str, ca.Function], *, flags: Sequence[str] = DEFAULT_FLAGS,
                      folder: Path | None = None) -> dict[str, ca.Function]:
    """The compiled equivalents of ``fs.names`` of ``functions`` (``fs``'s builder applied to
    ``fs.key``), compiled now if the library is not in the cache.

    Raises:
        CompileError: no compiler, or it failed.
    """
    cmd = compile_command(flags)
    if cmd is None:
        raise CompileError("no C compiler found (set CC or install gcc)")
    folder = folder or cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    lib = _functions_library(fs, cmd, folder)
    if not lib.exists():
        chosen = {name: functions[name] for name in fs.names}
        _build({fs.name: (lib, functools.partial(_functions_source, chosen))}, cmd, folder)
        prune_after_build(folder)
    return load_functions(lib, fs.names)


@dataclass
class FunctionBuild:
    """The library of a :class:`FunctionSet` that is (or is being) compiled in the background.

    Attributes:
        lib: the library in the cache (it exists once compiled).
        names: the functions it holds.
        process: the background compiler this process started (None: none was needed, or another
            process is compiling it).
    """

    lib: Path
    names: tuple[str, ...]
    process: subprocess.Popen[bytes] | None = None

    def ready(self) -> bool:
        """Whether the library is in the cache."""
        return self.lib.exists()

    def poll(self) -> dict[str, ca.Function] | None:
        """The compiled functions once the library exists (loaded on this call), else ``None``."""
        return load_functions(self.lib, self.names) if self.ready() else None

    def wait(self, timeout: float) -> bool:
        """Wait up to ``timeout`` [s] for the library; whether it is ready (for tests, benchmarks)."""
        return wait_until(self.ready, timeout)


def start_background_functions(fs: FunctionSet, *, flags: Sequence[str] = DEFAULT_FLAGS,
                               folder: Path | None = None) -> FunctionBuild | None:
    """Compile ``fs``'s functions in a detached process, as :func:`start_background_compile` does
    for ``nlpsol`` solvers; returns at once.

    Returns:
        The library to poll, or ``None`` without a compiler, when the cache folder cannot be
        written or when its compiler failed recently.
    """
    cmd = compile_command(flags)
    if cmd is None:
        return None
    folder = folder or cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        lib = _functions_library(fs, cmd, folder)
        if _failed_recently(lib):
            return None
        build = FunctionBuild(lib, fs.names)
        if not lib.exists() and _take_lock(lib.with_suffix(".lock")):
            build.process = _spawn_job(cmd, folder, {fs.name: (lib, fs.key, {"builder": fs.builder,
                                                                                "names": list(fs.names)})})
    except OSError as exc:
        warnings.warn(f"compiled functions {fs.name}: background compilation not started ({exc})", RuntimeWarning,
                      stacklevel=3)
        return None
    return build


if __name__ == "__main__":
    sys.exit(_run_job(Path(sys.argv[1])))
