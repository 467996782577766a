"""Ergonomic assessment of predicted postures.

Joint effort and its levels (:mod:`.effort`), joint compressive forces and overloading torques
(Fortini et al.; :mod:`.compressive`), arm swivel angles (Khonasty et al.; :mod:`.swivel`), the OCRA
index (:mod:`.ocra`), RULA and REBA scores (:mod:`.rula`, :mod:`.reba`), exertion and reach
capability (:mod:`.capability`) and the HTML/JSON report (:mod:`.report`). Every function works on
a :class:`~dhm_posture.solve.result.PostureResult` or a time series (list) of them.
"""

from __future__ import annotations

from dhm_posture.assess._common import AssessmentError, level
from dhm_posture.assess.ocra import OcraMultipliers, OcraResult, OcraTask, ocra_from_time_series, ocra_index

__all__ = [
    "AssessmentError", "OcraMultipliers", "OcraResult", "OcraTask", "level", "ocra_from_time_series", "ocra_index",
]
