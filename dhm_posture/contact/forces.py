"""Support reaction forces (SRF) at a contact (Selvan & Sen 2023, sec. 2.2).

Two parametrisations of the force the surface applies to the body, both in the surface's contact
frame (z = outward normal):

* ``"polar"`` — the paper's (alpha, beta, m): direction by the azimuth alpha and the angle beta
  from the normal, magnitude m. The friction cone is the bound 0 <= beta <= atan(mu), m >= 0.
* ``"cartesian"`` — (f_t1, f_t2, f_n) with f_n >= 0 and an 8-facet pyramid *inscribed* in the
  friction cone, n_k . f_t <= mu cos(pi/8) f_n (so the true cone always holds). Linear
  constraints and no singularity at beta = 0.
"""

from __future__ import annotations

import math
from typing import Literal

import casadi as ca
import numpy as np

__all__ = [
    "FORCE_MODELS",
    "PYRAMID_FACETS",
    "ForceModel",
    "force_bounds",
    "force_in_contact_frame",
    "force_initial",
    "friction_constraints",
]

ForceModel = Literal["polar", "cartesian"]
FORCE_MODELS: tuple[str, ...] = ("polar", "cartesian")
PYRAMID_FACETS = 8


def force_in_contact_frame(model: ForceModel, f: ca.SX | ca.MX) -> ca.SX | ca.MX:
    """The 3-vector force in the contact frame from the 3 force variables."""
    if model == "polar":
        alpha, beta, m = f[0], f[1], f[2]
        return m * ca.vertcat(ca.sin(beta) * ca.cos(alpha), ca.sin(beta) * ca.sin(alpha), ca.cos(beta))
    return ca.vertcat(f[0], f[1], f[2])


def friction_constraints(model: ForceModel, f: ca.SX | ca.MX, mu: ca.SX | ca.MX) -> ca.SX | ca.MX:
    """Constraints ``c(f, mu) <= 0`` of the friction model beyond the variable bounds.

    For ``polar`` the cone is ``beta - atan(mu) <= 0`` (a bound that depends on the parameter mu);
    for ``cartesian`` the 8 facets of the inscribed pyramid.
    """
    if model == "polar":
        return f[1] - ca.atan(mu)
    c = math.cos(math.pi / PYRAMID_FACETS)
    rows = []
    for k in range(PYRAMID_FACETS):
        a = 2 * math.pi * k / PYRAMID_FACETS
        rows.append(math.cos(a) * f[0] + math.sin(a) * f[1] - mu * c * f[2])
    return ca.vertcat(*rows)


def force_bounds(model: ForceModel, max_force: float) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds of the force variables."""
    if model == "polar":
        return np.array([-2 * math.pi, 0.0, 0.0]), np.array([2 * math.pi, 0.5 * math.pi, max_force])
    return np.array([-max_force, -max_force, 0.0]), np.array([max_force, max_force, max_force])


def force_initial(model: ForceModel, normal_force: float) -> np.ndarray:
    """Initial guess: a normal force of ``normal_force`` [N] (beta slightly off 0 for polar)."""
    if model == "polar":
        return np.array([0.0, 0.05, normal_force])
    return np.array([0.0, 0.0, normal_force])
