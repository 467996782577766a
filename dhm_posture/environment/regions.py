"""Maximum-area rectangular support regions inside a planar feature (Selvan & Sen 2023, sec. 3.4).

For a target site (s*, t*) on a planar feature, the support region is the rectangle of maximum
area that contains the site and lies inside the feature's bounding polygons. The rectangle is
axis-aligned in the feature's (u, v) frame and limited to a neighbourhood of the site (so that
target sites on different edges of one face give different regions, as in the paper's Fig. 8
and Fig. 11).

* Convex faces (no holes): the rectangle [u0, u1] x [v0, v1] lies inside a convex polygon iff
  its four corners do, so maximising ``log(u1 - u0) + log(v1 - v0)`` under the corners' linear
  constraints is a concave program; it is solved with IPOPT through CasADi (exact derivatives).
* Other faces (holes, re-entrant corners): a greedy expansion — each side of a small square
  around the site is pushed out by bisection, in turn, as far as the rectangle stays inside the
  face (shapely); a documented heuristic that finds a maximal (not necessarily maximum)
  rectangle.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import shapely
import shapely.ops

from dhm_posture.contact.surfaces import PlanarRegion
from dhm_posture.environment.features import PlanarFeature

__all__ = ["Rectangle", "max_area_rectangle", "support_region"]


@dataclass(frozen=True)
class Rectangle:
    """An axis-aligned rectangle in a feature's (u, v) frame [m]."""

    u0: float
    u1: float
    v0: float
    v1: float

    @property
    def area(self) -> float:
        return (self.u1 - self.u0) * (self.v1 - self.v0)

    @property
    def center(self) -> np.ndarray:
        return np.array([0.5 * (self.u0 + self.u1), 0.5 * (self.v0 + self.v1)])

    @property
    def size(self) -> tuple[float, float]:
        return (self.u1 - self.u0, self.v1 - self.v0)

    def polygon(self) -> shapely.Polygon:
        return shapely.box(self.u0, self.v0, self.u1, self.v1)


def _convex_rectangle(poly: shapely.Polygon, site: np.ndarray) -> Rectangle | None:
    ring = np.asarray(shapely.geometry.polygon.orient(poly, 1.0).exterior.coords)[:-1]
    e = np.roll(ring, -1, axis=0) - ring
    nrm = np.column_stack([e[:, 1], -e[:, 0]])
    ln = np.linalg.norm(nrm, axis=1)
    keep = ln > 1e-12
    A = nrm[keep] / ln[keep, None]
    b = np.sum(A * ring[keep], axis=1)
    z = ca.SX.sym("z", 4)  # u0, u1, v0, v1
    corners = [(z[0], z[2]), (z[1], z[2]), (z[1], z[3]), (z[0], z[3])]
    g = ca.vertcat(*[ca.mtimes(ca.DM(A), ca.vertcat(cu, cv)) - ca.DM(b) for cu, cv in corners])
    g = ca.vertcat(g, z[0] - site[0], site[0] - z[1], z[2] - site[1], site[1] - z[3])
    f = -(ca.log(z[1] - z[0]) + ca.log(z[3] - z[2]))
    solver = ca.nlpsol("max_rect", "ipopt", {"x": z, "f": f, "g": g},
                       {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-9}, "print_time": False,
                        "error_on_fail": False})
    d = 1e-4
    sol = solver(x0=[site[0] - d, site[0] + d, site[1] - d, site[1] + d], lbg=-np.inf, ubg=0.0)
    u0, u1, v0, v1 = (float(v) for v in np.asarray(sol["x"]).ravel())
    if not solver.stats()["success"] or u1 - u0 <= 0 or v1 - v0 <= 0:
        return None
    e = 1e-6  # the interior-point solution may touch the edges to ~1e-9 from outside
    return Rectangle(u0 + e, u1 - e, v0 + e, v1 - e)


def _greedy_rectangle(poly: shapely.Polygon, site: np.ndarray, start: float, rounds: int = 6) -> Rectangle | None:
    prepared = poly
    shapely.prepare(prepared)
    r = [site[0] - start, site[0] + start, site[1] - start, site[1] + start]
    if not prepared.contains(shapely.box(r[0], r[2], r[1], r[3])):
        return None
    minx, miny, maxx, maxy = poly.bounds
    limits = [minx, maxx, miny, maxy]
    for _ in range(rounds):
        for side in range(4):
            lo, hi = r[side], limits[side]
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                t = list(r)
                t[side] = mid
                if prepared.contains(shapely.box(t[0], t[2], t[1], t[3])):
                    lo = mid
                else:
                    hi = mid
                if abs(hi - lo) < 1e-4:
                    break
            r[side] = lo
    return Rectangle(r[0], r[1], r[2], r[3])


