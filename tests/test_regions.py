"""Maximum-area support regions (sec. 3.4) against analytic optima."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from dhm_posture.environment.features import PlanarFeature
from dhm_posture.environment.regions import max_area_rectangle, support_region


def test_rectangle_face_is_its_own_maximum():
    r = max_area_rectangle(shapely.box(0, 0, 1.0, 0.6), [0.2, 0.3])
    assert r.area == pytest.approx(0.6, rel=1e-4)


def test_right_triangle_maximum_is_a_quarter_of_the_legs_product():
    # the largest axis-aligned rectangle in the triangle (0,0),(a,0),(0,b) has area a*b/4
    r = max_area_rectangle(shapely.Polygon([(0, 0), (1.0, 0), (0, 0.8)]), [0.1, 0.1])
    assert r.area == pytest.approx(0.2, rel=1e-4)
    assert r.size == pytest.approx((0.5, 0.4), rel=1e-3)


def test_neighbourhood_limit_and_site_inside():
    r = max_area_rectangle(shapely.box(0, 0, 2, 2), [0.3, 1.0], half_size=0.25)
    assert r.area == pytest.approx(0.25, rel=1e-3)
    assert r.u0 <= 0.3 <= r.u1 and r.v0 <= 1.0 <= r.v1


def test_face_with_hole_and_l_shape_stay_inside():
    holed = shapely.Polygon([(0, 0), (2, 0), (2, 2), (0, 2)], [[(0.5, 0.5), (1.5, 0.5), (1.5, 1.5), (0.5, 1.5)]])
    r = max_area_rectangle(holed, [0.25, 1.0])
    assert holed.buffer(1e-9).contains(r.polygon())
    assert r.area == pytest.approx(1.0, rel=1e-3)       # the 0.5 x 2 strip
    ell = shapely.Polygon([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)])
    r = max_area_rectangle(ell, [0.5, 1.5])
    assert ell.buffer(1e-9).contains(r.polygon())
    assert r.area == pytest.approx(2.0, rel=1e-3)       # the 1 x 2 arm through the site


def test_site_outside_is_pulled_in_and_tiny_face_rejected():
    r = max_area_rectangle(shapely.box(0, 0, 1, 1), [1.5, 0.5])
    assert r is not None and r.u1 <= 1 + 1e-6
    assert max_area_rectangle(shapely.box(0, 0, 0.01, 0.01), [0.005, 0.005], min_side=0.02) is None


def test_support_region_world_placement():
    f = PlanarFeature("t/plane0", "t", origin=[1, 0, 0.75], normal=[0, 0, 1], x_axis=[1, 0, 0],
                      outline=[[-0.3, -0.5], [0.3, -0.5], [0.3, 0.5], [-0.3, 0.5]])
    region, init = support_region(f, np.array([0.0, 0.0]), name="r", half_size=None)
    assert region.origin == pytest.approx([1, 0, 0.75], abs=1e-5)
    assert np.allclose(region.normal, [0, 0, 1])
    lo, hi = region.param_bounds()
    assert hi - lo == pytest.approx([0.6, 1.0], abs=1e-4)
    assert init == pytest.approx([0, 0], abs=1e-5)
