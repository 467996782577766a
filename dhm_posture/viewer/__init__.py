"""Browser viewer of alternative postures (viser): :class:`PostureViewer`.

Used from Python::

    viewer = PostureViewer(load_results("results/a_reach_over_box"), scenario=built).start(8080)
    ...
    viewer.stop()

or from the command line: ``dhm-posture view SCENARIO_OR_RESULTS_DIR [--port 8080]``.
"""

from __future__ import annotations

from dhm_posture.viewer._data import (
    ValidationSeries,
    ViewerError,
    WhatIf,
    alternative_label,
    apply_what_if,
    load_results,
    load_validation,
)
from dhm_posture.viewer.app import ARROW_M_PER_N, LAYERS, PostureViewer, SolveFunction

__all__ = ["ARROW_M_PER_N", "LAYERS", "PostureViewer", "SolveFunction", "ValidationSeries", "ViewerError", "WhatIf",
           "alternative_label", "apply_what_if", "load_results", "load_validation"]
