"""CasADi ``Function`` objects of one manikin for one root, built once and reused.

Every function takes the joint angles ``q`` (n_dof) [rad] and the root segment's world pose
``T_root`` (4x4); loads take the site wrench matrix ``W`` (6 x n_sites: world force [N] then world
moment [N m] at each site origin, applied to the body). The functions can be called numerically
or on CasADi symbols (SX/MX) when building optimisation problems.
"""

from __future__ import annotations

import threading
from typing import Any

import casadi as ca
import numpy as np

from dhm_posture.model.kinematics import forward_kinematics
from dhm_posture.model.skeleton import Skeleton
from dhm_posture.model.statics import GRAVITY, effort_expressions, static_loads

__all__ = ["FastEvaluator", "ManikinFunctions", "jit_options"]


def jit_options(jit: bool) -> dict[str, Any]:
    """CasADi Function options; with ``jit`` the function is compiled to C by the system compiler."""
    if not jit:
        return {}
    return {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O2"], "verbose": False}}


class ManikinFunctions:
    """Compiled kinematics and statics of a manikin rooted at ``root``.

    Attributes (all ``casadi.Function``):
        fk: ``(q, T_root) -> T_segments`` (4 x 4*n_seg, segments in skeleton order).
        sites: ``(q, T_root) -> T_sites`` (4 x 4*n_sites, sites in skeleton order).
        com: ``(q, T_root) -> com`` (3) [m].
        com_jacobian: ``(q, T_root) -> d com / d q`` (3 x n_dof).
        site_position_jacobian: ``(q, T_root) -> d p_sites / d q`` (3*n_sites x n_dof).
        torques: ``(q, T_root, W) -> tau`` (n_dof) [N m], gravity plus site wrenches.
        gravity_torques: ``(q, T_root) -> tau`` (n_dof) [N m], gravity only.
        joint_loads: ``(q, T_root, W) -> (tau, M_joint (3 x n_joint), F_joint (3 x n_joint),
            root_wrench (6))``: moment and force each joint applies to its distal part, and the
            wrench (force, moment about the root origin) the root's support must supply.
        effort: ``tau -> (lambda_dof, lambda_joint, lambda_overall)``.
        fk_com_gravity: ``(q, T_root) -> (T_segments, com, tau_gravity)``, one call for all three.
    """

    def __init__(self, skeleton: Skeleton, root: str, *, jit: bool = False,
                 gravity: np.ndarray = GRAVITY) -> None:
        self.root = root
        self.jit = jit
        kin = forward_kinematics(skeleton, root)
        st = static_loads(skeleton, kin, gravity)
        opts = jit_options(jit)
        q, T, W = kin.q, kin.T_root, st.wrenches
        seg_names = [s.name for s in skeleton.segments]
        site_names = [s.name for s in skeleton.sites]

        def hom(R: ca.SX, p: ca.SX) -> ca.SX:
            return ca.vertcat(ca.horzcat(R, p), ca.DM([[0, 0, 0, 1]]))

        T_seg = ca.horzcat(*[hom(kin.R[s], kin.p[s]) for s in seg_names])
        T_site = ca.horzcat(*[hom(kin.site_R[s], kin.site_p[s]) for s in site_names])
        p_sites = ca.vertcat(*[kin.site_p[s] for s in site_names])
        tau_g = ca.substitute(st.tau, W, ca.SX.zeros(W.shape))
        jnames = [j.name for j in skeleton.joints]
        self.fk = ca.Function("fk", [q, T], [T_seg], ["q", "T_root"], ["T_segments"], opts)
        self.sites = ca.Function("sites", [q, T], [T_site], ["q", "T_root"], ["T_sites"], opts)
        self.com = ca.Function("com", [q, T], [kin.com], ["q", "T_root"], ["com"], opts)
        self.com_jacobian = ca.Function("com_jacobian", [q, T], [ca.jacobian(kin.com, q)],
                                        ["q", "T_root"], ["J_com"], opts)
        self.site_position_jacobian = ca.Function(
            "site_position_jacobian", [q, T], [ca.jacobian(p_sites, q)], ["q", "T_root"], ["J_sites"], opts)
        self.torques = ca.Function("torques", [q, T, W], [st.tau], ["q", "T_root", "W"], ["tau"], opts)
        self.gravity_torques = ca.Function("gravity_torques", [q, T], [tau_g], ["q", "T_root"], ["tau"], opts)
        self.joint_loads = ca.Function(
            "joint_loads", [q, T, W],
            [st.tau, ca.horzcat(*[st.joint_moment[j] for j in jnames]),
             ca.horzcat(*[st.joint_force[j] for j in jnames]), st.root_wrench],
            ["q", "T_root", "W"], ["tau", "M_joint", "F_joint", "root_wrench"], opts)
        tau_sym = ca.SX.sym("tau", len(skeleton.dofs))
        lam, lam_j, lam_o = effort_expressions(skeleton, tau_sym)
        self.effort = ca.Function("effort", [tau_sym], [lam, lam_j, lam_o], ["tau"],
                                  ["lambda_dof", "lambda_joint", "lambda_overall"], opts)
        self.fk_com_gravity = ca.Function("fk_com_gravity", [q, T], [T_seg, kin.com, tau_g],
                                          ["q", "T_root"], ["T_segments", "com", "tau"], opts)
        self.n_dof = len(skeleton.dofs)
        self.n_segments = len(seg_names)
        self.n_sites = len(site_names)
        self._sites_fast: FastEvaluator | None = None
        self._lock = threading.Lock()

    def sites_at(self, q: np.ndarray, T_root: np.ndarray) -> np.ndarray:
        """:attr:`sites` at numbers (4 x 4*n_sites): its values through NumPy buffers (~10 us instead of
        ~50 us of conversions), one call at a time (the viewer solves in threads)."""
        with self._lock:
            if self._sites_fast is None:
                qs, Ts = ca.MX.sym("q", self.n_dof), ca.MX.sym("T_root", 4, 4)
                dense = ca.Function("sites_dense", [qs, Ts], [ca.densify(self.sites(qs, Ts))])
                self._sites_fast = FastEvaluator(dense)
            return self._sites_fast(q, T_root)[0].copy()

    def fast_evaluator(self) -> FastEvaluator:
        """A low-overhead numeric evaluator of :attr:`fk_com_gravity` (see :class:`FastEvaluator`)."""
        return FastEvaluator(self.fk_com_gravity)


class FastEvaluator:
    """Evaluates a CasADi Function into preallocated NumPy buffers (no per-call allocation).

    CasADi's ordinary Python call costs tens of microseconds of conversion; a
    ``casadi.FunctionBuffer`` bound to NumPy arrays costs about one. The output arrays are reused:
    copy them if you keep results across calls.
    """

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self._in = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self._out = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        for i in range(function.n_in()):
            if function.nnz_in(i) != function.numel_in(i):
                raise ValueError(f"input {i} of {function.name()} is sparse; FastEvaluator needs dense")
        #: output arrays shaped as the function's outputs (column-major views of the buffers)
        self.outputs = [
            a.reshape(function.size_out(i), order="F") if function.nnz_out(i) == function.numel_out(i) else a
            for i, a in enumerate(self._out)
        ]
        self._buf, self._eval = function.buffer()
        for i, a in enumerate(self._in):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self._out):
            self._buf.set_res(i, memoryview(a))

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        """Copy ``args`` (column-major) into the input buffers, evaluate, return the output views."""
        for dst, src in zip(self._in, args, strict=True):
            # a vector is copied as it is (np.ravel's wrapper costs ~1 us a call); matrices column-major
            dst[:] = src if getattr(src, "ndim", 0) == 1 else np.ravel(src, order="F")
        self._eval()
        return self.outputs

    def stats(self) -> dict:
        """The Function's statistics of the last evaluation through this evaluator (an ``nlpsol``'s
        ``return_status``, ``iter_count``, ...; ``Function.stats()`` reports its own calls only)."""
        return self._buf.stats()
