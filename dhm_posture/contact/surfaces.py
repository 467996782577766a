"""Parametric support surfaces (Selvan & Sen 2023, sec. 2.2).

A contact site on a surface is placed by surface parameters: ``(u, v)`` on a bounded planar
region, ``(s, psi)`` (axial position, angle around the axis) on a cylinder. The site's frame has its
z axis along the outward surface normal; the body's contact site must face it (E^z = -T^z).
The rotation phi of the paper's site about the normal is left free: only position and normal
are constrained for support contacts, which is the same as optimising phi without bounds.

Surface geometry enters the optimisation problems as *parameters*, so a surface can be moved or
resized without rebuilding a problem. :class:`SupportForm` says what of a surface is part of the
problem structure: its kind and (for polygons) its number of edges, or (the general form) only the
class of its edge count, a plane and a cylinder then sharing one structure.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Literal

import casadi as ca
import numpy as np

from dhm_posture.errors import DhmPostureError
from dhm_posture.frames import cross

__all__ = ["EDGE_CLASS", "Cylinder", "PlanarRegion", "Surface", "SupportForm", "SurfaceError"]


class SurfaceError(DhmPostureError, ValueError):
    """A support surface is malformed (zero area, non-convex polygon, bad axis, bad friction)."""


def _vec(name: str, v: object, n: int = 3) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.size != n or not np.all(np.isfinite(a)):
        raise SurfaceError(f"{name} must be {n} finite numbers, got {v!r}")
    return a


def _unit(name: str, v: object) -> np.ndarray:
    a = _vec(name, v)
    n = np.linalg.norm(a)
    if n < 1e-9:
        raise SurfaceError(f"{name} must be a non-zero vector")
    return a / n


def _check_mu(mu: float) -> float:
    m = float(mu)
    if not math.isfinite(m) or m < 0:
        raise SurfaceError(f"mu={mu!r}: the friction coefficient must be finite and >= 0")
    return m


@dataclass(frozen=True)
class PlanarRegion:
    """A bounded planar support region.

    Points are ``origin + u * x_axis + v * y_axis``; the region is the convex polygon ``polygon``
    in (u, v) [m] (counter-clockwise seen from the normal side). Use :meth:`rectangle` for a
    rectangle.

    Attributes:
        name: surface name (reported in results).
        origin: a point of the plane [m].
        normal: outward unit normal (the side the body is on).
        x_axis: in-plane unit axis of u (orthogonalised against the normal).
        polygon: (n, 2) convex polygon vertices in (u, v) [m].
        mu: friction coefficient of contacts on this surface.
    """

    name: str
    origin: np.ndarray
    normal: np.ndarray
    x_axis: np.ndarray
    polygon: np.ndarray
    mu: float = 0.5
    kind: Literal["plane"] = field(default="plane", init=False)

    def __post_init__(self) -> None:
        o = _vec(f"surface {self.name!r} origin", self.origin)
        n = _unit(f"surface {self.name!r} normal", self.normal)
        x = _vec(f"surface {self.name!r} x_axis", self.x_axis)
        x = x - n * float(n @ x)
        if np.linalg.norm(x) < 1e-9:
            raise SurfaceError(f"surface {self.name!r}: x_axis must not be parallel to the normal")
        x = x / np.linalg.norm(x)
        poly = np.asarray(self.polygon, dtype=float)
        if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3 or not np.all(np.isfinite(poly)):
            raise SurfaceError(f"surface {self.name!r}: polygon must be (n >= 3, 2) finite (u, v) vertices")
        area = 0.5 * float(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1]))
        if abs(area) < 1e-8:
            raise SurfaceError(f"surface {self.name!r}: the region has zero area; give a polygon or "
                               "rectangle with a positive area [m^2]")
        if area < 0:
            poly = poly[::-1].copy()
        e = np.roll(poly, -1, axis=0) - poly
        cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
        if np.any(cross < -1e-12):
            raise SurfaceError(f"surface {self.name!r}: polygon is not convex; split it into convex regions")
        for a in (o, n, x, poly):
            a.setflags(write=False)
        object.__setattr__(self, "origin", o)
        object.__setattr__(self, "normal", n)
        object.__setattr__(self, "x_axis", x)
        object.__setattr__(self, "polygon", poly)
        object.__setattr__(self, "mu", _check_mu(self.mu))

    @classmethod
    def rectangle(cls, name: str, center: object, normal: object, x_axis: object, size: tuple[float, float],
                  *, mu: float = 0.5) -> PlanarRegion:
        """Rectangle of ``size = (length along x_axis, width)`` [m] centred on ``center``."""
        lx, ly = (float(s) for s in size)
        if not (lx > 0 and ly > 0 and math.isfinite(lx) and math.isfinite(ly)):
            raise SurfaceError(f"surface {name!r}: size={size!r} must be two positive lengths [m] "
                               "(a zero-area region cannot carry a contact)")
        poly = np.array([[-lx / 2, -ly / 2], [lx / 2, -ly / 2], [lx / 2, ly / 2], [-lx / 2, ly / 2]])
        return cls(name, np.asarray(center, float), np.asarray(normal, float), np.asarray(x_axis, float), poly, mu)

    @property
    def y_axis(self) -> np.ndarray:
        """In-plane axis of v (normal x x_axis)."""
        return self._y_axis.copy()

    @functools.cached_property
    def _y_axis(self) -> np.ndarray:
        # the region is immutable: computed once (results, starts and parameters ask for it often)
        return cross(self.normal, self.x_axis)

    @property
    def n_params(self) -> int:
        """Number of contact parameters (u, v)."""
        return 2

    def halfplanes(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` with the region = {(u, v): A @ [u, v] <= b} (rows are outward edge normals)."""
        A, b = self._halfplanes
        return A.copy(), b.copy()

    @functools.cached_property
    def _halfplanes(self) -> tuple[np.ndarray, np.ndarray]:
        p = self.polygon
        e = np.roll(p, -1, axis=0) - p
        nrm = np.column_stack([e[:, 1], -e[:, 0]])
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        return nrm, np.sum(nrm * p, axis=1)

    def param_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Box bounds of (u, v): the polygon's bounding box."""
        return self.polygon.min(axis=0), self.polygon.max(axis=0)

    def param_center(self) -> np.ndarray:
        """(u, v) of the polygon's vertex mean (a point inside a convex polygon)."""
        return self.polygon.mean(axis=0)

    def geometry_vector(self) -> np.ndarray:
        """The numbers the optimisation problem takes as parameters: origin, x axis, normal,
        then the half-planes (A row-wise, b)."""
        A, b = self.halfplanes()
        return np.concatenate([self.origin, self.x_axis, self.normal, A.ravel(), b])

    def n_geometry(self) -> int:
        """Length of :meth:`geometry_vector`."""
        return 9 + 3 * self.polygon.shape[0]

    def structure_key(self) -> tuple[str, int]:
        """What fixes the problem structure: the kind and the number of edges."""
        return ("plane", int(self.polygon.shape[0]))

    @staticmethod
    def symbolic_frame(geom: ca.SX | ca.MX, params: ca.SX | ca.MX, n_edges: int):
        """Target origin, rotation (columns x, y, z) and the region constraints ``A p - b <= 0``."""
        o, x, n = geom[0:3], geom[3:6], geom[6:9]
        y = ca.cross(n, x)
        A = ca.reshape(geom[9: 9 + 2 * n_edges], 2, n_edges).T
        b = geom[9 + 2 * n_edges: 9 + 3 * n_edges]
        u, v = params[0], params[1]
        origin = o + u * x + v * y
        return origin, ca.horzcat(x, y, n), ca.mtimes(A, params[0:2]) - b

    def frame(self, params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Numeric target origin and rotation for parameters (u, v)."""
        u, v = float(params[0]), float(params[1])
        return (self.origin + u * self.x_axis + v * self.y_axis,
                np.column_stack([self.x_axis, self.y_axis, self.normal]))


@dataclass(frozen=True)
class Cylinder:
    """A cylindrical support (rail, bar, tube) of radius ``radius`` around the axis p1 -> p2.

    Contact parameters are ``s`` (axial distance from p1, [m]) and ``psi`` (angle around the axis
    [rad], 0 along ``ref`` — the component of world +z orthogonal to the axis, or world +x for a
    vertical cylinder). The outward normal at (s, psi) is radial.

    Attributes:
        name: surface name.
        p1, p2: axis end points [m].
        radius: [m].
        mu: friction coefficient.
        psi_range: allowed angle range [rad] (default: all around).
    """

    name: str
    p1: np.ndarray
    p2: np.ndarray
    radius: float
    mu: float = 0.5
    psi_range: tuple[float, float] = (-math.pi, math.pi)
    kind: Literal["cylinder"] = field(default="cylinder", init=False)

    def __post_init__(self) -> None:
        p1 = _vec(f"cylinder {self.name!r} p1", self.p1)
        p2 = _vec(f"cylinder {self.name!r} p2", self.p2)
        if np.linalg.norm(p2 - p1) < 1e-6:
            raise SurfaceError(f"cylinder {self.name!r}: p1 and p2 coincide; the axis needs a length > 0")
        r = float(self.radius)
        if not (math.isfinite(r) and r > 0):
            raise SurfaceError(f"cylinder {self.name!r}: radius={self.radius!r} must be > 0 [m]")
        lo, hi = (float(a) for a in self.psi_range)
        if not lo < hi:
            raise SurfaceError(f"cylinder {self.name!r}: psi_range must be (low, high) with low < high [rad]")
        for a in (p1, p2):
            a.setflags(write=False)
        object.__setattr__(self, "p1", p1)
        object.__setattr__(self, "p2", p2)
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "mu", _check_mu(self.mu))
        object.__setattr__(self, "psi_range", (lo, hi))

    @property
    def axis(self) -> np.ndarray:
        """Unit axis p1 -> p2."""
        d = self.p2 - self.p1
        return d / np.linalg.norm(d)

    @property
    def length(self) -> float:
        """Axis length [m]."""
        return float(np.linalg.norm(self.p2 - self.p1))

    def reference(self) -> np.ndarray:
        """Unit radial direction of psi = 0."""
        a = self.axis
        up = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        r = up - a * float(a @ up)
        return r / np.linalg.norm(r)

    @property
    def n_params(self) -> int:
        """Number of contact parameters (s, psi)."""
        return 2

    def param_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of (s, psi)."""
        return np.array([0.0, self.psi_range[0]]), np.array([self.length, self.psi_range[1]])

    def param_center(self) -> np.ndarray:
        """Mid-axis, middle of the psi range."""
        return np.array([0.5 * self.length, 0.5 * (self.psi_range[0] + self.psi_range[1])])

    def geometry_vector(self) -> np.ndarray:
        """Parameters of the problem: p1, axis, reference direction, radius."""
        return np.concatenate([self.p1, self.axis, self.reference(), [self.radius]])

    def n_geometry(self) -> int:
        """Length of :meth:`geometry_vector`."""
        return 10

    def structure_key(self) -> tuple[str, int]:
        """Kind (all cylinders share one structure)."""
        return ("cylinder", 0)

    @staticmethod
    def symbolic_frame(geom: ca.SX | ca.MX, params: ca.SX | ca.MX, n_edges: int = 0):
        """Target origin, rotation (x = axis, z = radial normal) and no extra region constraints."""
        p1, a, e1, r = geom[0:3], geom[3:6], geom[6:9], geom[9]
        e2 = ca.cross(a, e1)
        s, psi = params[0], params[1]
        nrm = ca.cos(psi) * e1 + ca.sin(psi) * e2
        origin = p1 + s * a + r * nrm
        return origin, ca.horzcat(a, ca.cross(nrm, a), nrm), ca.SX(0, 1) if isinstance(geom, ca.SX) else ca.MX(0, 1)

    def frame(self, params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Numeric target origin and rotation for parameters (s, psi)."""
        s, psi = float(params[0]), float(params[1])
        a, e1 = self.axis, self.reference()
        e2 = np.cross(a, e1)
        nrm = math.cos(psi) * e1 + math.sin(psi) * e2
        return self.p1 + s * a + self.radius * nrm, np.column_stack([a, np.cross(nrm, a), nrm])


Surface = PlanarRegion | Cylinder

#: the general support form pads a polygon's edge count up to a multiple of this (a cylinder has
#: the smallest class): rectangles and triangles share one structure with cylinders, 5-8 edges the next
EDGE_CLASS = 4


@dataclass(frozen=True)
class SupportForm:
    """How a support surface enters a problem structure: its symbolic frame and geometry vector.

    ``kind`` ``"plane"`` / ``"cylinder"``: that kind's own frame and geometry (an ``n_edges`` polygon).
    ``"general"``: one frame for both kinds, the kind selected by the geometry's first number k
    (0: plane, 1: cylinder). The origin and rotation are ``(1 - k) plane + k cylinder``: for finite
    geometry the same values, to the bit, as the kind's own frame (the other kind's block is zeros).
    The polygon's half-planes are padded to ``n_edges`` rows ``0 u + 0 v - 1 <= 0``, never active; a
    cylinder's are all such rows and its (s, psi) ranges stay variable bounds.
    """

    kind: Literal["plane", "cylinder", "general"]
    n_edges: int

    @classmethod
    def of(cls, surface: Surface, *, general: bool) -> SupportForm:
        """The general form (polygon edges padded to :data:`EDGE_CLASS` multiples) or the kind's own."""
        n = int(surface.polygon.shape[0]) if isinstance(surface, PlanarRegion) else 0
        if general:
            return cls("general", EDGE_CLASS * max(1, math.ceil(n / EDGE_CLASS)))
        return cls(surface.kind, n)

    @property
    def key(self) -> tuple[str, int]:
        """The part of a problem's structure key (kind and edge count)."""
        return (self.kind, self.n_edges)

    def n_geometry(self) -> int:
        """Length of :meth:`vector`: kind flag, plane block (9 + 3 n_edges), cylinder block (10)."""
        if self.kind != "general":
            return 9 + 3 * self.n_edges if self.kind == "plane" else 10
        return 1 + 9 + 3 * self.n_edges + 10

    def vector(self, surface: Surface) -> np.ndarray:
        """The geometry parameters of ``surface`` in this form."""
        if self.kind != "general":
            if surface.structure_key() != self.key:
                raise SurfaceError(f"surface {surface.name!r} is not of the form {self.key}")
            return surface.geometry_vector()
        n = self.n_edges
        plane, cyl = np.zeros(9 + 3 * n), np.zeros(10)
        plane[9 + 2 * n:] = 1.0   # padding rows: 0 <= 1
        if isinstance(surface, PlanarRegion):
            m = surface.polygon.shape[0]
            if m > n:
                raise SurfaceError(f"surface {surface.name!r}: {m} edges, the form has {n}")
            A, b = surface.halfplanes()
            plane[0:9] = np.concatenate([surface.origin, surface.x_axis, surface.normal])
            plane[9: 9 + 2 * m] = A.ravel()
            plane[9 + 2 * n: 9 + 2 * n + m] = b
            return np.concatenate([[0.0], plane, cyl])
        return np.concatenate([[1.0], plane, surface.geometry_vector()])

    def symbolic_frame(self, geom: ca.SX, params: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
        """Target origin, rotation (columns x, y, z = normal) and region rows ``<= 0``."""
        if self.kind == "plane":
            return PlanarRegion.symbolic_frame(geom, params, self.n_edges)
        if self.kind == "cylinder":
            return Cylinder.symbolic_frame(geom, params)
        n, k = self.n_edges, geom[0]
        o_p, R_p, region = PlanarRegion.symbolic_frame(geom[1: 10 + 3 * n], params, n)
        o_c, R_c, _ = Cylinder.symbolic_frame(geom[10 + 3 * n: 20 + 3 * n], params)
        return (1 - k) * o_p + k * o_c, (1 - k) * R_p + k * R_c, region
