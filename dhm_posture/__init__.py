"""dhm_posture: supported-posture prediction for digital human models in CAD workstations."""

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
