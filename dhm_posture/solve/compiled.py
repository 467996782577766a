"""IPOPT solvers whose NLP functions are compiled C, built once per machine and cached on disk.

CasADi evaluates SX functions in a virtual machine; the same functions generated as C and compiled
by the system compiler evaluate ~2-3x faster (the effort stage's Lagrangian Hessian: 1.3 -> 0.5 ms,
``gcc -O1``). Compiling the stage NLPs of one problem structure takes tens of seconds, so the
shared libraries are kept in a cache directory, named by a hash of what fixes the generated C
code (the NLP, the CasADi version; see :func:`_key`) and of the compiler command: the cost is paid
once per machine, later builds of the same structure (in any process) only hash the NLP and load
the libraries (~0.1 s).

Cache directory: ``$DHM_POSTURE_CACHE`` if set, else ``$XDG_CACHE_HOME/dhm_posture`` (default
``~/.cache/dhm_posture``), sub-folder ``nlp``. Compiler: ``$CC`` if set, else ``gcc``, else ``cc``.
Without a working compiler the callers fall back on the uncompiled solvers (with a warning).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import casadi as ca

from dhm_posture.errors import DhmPostureError

__all__ = ["CompileError", "cache_dir", "compile_nlpsols", "compiled_or_none", "find_compiler"]

#: the functions ``nlpsol`` loads from a compiled library (CasADi's ``generate_dependencies`` set)
_NLP_FUNCTIONS = ("nlp_f", "nlp_g", "nlp_grad", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
#: -O1: ~3x faster evaluation than CasADi's virtual machine; -O2 takes > 6x longer to compile
#: the effort stage (minutes, 2 GB) for no measured gain
DEFAULT_FLAGS: tuple[str, ...] = ("-O1",)
#: bump when the generated library's layout changes (invalidates the cache)
_FORMAT = "dhm_posture-nlp-1"


class CompileError(DhmPostureError, RuntimeError):
    """The C compiler failed or is missing (the caller falls back on the uncompiled solver)."""


def cache_dir() -> Path:
    """Folder of the compiled NLP libraries (created on demand)."""
    root = os.environ.get("DHM_POSTURE_CACHE")
    if root:
        base = Path(root)
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "dhm_posture"
    return base / "nlp"


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else ``gcc``, else ``cc`` on the PATH; ``None`` if none."""
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc)
    return shutil.which("gcc") or shutil.which("cc")


def _source(solver: ca.Function) -> str:
    """C code of the NLP functions of an ``nlpsol`` (IPOPT) solver."""
    cg = ca.CodeGenerator("dhm_posture_nlp", {"with_header": False})
    cg.add(solver.oracle())
    for name in _NLP_FUNCTIONS:
        cg.add(solver.get_function(name))
    return cg.dump()


def _key(solver: ca.Function, cmd: list[str]) -> str:
    """Cache key of a solver's compiled library.

    The generated C code is a function of the NLP (the solver's oracle: x, p -> f, g), the set of
    derivative functions and the CasADi version; hashing the serialised oracle instead of the C
    code gives the same key without generating megabytes of C (seconds) on every cache hit.
    """
    h = hashlib.sha256()
    for part in (_FORMAT, solver.oracle().serialize(), ",".join(_NLP_FUNCTIONS), " ".join(cmd), ca.__version__):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:24]


def compile_nlpsols(solvers: dict[str, ca.Function], options: dict[str, dict[str, Any]], *,
                    flags: Sequence[str] = DEFAULT_FLAGS, folder: Path | None = None) -> dict[str, ca.Function]:
    """Compiled equivalents of IPOPT ``nlpsol`` solvers (same NLP, same options).

    Libraries not yet in the cache are generated and compiled, in parallel (one compiler process
    per core).

    Args:
        solvers: name -> ``nlpsol`` built from an SX NLP with the IPOPT plugin.
        options: name -> the ``nlpsol`` options the solver was built with.
        flags: compiler flags (the library is keyed by them too).
        folder: cache folder (default :func:`cache_dir`).

    Returns:
        name -> a new ``nlpsol`` that evaluates the NLP functions from the compiled library.

    Raises:
        CompileError: no compiler, or it failed (its output is in the message).
    """
    cc = find_compiler()
    if cc is None:
        raise CompileError("no C compiler found (set CC or install gcc)")
    folder = folder or cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    cmd = [cc, "-fPIC", "-shared", *flags]
    todo: dict[str, tuple[Path, ca.Function]] = {}
    libs: dict[str, Path] = {}
    for name, solver in solvers.items():
        lib = folder / f"{name}_{_key(solver, cmd)}.so"
        libs[name] = lib
        if not lib.exists():
            todo[name] = (lib, solver)
    _build(todo, cmd, folder)
    return {name: ca.nlpsol(f"{name}_compiled", "ipopt", str(libs[name]), options[name]) for name in solvers}


def _build(todo: dict[str, tuple[Path, ca.Function]], cmd: list[str], folder: Path) -> None:
    """Compile the missing libraries, at most one process per core; atomic renames into the cache."""
    pending = list(todo.items())
    running: list[tuple[str, Path, Path, subprocess.Popen[bytes], Path]] = []
    n_par = max(1, os.cpu_count() or 1)
    errors: list[str] = []
    with tempfile.TemporaryDirectory(dir=folder, prefix=".build_") as tmp:
        while pending or running:
            while pending and len(running) < n_par:
                name, (lib, solver) = pending.pop(0)
                src = Path(tmp) / f"{name}.c"
                src.write_text(_source(solver))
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


def compiled_or_none(solvers: dict[str, ca.Function], options: dict[str, dict[str, Any]],
                     **kwargs: Any) -> dict[str, ca.Function] | None:
    """:func:`compile_nlpsols`, or ``None`` with a warning when compiling is not possible."""
    try:
        return compile_nlpsols(solvers, options, **kwargs)
    except (CompileError, OSError, RuntimeError) as exc:
        warnings.warn(f"options.jit: compiled NLP solvers unavailable ({exc}); using CasADi's evaluator",
                      RuntimeWarning, stacklevel=3)
        return None
