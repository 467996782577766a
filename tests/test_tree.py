"""Support-mutable tree: the same angles give the same world posture whatever the root."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_pose, random_posture
from hypothesis import given, settings
from hypothesis import strategies as st

from dhm_posture import HumanModel
from dhm_posture.model.tree import traverse

ROOTS = ["pelvis", "r_foot", "l_foot", "r_hand", "l_hand", "head", "r_clavicle", "abdomen"]


@pytest.mark.parametrize("root", ROOTS)
def test_rerooting_keeps_the_world_posture(male: HumanModel, root: str) -> None:
    rng = np.random.default_rng(42)
    ref = male.functions("pelvis")
    f = male.functions(root)
    i = male.segment_index(root)
    for _ in range(20):
        q = random_posture(male, rng)
        T_pelvis = random_pose(rng)
        T_all = np.asarray(ref.fk(q, T_pelvis))
        T_root = T_all[:, 4 * i: 4 * i + 4]
        T_again = np.asarray(f.fk(q, T_root))
        assert np.abs(T_again - T_all).max() < 1e-12
        # sites and COM follow
        assert np.abs(np.asarray(f.sites(q, T_root)) - np.asarray(ref.sites(q, T_pelvis))).max() < 1e-12
        assert np.abs(np.asarray(f.com(q, T_root)) - np.asarray(ref.com(q, T_pelvis))).max() < 1e-12


def test_root_pose_is_an_input(male: HumanModel) -> None:
    rng = np.random.default_rng(1)
    f = male.functions("r_foot")
    for _ in range(5):
        q = random_posture(male, rng)
        T = random_pose(rng)
        A = np.asarray(f.fk(q, np.eye(4)))
        B = np.asarray(f.fk(q, T))
        for k in range(18):
            assert np.allclose(T @ A[:, 4 * k: 4 * k + 4], B[:, 4 * k: 4 * k + 4], atol=1e-12)


def test_traversal_reverses_only_the_path_to_the_pelvis(male: HumanModel) -> None:
    trav = traverse(male.skeleton, "r_hand")
    reversed_joints = {s.via for s in trav.steps if s.reversed}
    assert reversed_joints == {"r_wrist", "r_elbow", "r_shoulder", "r_sternoclavicular", "thoracic", "lumbar"}
    assert set(trav.subtree("r_hand")) == set(male.segment_names)
    assert set(trav.subtree("abdomen")) >= {"pelvis", "r_thigh", "l_foot"}
    assert "thorax" not in trav.subtree("abdomen")


def test_balanced_loads_give_root_independent_torques(male: HumanModel) -> None:
    """With the root's reaction applied as an external load, every root gives the same torques."""
    rng = np.random.default_rng(7)
    q = random_posture(male, rng)
    T = male.neutral_root_pose("r_foot")
    W = np.zeros((6, len(male.site_names)))
    W[:3, male.site_index("r_palm")] = [30.0, -10.0, 5.0]  # a task force
    tau_foot, _, _, rw = (np.asarray(x) for x in male.functions("r_foot").joint_loads(q, T, W))
    # move the root reaction (force, moment about the foot origin) to the r_sole site
    sole = male.site_poses(q, root="r_foot", T_root=T)["r_sole"][:3, 3]
    f, m0 = rw[:3, 0], rw[3:, 0]
    W2 = W.copy()
    W2[:3, male.site_index("r_sole")] = f
    W2[3:, male.site_index("r_sole")] = m0 - np.cross(sole - T[:3, 3], f)
    T_all = np.asarray(male.functions("r_foot").fk(q, T))
    for root in ("pelvis", "l_hand", "head"):
        i = male.segment_index(root)
        tau = np.asarray(male.functions(root).torques(q, T_all[:, 4 * i: 4 * i + 4], W2)).ravel()
        assert np.abs(tau - tau_foot.ravel()).max() < 1e-9


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_fk_keeps_lengths_and_orthonormality(male: HumanModel, seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = random_posture(male, rng)
    T = male.segment_poses(q)
    T0 = male.segment_poses(np.zeros(male.n_dof))
    for j in male.skeleton.joints:
        d = np.linalg.norm(T[j.child][:3, 3] - T[j.parent][:3, 3])
        d0 = np.linalg.norm(T0[j.child][:3, 3] - T0[j.parent][:3, 3])
        assert d == pytest.approx(d0, abs=1e-12)
    for M in T.values():
        R = M[:3, :3]
        assert np.abs(R.T @ R - np.eye(3)).max() < 1e-12
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
