"""Symbolic (CasADi SX) forward kinematics of a manikin rooted at any segment.

Given joint angles ``q`` [rad] and the root segment's world pose ``T_root`` (4x4 homogeneous
transform), every segment frame, site frame and centre of mass is an SX expression; their
Jacobians come from CasADi's automatic differentiation.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from dhm_posture.model.skeleton import Skeleton
from dhm_posture.model.tree import Traversal, traverse

__all__ = ["KinematicExpressions", "forward_kinematics", "joint_rotation", "rotation_about"]


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def rotation_about(axis: tuple[float, float, float], angle: ca.SX) -> ca.SX:
    """Rotation matrix about a constant unit ``axis`` by ``angle`` [rad] (Rodrigues' formula)."""
    k = _skew(np.asarray(axis, float))
    return ca.SX.eye(3) + ca.sin(angle) * ca.DM(k) + (1.0 - ca.cos(angle)) * ca.DM(k @ k)


def joint_rotation(axes: list[tuple[float, float, float]], angles: list[ca.SX]) -> tuple[ca.SX, list[ca.SX]]:
    """Intrinsic Euler rotation ``Rot(a1,q1) Rot(a2,q2) ...``.

    Returns:
        The joint rotation and, per DOF, the rotation *before* that DOF (to express its axis).
    """
    r = ca.SX.eye(3)
    before = []
    for a, q in zip(axes, angles, strict=True):
        before.append(r)
        r = ca.mtimes(r, rotation_about(a, q))
    return r, before


@dataclass(frozen=True)
class KinematicExpressions:
    """SX expressions of the kinematics for one root.

    Attributes:
        q: joint-angle symbol (n_dof x 1) [rad].
        T_root: root pose symbol (4 x 4).
        traversal: the re-rooted tree.
        R, p: per segment name, world rotation (3x3) and origin (3x1).
        axes_world: per DOF index, the world direction of its rotation axis (3x1).
        com_world: per segment name, world COM (3x1).
        com: whole-body COM (3x1).
        site_R, site_p: per site name, world rotation and origin.
    """

    q: ca.SX
    T_root: ca.SX
    traversal: Traversal
    R: dict[str, ca.SX]
    p: dict[str, ca.SX]
    axes_world: dict[int, ca.SX]
    com_world: dict[str, ca.SX]
    com: ca.SX
    site_R: dict[str, ca.SX]
    site_p: dict[str, ca.SX]


def forward_kinematics(skeleton: Skeleton, root: str) -> KinematicExpressions:
    """Build the SX forward kinematics of ``skeleton`` rooted at segment ``root``."""
    n = len(skeleton.dofs)
    q = ca.SX.sym("q", n)
    T_root = ca.SX.sym("T_root", 4, 4)
    trav = traverse(skeleton, root)
    joints = {j.name: j for j in skeleton.joints}
    segs = {s.name: s for s in skeleton.segments}

    rot: dict[str, ca.SX] = {}
    before: dict[str, list[ca.SX]] = {}
    for j in skeleton.joints:
        axes = [skeleton.dofs[i].axis for i in j.dofs]
        rot[j.name], before[j.name] = joint_rotation(axes, [q[i] for i in j.dofs])

    R: dict[str, ca.SX] = {root: T_root[:3, :3]}
    p: dict[str, ca.SX] = {root: T_root[:3, 3]}
    for step in trav.steps[1:]:
        j = joints[step.via]  # type: ignore[index]
        off = ca.DM(j.offset)
        if not step.reversed:  # prev is the canonical parent
            R[step.segment] = ca.mtimes(R[step.prev], rot[j.name])
            p[step.segment] = p[step.prev] + ca.mtimes(R[step.prev], off)
        else:  # prev is the canonical child: invert T_parent_child
            R[step.segment] = ca.mtimes(R[step.prev], rot[j.name].T)
            p[step.segment] = p[step.prev] - ca.mtimes(R[step.segment], off)

    axes_world: dict[int, ca.SX] = {}
    for j in skeleton.joints:
        for k, i in enumerate(j.dofs):
            axes_world[i] = ca.mtimes(ca.mtimes(R[j.parent], before[j.name][k]), ca.DM(skeleton.dofs[i].axis))

    com_world = {s: p[s] + ca.mtimes(R[s], ca.DM(segs[s].com)) for s in segs}
    total = sum(s.mass for s in skeleton.segments)
    com = sum((segs[s].mass * com_world[s] for s in segs), ca.SX.zeros(3)) / total
    site_R = {st.name: ca.mtimes(R[st.segment], ca.DM(np.array(st.rotation))) for st in skeleton.sites}
    site_p = {st.name: p[st.segment] + ca.mtimes(R[st.segment], ca.DM(st.position)) for st in skeleton.sites}
    return KinematicExpressions(q, T_root, trav, R, p, axes_world, com_world, com, site_R, site_p)
