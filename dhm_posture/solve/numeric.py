"""The numeric functions of a problem outside its stage solvers: the report, the pipeline's checks
between stages and the stage-1 Levenberg-Marquardt residuals, evaluated through NumPy buffers.

With ``options.jit`` they are evaluated from one compiled library (:class:`~dhm_posture.solve.compiled.FunctionSet`,
cached as the stage libraries are), as the stage solvers are: CasADi's virtual machine takes
~40 us per call of the residuals and of the report, the compiled C ~4 us (the same operations in
the same order: the same numbers). The library is started once the problem has solved
:data:`COMPILE_AFTER` stages (its key costs ~40-60 ms, which a problem solved a few times would not
earn back): ``jit=True`` then loads it (compiled then if it is not cached, ~5 s), ``"auto"``
compiles it in a background process, the virtual machine evaluating them until it exists.
"""

from __future__ import annotations

import threading
import warnings
from collections.abc import Iterator, Mapping
from typing import Any

import casadi as ca
import numpy as np

from dhm_posture.model.functions import FastEvaluator
from dhm_posture.solve.compiled import (CompileError, FunctionBuild, FunctionSet, background_enabled,
                                        compile_functions, start_background_functions)

__all__ = ["COMPILE_AFTER", "NUMERIC_FUNCTIONS", "BufferedFunction", "NumericFunctions", "numeric_functions"]

#: the functions of a problem's numeric library (each ``x, p -> outputs``)
NUMERIC_FUNCTIONS = ("report", "lambda_overall", "stability_rows", "site_frames_dense", "ik_residual")
#: the version of :func:`numeric_functions` (bump it when what it builds changes)
NUMERIC_VERSION = "1"
#: the name of the numeric libraries in the cache (before their key)
NUMERIC_LIBRARY = "numeric"
#: the stage solves of a problem after which its numeric library is started (:meth:`NumericFunctions.request`):
#: starting it costs 40-60 ms (its key), which ~0.5 ms saved per solve repays in ~120 more; no structure
#: of the six shipped scenarios is solved this often (at most 28 stage solves), bench_solver's (b) one is
COMPILE_AFTER = 50


class BufferedFunction:
    """A CasADi Function of dense inputs and outputs evaluated into NumPy buffers
    (:class:`~dhm_posture.model.functions.FastEvaluator`: ~50 us instead of ~250 us of conversions
    per call of the report functions), one call at a time (a lock: the viewer solves in threads);
    returns copies of the outputs, shaped as the Function's."""

    def __init__(self, function: ca.Function) -> None:
        self._fast = FastEvaluator(function)
        self._lock = threading.Lock()

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        with self._lock:
            return [o.copy() for o in self._fast(*args)]

    def call_with_stats(self, *args: np.ndarray) -> tuple[list[np.ndarray], dict[str, Any]]:
        """The outputs and the Function's statistics of this call (an ``nlpsol``'s status, iterations)."""
        with self._lock:
            return [o.copy() for o in self._fast(*args)], self._fast.stats()


def numeric_functions(bundle: ca.Function) -> dict[str, ca.Function]:
    """The functions of :data:`NUMERIC_FUNCTIONS` from their bundle ``x, p -> outputs``, the outputs
    named ``<function>_<k>`` (:meth:`NumericFunctions.function_set`; the builder of the library)."""
    x, p = bundle.sx_in()
    groups: dict[str, list[ca.SX]] = {}
    for name, out in zip(bundle.name_out(), bundle.call([x, p]), strict=True):
        groups.setdefault(name.rpartition("_")[0], []).append(out)
    return {name: ca.Function(name, [x, p], outs) for name, outs in groups.items()}


