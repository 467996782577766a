"""Browser viewer of alternative postures (viser): :class:`PostureViewer`.

Used from Python::

    viewer = PostureViewer(load_results("results/a_reach_over_box"), scenario=built).start(8080)
    ...
    viewer.stop()

or from the command line: ``dhm-posture view SCENARIO_OR_RESULTS_DIR [--port 8080]``.

The names are imported on first use (PEP 562): ``dhm_posture.viewer._server`` (the quick start
of the command) is importable without the solver stack.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from dhm_posture.viewer._server import ViewerError

if TYPE_CHECKING:
    from dhm_posture.viewer._data import (
        ValidationSeries,
        WhatIf,
        alternative_label,
        apply_what_if,
        load_results,
        load_validation,
    )
    from dhm_posture.viewer.app import ARROW_M_PER_N, LAYERS, PostureViewer, SolveFunction

_LAZY: dict[str, str] = {
    **dict.fromkeys(("ValidationSeries", "WhatIf", "alternative_label", "apply_what_if", "load_results",
                     "load_validation"), "dhm_posture.viewer._data"),
    **dict.fromkeys(("ARROW_M_PER_N", "LAYERS", "PostureViewer", "SolveFunction"), "dhm_posture.viewer.app"),
}

__all__ = ["ARROW_M_PER_N", "LAYERS", "PostureViewer", "SolveFunction", "ValidationSeries", "ViewerError", "WhatIf",
           "alternative_label", "apply_what_if", "load_results", "load_validation"]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'dhm_posture.viewer' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
