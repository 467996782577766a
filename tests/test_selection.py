"""Support selection (sec. 3.2-3.4): counter-moment, feasibility (eq. 11), reachability, contact sets."""

from __future__ import annotations

import numpy as np
import pytest

from dhm_posture.environment.features import CylinderFeature, FeatureSet, PlanarFeature
from dhm_posture.environment.selection import (
    CounterMoment,
    SelectionError,
    SelectionOptions,
    counter_moment,
    feasible_features,
    limb_reach,
)
from dhm_posture.solve.result import PostureResult


def _plane(name, origin, normal, x_axis, half=(0.3, 0.3)):
    hu, hv = half
    return PlanarFeature(name, name.split("/")[0], origin=origin, normal=normal, x_axis=x_axis,
                         outline=[[-hu, -hv], [hu, -hv], [hu, hv], [-hu, hv]])


# a forward lean needs a counter-moment about -y (world: x forward, y left, z up), pivot at the lumbar joint
CM = CounterMoment(np.array([0.0, -1.0, 0.0]), np.array([0.0, 0.0, 1.0]), "effort", "lumbar")


def test_balance_counter_moment_is_zmp_offset_cross_floor_normal():
    # ZMP 0.1 m in front of the base of support's front edge -> a = (z - b) x n = -0.1 y
    bos = [[-0.1, -0.2, 0], [0.2, -0.2, 0], [0.2, 0.2, 0], [-0.1, 0.2, 0]]
    r = PostureResult("infeasible", reason_code="unstable", zmp=[0.3, 0.05, 0.0], base_of_support=bos)
    cm = counter_moment(None, r, None, None, "balance")  # type: ignore[arg-type]
    assert cm.cause == "balance"
    assert cm.axis == pytest.approx([0, -1, 0])
    assert cm.pivot == pytest.approx([0.2, 0.05, 0.0])


def test_effort_counter_moment_opposes_the_upper_body_weight(male):
    # bend the trunk forward: the weight of the upper body pitches it forward (+y moment); a = -y
    q = np.zeros(male.n_dof)
    q[male.dof_index("lumbar_flexion")] = np.radians(40)
    frames = male.segment_poses(q)
    r = PostureResult("feasible", segment_frames={k: v.tolist() for k, v in frames.items()})
    cm = counter_moment(male, r, None, None, "effort")  # type: ignore[arg-type]
    assert cm.joint == "lumbar"
    assert cm.axis == pytest.approx([0, -1, 0], abs=0.05)
    assert cm.pivot == pytest.approx(frames["abdomen"][:3, 3])


def test_planar_feasibility_normals_and_eq11():
    table_front = _plane("table/top", [0.6, 0, 0.8], [0, 0, 1], [1, 0, 0])         # up, in front: valid
    table_back = _plane("back/top", [-0.6, 0, 0.8], [0, 0, 1], [1, 0, 0])          # up, behind: eq. 11 fails
    side_wall = _plane("wall/face", [0, 0.6, 1.0], [0, -1, 0], [1, 0, 0])          # normal along a: not in S
    panel = _plane("panel/face", [0.5, 0, 1.3], [-1, 0, 0], [0, 1, 0])             # facing the body, above pivot
    feats = FeatureSet(planes=(table_front, table_back, side_wall, panel))
    names = [f.feature.name for f in feasible_features(feats, CM, 0.5)]
    assert names == ["table/top", "panel/face"]
    # the SRF direction offered by a plane is its normal
    assert feasible_features(feats, CM, 0.5)[0].direction == pytest.approx([0, 0, 1])


def test_cylinder_feasibility_parallel_and_perpendicular():
    bar = CylinderFeature("bar/cylinder0", "bar", 0.02, [0.5, -0.5, 0.8], [0.5, 0.5, 0.8])    # parallel to a
    inside = CylinderFeature("pipe/cylinder0", "pipe", 0.5, [0.2, -0.5, 1.0], [0.2, 0.5, 1.0])  # axis A inside it
    rail = CylinderFeature("rail/cylinder0", "rail", 0.02, [0.5, 0, 0.5], [0.5, 0, 1.5])       # vertical: perpendicular
    oblique = CylinderFeature("ob/cylinder0", "ob", 0.02, [0.5, 0, 0.8], [0.9, 0.6, 1.4])
    res = {f.feature.name: f.direction for f in feasible_features(FeatureSet(cylinders=(bar, inside, rail, oblique)),
                                                                   CM, 0.3)}
    assert set(res) == {"bar/cylinder0", "rail/cylinder0"}
    # parallel bar: k = a x (v1 - v*), v1 - v* = (0.5, 0, -0.2) -> k ~ (0.2, 0, 0.5) normalised
    k = np.cross([0, -1, 0], [0.5, 0, -0.2])
    assert res["bar/cylinder0"] == pytest.approx(k / np.linalg.norm(k))
    # vertical rail in front: h = a x a_c = (-1, 0, 0); the valid sign pushes the body back (-x)
    assert res["rail/cylinder0"] == pytest.approx([-1, 0, 0])


def test_limb_reach_bounds_from_segment_lengths(male):
    P = male.segment_poses(np.zeros(male.n_dof))
    upper = np.linalg.norm(P["r_forearm"][:3, 3] - P["r_upper_arm"][:3, 3])
    fore = np.linalg.norm(P["r_hand"][:3, 3] - P["r_forearm"][:3, 3])
    r = limb_reach(male, "r_palm")
    assert r.lower == pytest.approx(abs(upper - fore))
    assert r.upper > upper + fore
    thigh = np.linalg.norm(P["l_shank"][:3, 3] - P["l_thigh"][:3, 3])
    shank = np.linalg.norm(P["l_foot"][:3, 3] - P["l_shank"][:3, 3])
    leg = limb_reach(male, "l_sole")
    assert leg.lower == pytest.approx(abs(thigh - shank))
    assert thigh + shank < leg.upper < thigh + shank + 0.15  # + ankle to sole centre
    with pytest.raises(SelectionError, match="support_sites"):
        limb_reach(male, "pelvis_seat")


def test_selection_options_validation():
    with pytest.raises(SelectionError, match="eps0"):
        SelectionOptions(eps0=1.5)
    with pytest.raises(SelectionError, match="max_contact_sets"):
        SelectionOptions(max_contact_sets=0)
