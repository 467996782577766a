"""One control step of a MuJoCo simulation driven by the whole-body controller.

Shared by :func:`~dhm_posture.dynamics.validate.validate` (holding a posture) and
:func:`~dhm_posture.dynamics.simulate.simulate_task` (a task cycle).
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from dhm_posture.dynamics.controller import ControlStep, WholeBodyController

__all__ = ["advance"]


def advance(mjm: mujoco.MjModel, d: mujoco.MjData, ctrl: WholeBodyController, actuators: np.ndarray,
            substeps: int, apply_external: Callable[[], None]) -> tuple[ControlStep, bool]:
    """Advance the simulation by one control step.

    The controller runs once on the state after ``mj_step1`` (positions and velocities of the step),
    its torques are held for ``substeps`` physics steps, and ``apply_external`` writes the task's
    external forces (``d.xfrc_applied``) before every physics step (it depends on the pose).

    Args:
        mjm, d: the MuJoCo model and data.
        ctrl: the controller (its reference set by the caller).
        actuators: actuator ids receiving the controller's joint torques, in its DOF order.
        substeps: physics steps per control step (>= 1).
        apply_external: writes the external forces for the current pose.

    Returns:
        ``(step, finite)``: the controller's step record, and whether the state is still finite. When
        it is, kinematics and subtree COMs (``d.subtree_com``) are up to date for the caller.
    """
    mujoco.mj_step1(mjm, d)
    apply_external()
    st = ctrl.step(d)
    d.ctrl[actuators] = st.tau
    mujoco.mj_step2(mjm, d)
    for _ in range(substeps - 1):
        apply_external()
        mujoco.mj_step(mjm, d)
    if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
        return st, False
    mujoco.mj_kinematics(mjm, d)
    mujoco.mj_comPos(mjm, d)
    return st, True
