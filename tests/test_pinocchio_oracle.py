"""Oracle: Pinocchio, loading our URDF export, reproduces our frames and static torques."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_posture

from dhm_posture import HumanModel
from dhm_posture.model.urdf import to_urdf

pin = pytest.importorskip("pinocchio")

ROOTS = ["r_foot", "pelvis", "l_hand", "head"]


def _pin_model(model: HumanModel, root: str):
    pm = pin.buildModelFromXML(to_urdf(model, root=root))
    return pm, pm.createData()


def _to_pin_q(model: HumanModel, pm, q: np.ndarray) -> np.ndarray:
    qp = np.zeros(pm.nq)
    for jid in range(1, pm.njoints):
        qp[pm.joints[jid].idx_q] = q[model.dof_index(pm.names[jid])]
    return qp


def _from_pin_tau(model: HumanModel, pm, tau) -> np.ndarray:
    return np.array([tau[pm.joints[pm.getJointId(n)].idx_v] for n in model.dof_names])


@pytest.mark.parametrize("sex", ["male", "female"])
@pytest.mark.parametrize("root", ROOTS)
def test_frames_and_gravity_torques_match_pinocchio(sex: str, root: str, male: HumanModel,
                                                    female: HumanModel) -> None:
    model = male if sex == "male" else female
    pm, pd = _pin_model(model, root)
    assert pm.nq == model.n_dof
    f = model.functions(root)
    rng = np.random.default_rng(2024)
    worst_frame = worst_tau = 0.0
    for _ in range(50):
        q = random_posture(model, rng)
        qp = _to_pin_q(model, pm, q)
        pin.framesForwardKinematics(pm, pd, qp)
        T = np.asarray(f.fk(q, np.eye(4)))
        for i, s in enumerate(model.segment_names):
            M = pd.oMf[pm.getFrameId(s)]
            worst_frame = max(worst_frame, np.abs(M.translation - T[:3, 4 * i + 3]).max(),
                              np.abs(M.rotation - T[:3, 4 * i: 4 * i + 3]).max())
        g = _from_pin_tau(model, pm, pin.computeGeneralizedGravity(pm, pd, qp))
        ours = np.asarray(f.gravity_torques(q, np.eye(4))).ravel()
        worst_tau = max(worst_tau, np.abs(g - ours).max() / np.abs(g).max())
        # centre of mass as well (Pinocchio leaves the root link, fixed to the universe, out)
        c_moving = pin.centerOfMass(pm, pd, qp)
        I0 = pm.inertias[0]
        c = (pd.mass[0] * c_moving + I0.mass * I0.lever) / (pd.mass[0] + I0.mass)
        assert pd.mass[0] + I0.mass == pytest.approx(model.total_mass)
        assert np.allclose(c, np.asarray(f.com(q, np.eye(4))).ravel(), atol=1e-12)
    assert worst_frame <= 1e-9
    assert worst_tau <= 1e-6


@pytest.mark.parametrize("root", ROOTS)
def test_external_wrench_torques_match_pinocchio_rnea(male: HumanModel, root: str) -> None:
    """tau = g(q) - sum J^T f_ext, with forces and moments at the palm and sole sites."""
    pm, pd = _pin_model(male, root)
    f = male.functions(root)
    rng = np.random.default_rng(11)
    for _ in range(10):
        q = random_posture(male, rng)
        qp = _to_pin_q(male, pm, q)
        loads = {"r_palm": rng.normal(0, 50, 6), "l_sole": rng.normal(0, 50, 6), "pelvis_seat": rng.normal(0, 50, 6)}
        W = male.wrench_matrix(loads)
        ours = np.asarray(f.torques(q, np.eye(4), W)).ravel()
        pin.forwardKinematics(pm, pd, qp)
        pin.updateFramePlacements(pm, pd)
        sites = male.site_poses(q, root=root, T_root=np.eye(4))
        fext = pin.StdVec_Force()
        for _j in range(pm.njoints):
            fext.append(pin.Force.Zero())
        for name, w in loads.items():
            seg = male.site(name).segment
            jid = pm.frames[pm.getFrameId(seg)].parentJoint
            oMi = pd.oMi[jid]
            Rt = oMi.rotation.T
            p = sites[name][:3, 3]
            fl = Rt @ w[:3]
            nl = Rt @ (w[3:] + np.cross(p - oMi.translation, w[:3]))
            fext[jid] = fext[jid] + pin.Force(fl, nl)
        z = np.zeros(pm.nv)
        theirs = _from_pin_tau(male, pm, pin.rnea(pm, pd, qp, z, z, fext))
        assert np.abs(theirs - ours).max() <= 1e-6 * np.abs(theirs).max()