def max_area_rectangle(polygon: shapely.Polygon, site: np.ndarray, *, half_size: float | None = None,
                       inset: float = 0.0, min_side: float = 0.02) -> Rectangle | None:
    """The maximum-area axis-aligned rectangle inside ``polygon`` that contains ``site``.

    Args:
        polygon: the face in (u, v) [m] (holes allowed).
        site: the target site (u, v) [m]; moved to the nearest point at least ``min_side / 2``
            inside the face when it lies on or outside the boundary.
        half_size: limit the rectangle to the square ``site +- half_size`` [m] (None: no limit).
        inset: shrink the face by this margin first [m] (room for the contacting body part).
        min_side: rectangles with a side shorter than this [m] are rejected (None returned).

    Returns:
        The rectangle, or ``None`` when no rectangle of at least ``min_side`` fits.
    """
    site = np.asarray(site, dtype=float).reshape(2)
    face = polygon.buffer(-inset) if inset > 0 else polygon
    if face.is_empty:
        return None
    pin = shapely.Point(site)
    inner = face.buffer(-0.5 * min_side)
    if inner.is_empty:
        return None
    if not inner.contains(pin):
        near = shapely.ops.nearest_points(inner, pin)[0]
        q = np.array([near.x, near.y])
        # step a little further in (on the way from the site to its nearest point) so the start fits
        d = q - site
        site = q + 1e-3 * d / max(float(np.linalg.norm(d)), 1e-12)
        if not inner.contains(shapely.Point(site)):
            site = q if inner.buffer(1e-9).contains(shapely.Point(q)) else \
                np.array(inner.representative_point().coords[0])
        pin = shapely.Point(site)
    if half_size is not None:
        face = face.intersection(shapely.box(site[0] - half_size, site[1] - half_size,
                                             site[0] + half_size, site[1] + half_size))
    if isinstance(face, shapely.MultiPolygon | shapely.GeometryCollection):
        parts = [g for g in getattr(face, "geoms", []) if isinstance(g, shapely.Polygon) and g.buffer(1e-9).contains(pin)]
        if not parts:
            return None
        face = parts[0]
    if not isinstance(face, shapely.Polygon) or face.is_empty:
        return None
    convex = len(face.interiors) == 0 and face.area >= face.convex_hull.area * (1 - 1e-9)
    rect = _convex_rectangle(face, site) if convex else None
    if rect is None:
        rect = _greedy_rectangle(face, site, 0.49 * min_side)
    if rect is None or min(rect.size) < min_side * (1 - 1e-6):
        return None
    return rect


def support_region(feature: PlanarFeature, site_uv: np.ndarray, *, name: str, mu: float = 0.5,
                   half_size: float | None = 0.25, inset: float = 0.0, min_side: float = 0.04,
                   polygon: shapely.Polygon | None = None) -> tuple[PlanarRegion, np.ndarray] | None:
    """The solver's support surface around a target site on a planar feature.

    ``polygon`` replaces the feature's own polygon (in its (u, v) frame), e.g. the part of the face
    below some height. Returns ``(region, initial)``: a :class:`~dhm_posture.contact.PlanarRegion` rectangle
    (centred in its own frame, axes of the feature) and the target site's (u, v) in the region's
    parameters, or ``None`` when no region fits.
    """
    face = feature.polygon if polygon is None else polygon
    if face.is_empty or not isinstance(face, shapely.Polygon):
        return None
    rect = max_area_rectangle(face, site_uv, half_size=half_size, inset=inset, min_side=min_side)
    if rect is None:
        return None
    center = feature.to_world(rect.center)[0]
    region = PlanarRegion.rectangle(name, center, feature.normal, feature.x_axis, rect.size, mu=mu)
    lo = np.array([rect.u0, rect.v0]) - rect.center
    hi = np.array([rect.u1, rect.v1]) - rect.center
    initial = np.clip(np.asarray(site_uv, float) - rect.center, 0.9 * lo, 0.9 * hi)
    return region, initial
