"""Time-domain validation: MuJoCo model of manikin and workstation, minimum-jerk trajectories.

Modules:
    mjcf        MJCF export of the manikin (floating pelvis, hinge per DOF, torque motors) and
                of the workstation (convex pieces); name <-> address index; q <-> qpos
    trajectory  minimum-jerk 5th-order segments through via points; Todorov's optimal via-point
                velocities / accelerations and passage times (De Magistris et al., sec. 3.2, App. A)
    controller  whole-body controller: feedforward and feedback QPs per control step (App. B)
    validate    time-domain validation of a static posture: hold it in MuJoCo and judge it
    fsm         task state machines (sec. 3.7, Table 2): hand references, push forces, fingers
    simulate    a full insert-fitting cycle from standing under the controller (simulate_task)

``mujoco`` is imported only when a model is compiled (:func:`build_mujoco`).
"""

from dhm_posture.dynamics.controller import ControllerGains, ControllerWeights, WholeBodyController
from dhm_posture.dynamics.fsm import State, TaskMachine, TaskMachineError, one_hand_insert_fitting
from dhm_posture.dynamics.mjcf import MjcfError, MjcfIndex, build_mujoco, convex_pieces, to_mjcf
from dhm_posture.dynamics.simulate import SimulationError, SimulationResult, simulate_task
from dhm_posture.dynamics.trajectory import (
    MinJerkTrajectory,
    PoseTrajectory,
    TrajectoryError,
    TrajectorySamples,
    todorov,
    todorov_pose,
)
from dhm_posture.dynamics.validate import ValidationError, ValidationResult, validate

__all__ = [
    "ControllerGains",
    "ControllerWeights",
    "MinJerkTrajectory",
    "MjcfError",
    "MjcfIndex",
    "PoseTrajectory",
    "SimulationError",
    "SimulationResult",
    "State",
    "TaskMachine",
    "TaskMachineError",
    "TrajectoryError",
    "TrajectorySamples",
    "ValidationError",
    "ValidationResult",
    "WholeBodyController",
    "build_mujoco",
    "convex_pieces",
    "one_hand_insert_fitting",
    "simulate_task",
    "to_mjcf",
    "todorov",
    "todorov_pose",
    "validate",
]
