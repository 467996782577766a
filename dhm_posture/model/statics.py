"""Static joint torques and normalised joint effort (Selvan & Sen 2023, sec. 2.4).

The torque at a joint is the moment, about the joint centre, of every load on the part of the body
distal to it *as seen from the root* (segment weights, task forces, support reaction forces), with
the sign of the torque the joint must supply to hold that part. It is resolved onto the joint's
DOF axes: the component on DOF k is the generalised force conjugate to the angle q_k, which is what
a joint-space dynamics library (e.g. Pinocchio's ``computeGeneralizedGravity``) reports for the
same root held fixed. When all loads, the root's reaction included, are in equilibrium, the
torques do not depend on the choice of root.

Normalised effort: ``lambda_k = |tau_k| / tau_cap_k`` with the capacity of the torque's direction,
``lambda_i = sqrt(mean_k lambda_k^2)`` over the DOFs of joint i, and
``lambda_overall = sqrt(sum_i lambda_i^2)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from dhm_posture.model.kinematics import KinematicExpressions
from dhm_posture.model.skeleton import Skeleton

__all__ = ["GRAVITY", "StaticExpressions", "effort_expressions", "static_loads"]

#: Gravity vector in the world frame [m/s^2] (Z up).
GRAVITY = np.array([0.0, 0.0, -9.81])


@dataclass(frozen=True)
class StaticExpressions:
    """SX expressions of the joint loads.

    Attributes:
        wrenches: symbol (6 x n_sites): per site, world-frame force [N] and moment [N m] applied
            *to the body* at the site origin.
        tau: generalised joint torques (n_dof x 1) [N m].
        joint_moment: per joint name, the moment the joint applies to its distal part (3x1, world).
        joint_force: per joint name, the force the joint applies to its distal part (3x1, world).
        root_wrench: force and moment about the root origin that the root's support must supply
            (6x1): the resultant of all other loads, negated.
    """

    wrenches: ca.SX
    tau: ca.SX
    joint_moment: dict[str, ca.SX]
    joint_force: dict[str, ca.SX]
    root_wrench: ca.SX


def static_loads(skeleton: Skeleton, kin: KinematicExpressions, gravity: np.ndarray = GRAVITY) -> StaticExpressions:
    """Joint torques from gravity and the site wrenches, for the root of ``kin``."""
    segs = {s.name: s for s in skeleton.segments}
    joints = {j.name: j for j in skeleton.joints}
    site_index = {st.name: k for k, st in enumerate(skeleton.sites)}
    W = ca.SX.sym("W", 6, len(skeleton.sites))
    g = ca.DM(gravity)

    # own loads of each segment: force and moment about the world origin
    F: dict[str, ca.SX] = {}
    N: dict[str, ca.SX] = {}
    for name, s in segs.items():
        f = s.mass * g
        F[name] = ca.SX(f) if s.mass > 0 else ca.SX.zeros(3)
        N[name] = ca.cross(kin.com_world[name], f) if s.mass > 0 else ca.SX.zeros(3)
    for st in skeleton.sites:
        k = site_index[st.name]
        f, m = W[0:3, k], W[3:6, k]
        F[st.segment] = F[st.segment] + f
        N[st.segment] = N[st.segment] + ca.cross(kin.site_p[st.name], f) + m

    # accumulate subtrees, leaves first
    Fsub = dict(F)
    Nsub = dict(N)
    tau = [ca.SX(0)] * len(skeleton.dofs)
    jm: dict[str, ca.SX] = {}
    jf: dict[str, ca.SX] = {}
    for step in reversed(kin.traversal.steps[1:]):
        j = joints[step.via]  # type: ignore[index]
        c = kin.p[j.child]  # joint centre = canonical child's origin
        moment = -(Nsub[step.segment] - ca.cross(c, Fsub[step.segment]))
        jm[j.name] = moment
        jf[j.name] = -Fsub[step.segment]
        sign = -1.0 if step.reversed else 1.0
        for i in j.dofs:
            tau[i] = sign * ca.dot(kin.axes_world[i], moment)
        Fsub[step.prev] = Fsub[step.prev] + Fsub[step.segment]  # type: ignore[index]
        Nsub[step.prev] = Nsub[step.prev] + Nsub[step.segment]  # type: ignore[index]
    root = kin.traversal.root
    root_wrench = ca.vertcat(-Fsub[root], -(Nsub[root] - ca.cross(kin.p[root], Fsub[root])))
    return StaticExpressions(W, ca.vertcat(*tau), jm, jf, root_wrench)


def effort_expressions(skeleton: Skeleton, tau: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Normalised effort from joint torques.

    Returns:
        ``(lam_dof, lam_joint, lam_overall)``: per-DOF ``|tau|/capacity`` (n_dof), per-joint net
        effort (n_joint) and overall effort (scalar). ``lam_overall`` is written without the
        inner square roots so that it is differentiable wherever any torque is non-zero.
    """
    cap_pos = np.array([d.tau_pos for d in skeleton.dofs])
    cap_neg = np.array([d.tau_neg for d in skeleton.dofs])
    lam = ca.if_else(tau >= 0, tau / ca.DM(cap_pos), -tau / ca.DM(cap_neg))
    # lambda^2 = tau^2 / cap^2 with the branch only selecting a constant: cheaper second derivatives
    sq = tau**2 * ca.if_else(tau >= 0, ca.DM(1.0 / cap_pos**2), ca.DM(1.0 / cap_neg**2))
    per_joint = []
    total = ca.SX(0)
    for j in skeleton.joints:
        ms = sum((sq[i] for i in j.dofs), ca.SX(0)) / len(j.dofs)
        per_joint.append(ca.sqrt(ms))
        total = total + ms
    return lam, ca.vertcat(*per_joint), ca.sqrt(total)
