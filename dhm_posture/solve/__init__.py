"""The three-stage supported-posture solver (IK -> stability -> effort)."""

from dhm_posture.solve.pipeline import PosturePredictor, predict_posture, root_pose
from dhm_posture.solve.result import ContactResult, PostureResult, StageResult
from dhm_posture.solve.task import (
           KeepOut,
           SolverOptions,
           Stance,
           SupportContact,
           Target,
           Task,
           TaskDefinitionError,
           Weights,
)

__all__ = [
           "ContactResult",
           "KeepOut",
           "PosturePredictor",
           "PostureResult",
           "SolverOptions",
           "StageResult",
           "Stance",
           "SupportContact",
           "Target",
           "Task",
           "TaskDefinitionError",
           "Weights",
           "predict_posture",
           "root_pose",
]
