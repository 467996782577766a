"""Reported contact wrenches reproduce the reported joint torques (independent recomputation)."""

from __future__ import annotations

import numpy as np
import pytest

from dhm_posture.contact import PlanarRegion
from dhm_posture.solve import PosturePredictor, SupportContact, Target, Task


def test_reported_contacts_reproduce_the_torques(male):
    pr = PosturePredictor(male)
    table = PlanarRegion.rectangle("table", [0.6, 0.3, 0.9], [0, 0, 1], [1, 0, 0], (0.6, 0.6))
    task = Task("r_palm", Target([0.62, -0.25, 1.1], z_axis=[1, 0, 0]), force=[50.0, 0, 0])
    r = pr.predict(task, supports=[SupportContact("l_palm", table)])
    assert r.feasible, r.reason
    q = np.array([r.joint_angles[n] for n in male.dof_names])
    T_root = np.array(r.segment_frames[r.root])
    sites = male.site_poses(q, root=r.root, T_root=T_root)
    wrenches = {"r_palm": np.concatenate([-np.asarray(task.force), np.zeros(3)])}
    for c in r.contacts:
        f = np.asarray(c.force)
        arm = np.asarray(c.position) - sites[c.site][:3, 3]
        wrenches[c.site] = np.concatenate([f, np.cross(arm, f) + c.free_moment * np.asarray(c.normal)])
    tau = male.joint_torques(q, root=r.root, T_root=T_root, site_wrenches=wrenches)
    ref = np.array([r.torques[n] for n in male.dof_names])
    assert np.max(np.abs(tau - ref)) <= 1e-6 * max(1.0, np.max(np.abs(ref)))
    sole = next(c for c in r.contacts if c.site.endswith("_sole"))
    assert abs(sole.free_moment) <= sole.mu * 0.2 * sole.normal_force   # within torsional friction
    assert r.task["end_effector"] == "r_palm" and r.task["force"] == [50.0, 0.0, 0.0]


def test_contact_reports_its_region(male):
    pr = PosturePredictor(male)
    table = PlanarRegion.rectangle("table", [0.6, 0.3, 0.9], [0, 0, 1], [1, 0, 0], (0.6, 0.4))
    task = Task("r_palm", Target([0.62, -0.25, 1.1], z_axis=[1, 0, 0]), force=[50.0, 0, 0])
    r = pr.predict(task, supports=[SupportContact("l_palm", table)])
    c = next(c for c in r.contacts if c.surface == "table")
    reg = np.asarray(c.region)
    assert reg.shape == (4, 3)
    assert np.allclose(reg[:, 2], 0.9)                                        # in the table plane
    assert np.ptp(reg[:, 0]) == pytest.approx(0.6) and np.ptp(reg[:, 1]) == pytest.approx(0.4)
    lo, hi = reg.min(axis=0), reg.max(axis=0)
    assert np.all(np.asarray(c.position)[:2] >= lo[:2] - 1e-9) and np.all(np.asarray(c.position)[:2] <= hi[:2] + 1e-9)
