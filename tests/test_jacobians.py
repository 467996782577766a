"""CasADi Jacobians against central finite differences (tests only; the solver uses AD)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_pose, random_posture

from dhm_posture import HumanModel


def _fd(fun, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = []
    for k in range(q.size):
        e = np.zeros_like(q)
        e[k] = h
        cols.append((np.asarray(fun(q + e)).ravel(order="F") - np.asarray(fun(q - e)).ravel(order="F")) / (2 * h))
    return np.column_stack(cols)


@pytest.mark.parametrize("root", ["pelvis", "r_foot", "l_hand"])
def test_com_and_site_jacobians(male: HumanModel, root: str) -> None:
    rng = np.random.default_rng(9)
    f = male.functions(root)
    for _ in range(3):
        q = random_posture(male, rng)
        T = random_pose(rng)
        J = np.asarray(f.com_jacobian(q, T))
        assert np.abs(J - _fd(lambda x, T=T: f.com(x, T), q)).max() < 1e-8
        Js = np.asarray(f.site_position_jacobian(q, T))
        fd = _fd(lambda x, T=T: np.asarray(f.sites(x, T))[:3, 3::4], q)
        assert Js.shape == (3 * len(male.site_names), male.n_dof)
        assert np.abs(Js - fd).max() < 1e-8


def test_torque_jacobian(male: HumanModel) -> None:
    import casadi as ca

    f = male.functions("r_foot")
    q_s = ca.SX.sym("q", male.n_dof)
    T = male.neutral_root_pose("r_foot")
    W = male.wrench_matrix({"r_palm": [10.0, 0.0, -20.0]})
    jac = ca.Function("J", [q_s], [ca.jacobian(f.torques(q_s, T, W), q_s)])
    q = random_posture(male, np.random.default_rng(4))
    J = np.asarray(jac(q))
    fd = _fd(lambda x: f.torques(x, T, W), q)
    assert np.abs(J - fd).max() < 1e-5 * max(1.0, np.abs(J).max())
