"""dhm_posture: supported-posture prediction for digital human models in CAD workstations.

The names below are imported on first use (PEP 562), so that ``import dhm_posture`` and the
command line stay quick (CasADi, SciPy and trimesh load only when a solver or mesh is needed).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from dhm_posture._lazy import lazy_names
from dhm_posture.errors import (
    AnthropometryError,
    DhmPostureError,
    ModelDefinitionError,
    PostureError,
    UnknownJoint,
    UnknownName,
    UnknownSegment,
    UnknownSite,
)

if TYPE_CHECKING:
    from dhm_posture.model import Anthropometry, HumanModel, Posture
    from dhm_posture.solve import (
        PosturePredictor,
        PostureResult,
        SolverOptions,
        Stance,
        SupportContact,
        Target,
        Task,
        TaskDefinitionError,
        predict_posture,
    )

__version__ = "0.1.0"

#: public name -> the module it is imported from on first use
_LAZY: dict[str, str] = {
    **dict.fromkeys(("Anthropometry", "HumanModel", "Posture"), "dhm_posture.model"),
    **dict.fromkeys(("PosturePredictor", "PostureResult", "SolverOptions", "Stance", "SupportContact", "Target",
                     "Task", "TaskDefinitionError", "predict_posture"), "dhm_posture.solve"),
}

__all__ = [
    "Anthropometry",
    "AnthropometryError",
    "DhmPostureError",
    "HumanModel",
    "ModelDefinitionError",
    "Posture",
    "PostureError",
    "PosturePredictor",
    "PostureResult",
    "SolverOptions",
    "Stance",
    "SupportContact",
    "Target",
    "Task",
    "TaskDefinitionError",
    "UnknownJoint",
    "UnknownName",
    "UnknownSegment",
    "UnknownSite",
    "__version__",
    "predict_posture",
]


__getattr__, __dir__ = lazy_names('dhm_posture', _LAZY, globals(), __all__)
