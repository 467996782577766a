"""One problem structure for plane and cylinder supports (issue 16 item 1): the general support form."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from dhm_posture import HumanModel
from dhm_posture.contact import Cylinder, PlanarRegion
from dhm_posture.contact.surfaces import EDGE_CLASS, SupportForm, SurfaceError
from dhm_posture.solve import PosturePredictor, SolverOptions, SupportContact, Target, Task
from dhm_posture.solve.resolve import ResolveSpec

BAR = Cylinder("bar", [0.45, -0.2, 1.0], [0.45, 0.6, 1.0], 0.02, mu=0.6)
TABLE = PlanarRegion.rectangle("table", [0.6, 0.3, 0.9], [0, 0, 1], [1, 0, 0], (0.6, 0.6), mu=0.5)
HEXAGON = PlanarRegion("hex", [0.6, 0.3, 0.9], [0, 0, 1], [1, 0, 0],
                       0.3 * np.array([[math.cos(a), math.sin(a)] for a in np.linspace(0, 2 * math.pi, 7)[:-1]]))
TRIANGLE = PlanarRegion("tri", [0.6, 0.3, 0.9], [0, 0, 1], [1, 0, 0], [[-0.3, -0.3], [0.3, -0.3], [0.0, 0.3]])
PUSH_BAR = Task("r_palm", Target([0.7, -0.3, 1.0], z_axis=[1, 0, 0]), force=[40, 0, 0])
PUSH_TABLE = Task("r_palm", Target([0.65, -0.25, 1.1], z_axis=[1, 0, 0]), force=[50, 0, 0])
GENERAL = SolverOptions(general_supports=True)


def _frame(form: SupportForm, surface: PlanarRegion | Cylinder, params: np.ndarray) -> list[np.ndarray]:
    g = ca.SX.sym("g", form.n_geometry())
    u = ca.SX.sym("u", 2)
    f = ca.Function("frame", [g, u], list(form.symbolic_frame(g, u)))
    return [np.asarray(v) for v in f(form.vector(surface), params)]


def test_plane_and_cylinder_share_the_general_form() -> None:
    forms = {s.name: SupportForm.of(s, general=True) for s in (BAR, TABLE, TRIANGLE, HEXAGON)}
    assert forms["bar"] == forms["table"] == forms["tri"] == SupportForm("general", EDGE_CLASS)
    assert forms["hex"] == SupportForm("general", 2 * EDGE_CLASS)
    # the kind's own form is the old structure
    assert SupportForm.of(TABLE, general=False).key == TABLE.structure_key()
    assert SupportForm.of(BAR, general=False).key == BAR.structure_key()
    with pytest.raises(SurfaceError):
        forms["table"].vector(HEXAGON)   # 6 edges do not fit a 4-edge form


@pytest.mark.parametrize("surface", [BAR, TABLE, TRIANGLE, HEXAGON], ids=lambda s: s.name)
def test_general_frame_is_the_kinds_frame_to_the_bit(surface: PlanarRegion | Cylinder) -> None:
    """A 0/1 blend of the two frames: the same origin and rotation bits as the kind's own; the
    polygon's rows the same, the padding rows (all of a cylinder's) at -1, never active."""
    rng = np.random.default_rng(3)
    own, general = SupportForm.of(surface, general=False), SupportForm.of(surface, general=True)
    lo, hi = surface.param_bounds()
    for _ in range(20):
        params = rng.uniform(lo, hi)
        o1, R1, reg1 = _frame(own, surface, params)
        o2, R2, reg2 = _frame(general, surface, params)
        assert np.array_equal(o1, o2) and np.array_equal(R1, R2)
        n = reg1.size
        assert np.array_equal(reg1.ravel(), reg2.ravel()[:n])
        assert np.all(reg2.ravel()[n:] == -1.0) and reg2.size == general.n_edges


@pytest.fixture(scope="module")
def shared(male: HumanModel) -> tuple[PosturePredictor, dict]:
    pr = PosturePredictor(male)
    out = {"bar": pr.predict(PUSH_BAR, supports=[SupportContact("l_palm", BAR)], options=GENERAL)}
    n = len(pr.problems)
    out["table"] = pr.predict(PUSH_BAR, supports=[SupportContact("l_palm", TABLE)], options=GENERAL)
    out["table_push"] = pr.predict(PUSH_TABLE, supports=[SupportContact("l_palm", TABLE)], options=GENERAL)
    out["added"] = len(pr.problems) - n
    return pr, out


def test_a_plane_and_a_cylinder_support_share_one_problem(shared: tuple[PosturePredictor, dict]) -> None:
    pr, out = shared
    assert out["added"] == 0   # the table solved in the problem built for the bar
    assert pr.problems[-1].key[5][-1] == ("l_palm", ("general", EDGE_CLASS), False)
    for name in ("bar", "table", "table_push"):
        assert out[name].feasible, out[name].reason


def test_shared_problem_contacts_lie_on_their_own_surfaces(shared: tuple[PosturePredictor, dict]) -> None:
    """The analytic contact check: on the cylinder at its radius with a radial normal, on the
    plane inside its polygon with the plane's normal."""
    _, out = shared
    c = next(c for c in out["bar"].contacts if c.site == "l_palm")
    p = np.array(c.position)
    axis_pt = np.array([0.45, p[1], 1.0])
    assert np.linalg.norm(p - axis_pt) == pytest.approx(0.02, abs=1e-6)
    assert np.allclose(c.normal, (p - axis_pt) / 0.02, atol=1e-6)
    for name in ("table", "table_push"):
        c = next(c for c in out[name].contacts if c.site == "l_palm")
        assert np.allclose(c.normal, [0, 0, 1]) and c.position[2] == pytest.approx(0.9, abs=1e-6)
        assert abs(c.position[0] - 0.6) <= 0.3 + 1e-9 and abs(c.position[1] - 0.3) <= 0.3 + 1e-9
        assert c.normal_force > 1.0


def test_shared_problem_gives_the_per_kind_optimum(male: HumanModel, shared: tuple[PosturePredictor, dict]) -> None:
    """The default path (every support in its kind's own form, as before) finds the same optima."""
    _, out = shared
    old = PosturePredictor(male)
    for name, task, surface in (("bar", PUSH_BAR, BAR), ("table_push", PUSH_TABLE, TABLE)):
        r = old.predict(task, supports=[SupportContact("l_palm", surface)])
        assert r.status == out[name].status
        assert r.lambda_overall == pytest.approx(out[name].lambda_overall, rel=1e-6), name
        assert np.allclose(r.contacts[-1].position, out[name].contacts[-1].position, atol=1e-6)
    assert {p.key[5][-1][1] for p in old.problems} == {("plane", 4), ("cylinder", 0)}


def test_start_from_a_result_uses_its_own_surface(shared: tuple[PosturePredictor, dict]) -> None:
    """A warm start made from a plane result in the problem first built for the cylinder takes the
    plane's frame (the problem's own supports are those of its first build)."""
    pr, out = shared
    r = out["table_push"]
    start = pr.start_from(r, ResolveSpec(supports=(SupportContact("l_palm", TABLE),), options=GENERAL))
    assert start.problem is pr.problems[-1]
    kept = pr.warm_start_of(r)
    X = start.problem.X
    i = len(r.contacts) - 1   # the hand: after the stance's floor sole
    assert np.allclose(start.x[X[f"f{i}"]], kept.x[X[f"f{i}"]], atol=1e-6)
