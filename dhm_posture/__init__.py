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

__version__ = "0.1.0"

__all__ = [
    "Anthropometry",
    "AnthropometryError",
    "DhmPostureError",
    "HumanModel",
    "ModelDefinitionError",
    "Posture",
    "PostureError",
    "UnknownJoint",
    "UnknownName",
    "UnknownSegment",
    "UnknownSite",
    "__version__",
]