class NumericFunctions:
    """The numeric functions of one problem (:data:`NUMERIC_FUNCTIONS`), uncompiled until a
    compiled library of them is loaded (:meth:`start`, :meth:`poll`).

    Attributes:
        uncompiled: name -> the CasADi (SX) Function.
        ik_residual: the stage-1 residuals, Jacobian and region rows through reused buffers
            (:class:`~dhm_posture.model.functions.FastEvaluator`: copy what is kept).
        compiled: whether the compiled library is used.
    """

    def __init__(self, functions: dict[str, ca.Function]) -> None:
        self.uncompiled = dict(functions)
        self.compiled = False
        self._build: FunctionBuild | None = None
        self._jit: bool | str | None = None   # requested, not started yet
        self._solves = 0
        self._lock = threading.Lock()
        self._use(self.uncompiled)

    def _use(self, functions: dict[str, ca.Function]) -> None:
        # one assignment each: a thread evaluating the old ones finishes on them
        self._buffered = {name: BufferedFunction(functions[name]) for name in NUMERIC_FUNCTIONS
                          if name != "ik_residual"}
        self.ik_residual = FastEvaluator(functions["ik_residual"])

    @property
    def build(self) -> FunctionBuild | None:
        """The library being compiled in the background (None: none)."""
        return self._build

    def __getitem__(self, name: str) -> BufferedFunction:
        """The buffered evaluator of function ``name`` (not ``"ik_residual"``: :attr:`ik_residual`)."""
        return self._buffered[name]

    def function_set(self) -> FunctionSet:
        """What compiles these functions into one library (keyed by their bundle)."""
        x, p = self.uncompiled["report"].sx_in()
        names, outs = [], []
        for name in NUMERIC_FUNCTIONS:
            f = self.uncompiled[name]
            vals = f.call([x, p])
            names += [f"{name}_{k}" for k in range(len(vals))]
            outs += vals
        bundle = ca.Function("numeric", [x, p], outs, ["x", "p"], names)
        return FunctionSet(name=NUMERIC_LIBRARY, key=bundle, builder=f"{__name__}:numeric_functions",
                           version=NUMERIC_VERSION, names=NUMERIC_FUNCTIONS)

    def request(self, jit: bool | str) -> None:
        """Use the compiled library with ``jit`` (``True`` or ``"auto"``, as the stage solvers) once the
        problem has solved :data:`COMPILE_AFTER` stages (:meth:`poll` counts them): a library's key
        costs ~40-60 ms to compute, its functions save ~0.5 ms per solve."""
        self._jit = jit

    def poll(self) -> None:
        """Count a stage solve; start the library after :data:`COMPILE_AFTER` of them (:meth:`request`),
        and use the one compiled in the background once it exists."""
        if self._jit is not None:
            with self._lock:   # the viewer solves in threads: one start
                self._solves += 1
                jit = self._jit if self._solves >= COMPILE_AFTER else None
                if jit is not None:
                    self._jit = None
            if jit is not None:
                self.start(jit)
        build = self._build
        if build is None or not build.ready():
            return
        self._build = None
        try:
            self._use(build.poll())
            self.compiled = True
        except RuntimeError as exc:   # the library does not load: stay uncompiled
            warnings.warn(f"compiled numeric functions not loaded ({exc})", RuntimeWarning, stacklevel=2)

    def start(self, jit: bool | str) -> None:
        """``jit=True``: load the compiled library now (compiled now if it is not cached); ``"auto"``:
        compile it in the background (:meth:`poll` loads it); a failure leaves them uncompiled."""
        try:
            if jit is True:
                fs = self.function_set()
                self._use(compile_functions(fs, _Built(fs.key)))
                self.compiled = True
            elif jit == "auto" and background_enabled():
                self._build = start_background_functions(self.function_set())
        except (CompileError, OSError, RuntimeError) as exc:
            warnings.warn(f"options.jit: compiled numeric functions unavailable ({exc}); using CasADi's evaluator",
                          RuntimeWarning, stacklevel=3)


class _Built(Mapping[str, ca.Function]):
    """:func:`numeric_functions` of a bundle, built on first use (a cached library needs none)."""

    def __init__(self, bundle: ca.Function) -> None:
        self._bundle = bundle
        self._functions: dict[str, ca.Function] | None = None

    def _all(self) -> dict[str, ca.Function]:
        if self._functions is None:
            self._functions = numeric_functions(self._bundle)
        return self._functions

    def __getitem__(self, name: str) -> ca.Function:
        return self._all()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(NUMERIC_FUNCTIONS)

    def __len__(self) -> int:
        return len(NUMERIC_FUNCTIONS)
