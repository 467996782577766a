"""Time-domain validation: MuJoCo model of manikin and workstation, minimum-jerk trajectories.

Modules:
    mjcf        MJCF export of the manikin (floating pelvis, hinge per DOF, torque motors) and
                of the workstation (convex pieces); name <-> address index; q <-> qpos
    trajectory  minimum-jerk 5th-order segments through via points; Todorov's optimal via-point
                velocities / accelerations and passage times (De Magistris et al., sec. 3.2, App. A)

``mujoco`` is imported only when a model is compiled (:func:`build_mujoco`).
"""

from dhm_posture.dynamics.mjcf import MjcfError, MjcfIndex, build_mujoco, convex_pieces, to_mjcf
from dhm_posture.dynamics.trajectory import (
    MinJerkTrajectory,
    PoseTrajectory,
    TrajectoryError,
    TrajectorySamples,
    todorov,
    todorov_pose,
)

__all__ = [
    "MinJerkTrajectory",
    "MjcfError",
    "MjcfIndex",
    "PoseTrajectory",
    "TrajectoryError",
    "TrajectorySamples",
    "build_mujoco",
    "convex_pieces",
    "to_mjcf",
    "todorov",
    "todorov_pose",
]
