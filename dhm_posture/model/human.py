"""The manikin: a frozen model description with its compiled CasADi functions."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np

from dhm_posture.errors import ModelDefinitionError, PostureError, UnknownJoint, UnknownSegment, UnknownSite
from dhm_posture.model.anthropometry import Anthropometry
from dhm_posture.model.functions import ManikinFunctions
from dhm_posture.model.skeleton import Dof, Joint, Segment, Site, Skeleton, build_skeleton

__all__ = ["HumanModel", "Posture", "ZERO_POSTURE_POSES_KEPT"]

#: root poses whose zero-posture site poses a model keeps (:meth:`HumanModel.zero_posture_site_poses`)
ZERO_POSTURE_POSES_KEPT = 8


@dataclass(frozen=True, eq=False)
class HumanModel:
    """An 18-segment / 41-DOF manikin (Selvan & Sen 2023, sec. 2.1).

    Build with :meth:`from_stature_mass`, :meth:`from_percentile`, :meth:`from_segment_lengths` or
    from an :class:`~dhm_posture.model.anthropometry.Anthropometry`. The description is immutable;
    CasADi functions are built on first use per root segment (and per JIT flag) and cached.

    Attributes:
        anthropometry: dimensions and inertial parameters.
        skeleton: segments, joints, DOFs and sites in canonical order.
    """

    anthropometry: Anthropometry
    skeleton: Skeleton
    _functions: dict[tuple[str, bool], ManikinFunctions] = field(default_factory=dict, repr=False)
    #: values derived from the frozen description, computed once (copies are handed out)
    _derived: dict[Any, Any] = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_anthropometry(cls, anthropometry: Anthropometry) -> HumanModel:
        """Model of the given anthropometry."""
        return cls(anthropometry, build_skeleton(anthropometry))

    @classmethod
    def from_stature_mass(cls, sex: str, stature_m: float, mass_kg: float) -> HumanModel:
        """Model of a sex, stature [m] and body mass [kg] (de Leva proportions)."""
        return cls.from_anthropometry(Anthropometry.from_stature_mass(sex, stature_m, mass_kg))

    @classmethod
    def from_percentile(cls, sex: str, percentile: float, *, mass_percentile: float | None = None) -> HumanModel:
        """Model of an ANSUR II stature percentile (see :meth:`Anthropometry.from_percentile`)."""
        return cls.from_anthropometry(
            Anthropometry.from_percentile(sex, percentile, mass_percentile=mass_percentile))

    @classmethod
    def from_segment_lengths(cls, sex: str, mass_kg: float, lengths: Mapping[str, float], *,
                             stature_m: float | None = None) -> HumanModel:
        """Model from explicit joint-centre distances [m] (see :meth:`Anthropometry.from_segment_lengths`)."""
        return cls.from_anthropometry(
            Anthropometry.from_segment_lengths(sex, mass_kg, lengths, stature_m=stature_m))

    @classmethod
    def from_record(cls, record: Mapping[str, Any]) -> HumanModel:
        """The manikin described by a result's ``manikin`` record (``{"sex", "stature_m", "mass_kg"}``,
        as :attr:`~dhm_posture.solve.result.PostureResult.manikin`), built with
        :meth:`from_stature_mass` (de Leva proportions) and cached: equal records give the same model.

        Exact for stature/percentile manikins; a manikin built from explicit segment lengths is not
        recorded in full: use the model the result was computed with.

        Raises:
            ModelDefinitionError: the record lacks ``sex``, ``stature_m`` or ``mass_kg``.
        """
        try:
            sex, stature, mass = str(record["sex"]), float(record["stature_m"]), float(record["mass_kg"])
        except (KeyError, TypeError, ValueError):
            raise ModelDefinitionError(f"manikin record {dict(record or {})!r} lacks sex/stature_m/mass_kg: "
                                       "give the HumanModel the result was computed with") from None
        return _model_of_record(sex, stature, mass)

    def __repr__(self) -> str:
        a = self.anthropometry
        return f"HumanModel(sex={a.sex!r}, stature={a.stature:.4f} m, mass={a.mass:.2f} kg)"

    # ------------------------------------------------------------------ names and lookups
    @property
    def n_dof(self) -> int:
        """Number of joint DOFs (41)."""
        return len(self.skeleton.dofs)

    @property
    def dof_names(self) -> tuple[str, ...]:
        """DOF names in q order."""
        return self.derived("dof_names", lambda: tuple(d.name for d in self.skeleton.dofs))

    @property
    def segment_names(self) -> tuple[str, ...]:
        """Segment names in canonical order."""
        return self.derived("segment_names", lambda: tuple(s.name for s in self.skeleton.segments))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in canonical order."""
        return self.derived("joint_names", lambda: tuple(j.name for j in self.skeleton.joints))

    @property
    def site_names(self) -> tuple[str, ...]:
        """Contact-site names (sorted)."""
        return self.derived("site_names", lambda: tuple(s.name for s in self.skeleton.sites))

    @property
    def total_mass(self) -> float:
        """Sum of the segment masses [kg] (equals the body mass)."""
        return self.derived("total_mass", lambda: float(sum(s.mass for s in self.skeleton.segments)))

    @property
    def lower(self) -> np.ndarray:
        """Lower ROM bounds [rad], q order."""
        return self.derived("lower", lambda: np.array([d.lower for d in self.skeleton.dofs])).copy()

    @property
    def upper(self) -> np.ndarray:
        """Upper ROM bounds [rad], q order."""
        return self.derived("upper", lambda: np.array([d.upper for d in self.skeleton.dofs])).copy()

    def derived(self, key: Any, make: Callable[[], Any]) -> Any:
        """``make()``, computed on the first call with ``key`` and then kept: for values that follow
        from the frozen description alone (callers copy a mutable value before changing it)."""
        value = self._derived.get(key)
        if value is None:
            value = self._derived[key] = make()
        return value

    def dof(self, name: str) -> Dof:
        """The DOF called ``name`` (e.g. ``"r_shoulder_flexion"``)."""
        for d in self.skeleton.dofs:
            if d.name == name:
                return d
        raise UnknownJoint(name, self.dof_names)

    def dof_index(self, name: str) -> int:
        """Index of DOF ``name`` in q."""
        return self.dof(name).index

    def joint(self, name: str) -> Joint:
        """The joint called ``name`` (e.g. ``"r_elbow"``)."""
        for j in self.skeleton.joints:
            if j.name == name:
                return j
        raise UnknownJoint(name, self.joint_names)

    def segment(self, name: str) -> Segment:
        """The segment called ``name``."""
        for s in self.skeleton.segments:
            if s.name == name:
                return s
        raise UnknownSegment(name, self.segment_names)

    def segment_index(self, name: str) -> int:
        """Index of segment ``name`` in :attr:`segment_names`."""
        self.segment(name)
        return self.segment_names.index(name)

    def site(self, name: str) -> Site:
        """The contact site called ``name``."""
        for s in self.skeleton.sites:
            if s.name == name:
                return s
        raise UnknownSite(name, self.site_names)

    def site_index(self, name: str) -> int:
        """Index of site ``name`` in :attr:`site_names` (columns of the wrench matrix W)."""
        self.site(name)
        return self.site_names.index(name)

    # ------------------------------------------------------------------ functions
    def functions(self, root: str = "pelvis", *, jit: bool = False) -> ManikinFunctions:
        """CasADi functions for the tree rooted at segment ``root`` (built once, then cached).

        Args:
            root: the primary-support segment, e.g. ``"r_foot"``, ``"pelvis"``, ``"l_hand"``.
            jit: compile the functions to machine code with the system C compiler.
        """
        self.segment(root)
        key = (root, bool(jit))
        if key not in self._functions:
            self._functions[key] = ManikinFunctions(self.skeleton, root, jit=jit)
        return self._functions[key]

    def check_q(self, q: Sequence[float] | np.ndarray, *, strict: bool = False, field_name: str = "q") -> np.ndarray:
        """Validate joint angles [rad] and return them as a float array.

        Args:
            q: n_dof joint angles in :attr:`dof_names` order.
            strict: also require every angle within its ROM.

        Raises:
            PostureError: wrong length, non-finite values, or (strict) an angle outside its ROM.
        """
        arr = np.asarray(q, dtype=float).reshape(-1)
        if arr.size != self.n_dof:
            raise PostureError(f"{field_name} has {arr.size} values; the model has {self.n_dof} DOFs "
                               f"({', '.join(self.dof_names)})")
        bad = ~np.isfinite(arr)
        if bad.any():
            names = [self.dof_names[i] for i in np.flatnonzero(bad)]
            raise PostureError(f"{field_name} has non-finite angles at {', '.join(names)}")
        if strict:
            tol = 1e-9
            for d, v in zip(self.skeleton.dofs, arr, strict=True):
                if v < d.lower - tol or v > d.upper + tol:
                    raise PostureError(
                        f"{field_name}[{d.name}] = {math.degrees(v):.2f} deg is outside its range of "
                        f"motion [{math.degrees(d.lower):.1f}, {math.degrees(d.upper):.1f}] deg")
        return arr

    def neutral_root_pose(self, root: str = "pelvis") -> np.ndarray:
        """World pose (4x4) of segment ``root`` when the manikin stands neutrally on the floor.

        The neutral standing posture has all angles zero, the soles on the plane z = 0, the
        pelvis frame (mid hip joint centres) above the world origin and the manikin facing +x.
        """
        return self.derived(("neutral_root_pose", root), lambda: self._neutral_root_pose(root)).copy()

    def _neutral_root_pose(self, root: str) -> np.ndarray:
        a = self.anthropometry
        T = np.eye(4)
        T[2, 3] = a.dims["ankle_height"] + a.segments["shank"].length + a.segments["thigh"].length
        if root == "pelvis":
            return T
        Ts = np.asarray(self.functions("pelvis").fk(np.zeros(self.n_dof), T))
        i = self.segment_index(root)
        return Ts[:, 4 * i: 4 * i + 4].copy()

    def _inputs(self, q: Sequence[float] | np.ndarray, root: str,
                T_root: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Checked joint angles and root pose (default: the neutral stance pose of ``root``)."""
        return self.check_q(q), (self.neutral_root_pose(root) if T_root is None else _check_pose(T_root))

    def segment_poses(self, q: Sequence[float] | np.ndarray, *, root: str = "pelvis",
                      T_root: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """World pose (4x4) of every segment for joint angles ``q`` [rad].

        Args:
            q: joint angles.
            root: the segment whose pose is given.
            T_root: its world pose; default :meth:`neutral_root_pose` of ``root``.
        """
        qv, T0 = self._inputs(q, root, T_root)
        Ts = np.asarray(self.functions(root).fk(qv, T0))
        return {n: Ts[:, 4 * i: 4 * i + 4] for i, n in enumerate(self.segment_names)}

    def site_poses(self, q: Sequence[float] | np.ndarray, *, root: str = "pelvis",
                   T_root: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """World pose (4x4) of every contact site for joint angles ``q`` [rad]."""
        qv, T0 = self._inputs(q, root, T_root)
        Ts = self.functions(root).sites_at(qv, T0)
        return {n: Ts[:, 4 * i: 4 * i + 4] for i, n in enumerate(self.site_names)}

    def zero_posture_site_poses(self, *, root: str, T_root: np.ndarray) -> dict[str, np.ndarray]:
        """:meth:`site_poses` at all angles zero (copies of the poses kept for the last
        :data:`ZERO_POSTURE_POSES_KEPT` root poses: a stance's floor region follows from them)."""
        T0 = _check_pose(T_root)
        key = ("zero_posture_site_poses", root, T0.tobytes())
        kept = self._derived.get(key)
        if kept is None:
            kept = self.site_poses(np.zeros(self.n_dof), root=root, T_root=T0)
            older = [k for k in list(self._derived) if isinstance(k, tuple) and k[0] == key[0]]
            for k in older[: max(0, len(older) - ZERO_POSTURE_POSES_KEPT + 1)]:
                self._derived.pop(k, None)
            self._derived[key] = kept
        return {n: T.copy() for n, T in kept.items()}

    def center_of_mass(self, q: Sequence[float] | np.ndarray, *, root: str = "pelvis",
                       T_root: np.ndarray | None = None) -> np.ndarray:
        """Whole-body centre of mass [m] in the world frame."""
        qv, T0 = self._inputs(q, root, T_root)
        return np.asarray(self.functions(root).com(qv, T0)).reshape(3)

    def joint_torques(self, q: Sequence[float] | np.ndarray, *, root: str = "pelvis",
                      T_root: np.ndarray | None = None,
                      site_wrenches: Mapping[str, Sequence[float]] | None = None) -> np.ndarray:
        """Static joint torques [N m] (q order) under gravity and external site wrenches.

        Args:
            q: joint angles [rad].
            root: root segment (its support supplies whatever the other loads leave over).
            T_root: root pose; default :meth:`neutral_root_pose`.
            site_wrenches: per site name, a world force (3 values, [N]) or force and moment
                (6 values, [N] and [N m] about the site origin) applied to the body.
        """
        qv, T0 = self._inputs(q, root, T_root)
        W = self.wrench_matrix(site_wrenches or {})
        return np.asarray(self.functions(root).torques(qv, T0, W)).reshape(-1)

    def effort(self, tau: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """``(lambda_dof, lambda_joint, lambda_overall)`` of joint torques ``tau`` [N m]."""
        t = np.asarray(tau, dtype=float).reshape(-1)
        if t.size != self.n_dof or not np.all(np.isfinite(t)):
            raise PostureError(f"tau must be {self.n_dof} finite torques [N m]")
        lam, lj, lo = self.functions("pelvis").effort(t)
        return np.asarray(lam).reshape(-1), np.asarray(lj).reshape(-1), float(lo)

    def wrench_matrix(self, site_wrenches: Mapping[str, Sequence[float]]) -> np.ndarray:
        """The 6 x n_sites wrench matrix W from a mapping of site name to force (and moment)."""
        W = np.zeros((6, len(self.site_names)))
        for name, w in site_wrenches.items():
            k = self.site_index(name)
            v = np.asarray(w, dtype=float).reshape(-1)
            if v.size not in (3, 6) or not np.all(np.isfinite(v)):
                raise PostureError(f"site_wrenches[{name!r}] must be 3 (force [N]) or 6 (force [N], "
                                   f"moment [N m]) finite numbers, got {w!r}")
            W[: v.size, k] = v
        return W

    # ------------------------------------------------------------------ reporting
    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description of the model (SI units, angles in radians)."""
        sk = self.skeleton
        return {
            "anthropometry": self.anthropometry.to_dict(),
            "segments": [
                {"name": s.name, "type": s.type, "parent": s.parent, "joint": s.joint, "mass_kg": s.mass,
                 "com_m": list(s.com), "inertia_kg_m2": [list(r) for r in s.inertia], "length_m": s.length,
                 "capsule": {"p0_m": list(s.capsule[0]), "p1_m": list(s.capsule[1]), "radius_m": s.capsule[2]}}
                for s in sk.segments
            ],
            "joints": [
                {"name": j.name, "parent": j.parent, "child": j.child, "offset_m": list(j.offset),
                 "dofs": [sk.dofs[i].name for i in j.dofs]}
                for j in sk.joints
            ],
            "dofs": [
                {"name": d.name, "joint": d.joint, "index": d.index, "axis": list(d.axis),
                 "lower_rad": d.lower, "upper_rad": d.upper, "tau_pos_Nm": d.tau_pos, "tau_neg_Nm": d.tau_neg,
                 "rom_source": d.rom_source, "tau_source": d.tau_source}
                for d in sk.dofs
            ],
            "sites": [
                {"name": s.name, "segment": s.segment, "position_m": list(s.position),
                 "rotation": [list(r) for r in s.rotation]}
                for s in sk.sites
            ],
        }


@cache
def _model_of_record(sex: str, stature_m: float, mass_kg: float) -> HumanModel:
    return HumanModel.from_stature_mass(sex, stature_m, mass_kg)


def _check_pose(T: np.ndarray) -> np.ndarray:
    M = np.asarray(T, dtype=float)
    if M.shape != (4, 4) or not np.all(np.isfinite(M)):
        raise PostureError("T_root must be a finite 4x4 homogeneous transform")
    R = M[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
        raise PostureError("T_root's upper-left 3x3 block must be a rotation matrix (orthonormal, det +1)")
    return M


@dataclass(frozen=True)
class Posture:
    """Named joint angles of a model; ``q`` is read-only [rad].

    Attributes:
        names: DOF names, in q order.
        q: joint angles [rad].
    """

    names: tuple[str, ...]
    q: np.ndarray

    def __post_init__(self) -> None:
        arr = np.array(self.q, dtype=float).reshape(-1)
        arr.setflags(write=False)
        object.__setattr__(self, "q", arr)
        if arr.size != len(self.names):
            raise PostureError(f"q has {arr.size} values for {len(self.names)} names")

    @classmethod
    def neutral(cls, model: HumanModel) -> Posture:
        """All angles zero: standing, arms hanging, palms facing the thighs."""
        return cls(model.dof_names, np.zeros(model.n_dof))

    @classmethod
    def from_angles(cls, model: HumanModel, angles: Mapping[str, float], *, degrees: bool = False,
                    strict: bool = False) -> Posture:
        """Posture from named angles (others zero).

        Args:
            model: the manikin.
            angles: DOF name -> angle.
            degrees: the angles are in degrees (converted to radians here).
            strict: require every angle within its ROM.
        """
        q = np.zeros(model.n_dof)
        for name, v in angles.items():
            q[model.dof_index(name)] = math.radians(v) if degrees else v
        return cls(model.dof_names, model.check_q(q, strict=strict))

    def as_dict(self, *, degrees: bool = False) -> dict[str, float]:
        """DOF name -> angle ([rad], or [deg] with ``degrees``)."""
        f = math.degrees if degrees else float
        return {n: f(float(v)) for n, v in zip(self.names, self.q, strict=True)}
