"""The main job on the shipped scenarios (issue 4 acceptance): alternatives, supports, collisions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from dhm_posture.environment.alternatives import PostureSet, find_postures
from dhm_posture.environment.proximity import mesh_distance
from dhm_posture.environment.collision import CollisionChecker
from dhm_posture.environment.meshes import Environment
from dhm_posture.environment.selection import monitored_joints
from dhm_posture.scenario import load_scenario
from dhm_posture.solve import Target, Task
from dhm_posture.solve.pipeline import predictor_for

ENV = Path(__file__).resolve().parents[1] / "environments"


def _torso(r):
    return max(r.lambda_joint[j] for j in ("lumbar", "thoracic"))


@pytest.fixture(scope="module")
def scenario_runs():
    runs = {}

    def run(name: str) -> tuple[object, PostureSet]:
        if name not in runs:
            b = load_scenario(ENV / f"{name}.yaml").build()
            runs[name] = (b, find_postures(b.model, b.task, b.environment, stance=b.stance, options=b.options,
                                           selection=b.selection))
        return runs[name]
    return run


def _no_penetration(b, ps: PostureSet) -> None:
    """Independent coal check: no feasible posture penetrates an object deeper than 5 mm except at
    its designated contacts (support site's segment on the support's object, the wrist end of the
    forearm for palms; the task segment (and forearm) on the object holding the target; sitting:
    pelvis and thighs on the seat)."""
    checker = CollisionChecker(b.model, b.environment)
    task_seg = b.model.site(b.task.end_effector).segment
    for a in ps.feasible:
        allowed = set()
        for c in a.result.contacts:
            seg = b.model.site(c.site).segment
            obj = c.surface.split("/plane")[0].split("/cylinder")[0].split("#")[0]
            if obj in b.environment.names():
                allowed |= {(seg, obj), (seg.replace("hand", "forearm"), obj)}
        for o in b.environment.objects:
            if mesh_distance(o.mesh, b.task.target.position) <= 0.03:
                allowed |= {(task_seg, o.name), (task_seg.replace("hand", "forearm"), o.name),
                            ("pelvis", o.name), ("r_thigh", o.name), ("l_thigh", o.name)}
        depth = checker.max_depth(a.result.segment_frames, allowed=allowed)
        assert depth <= 0.005, (a.id, a.supports, depth)


def test_a_reach_over_box(scenario_runs):
    b, ps = scenario_runs("a_reach_over_box")
    assert ps.support_needed
    assert ps.alternatives[0].supports == [] and ps.alternatives[0].result.feasible
    used = {s.split("@")[1] for a in ps.alternatives for s in a.supports}
    assert "box/plane1" in used or any(u.startswith("box/") for u in used)      # the box top
    assert any(u.startswith("table/") for u in used)                            # the table top
    supported = [a for a in ps.feasible if a.supports]
    assert supported, [(a.id, a.supports, a.result.reason) for a in ps.alternatives]
    base = ps.alternatives[0].result
    for a in supported:
        assert a.result.lambda_overall < base.lambda_overall
        assert _torso(a.result) < _torso(base)
    # the paper's Fig. 9b and 9c: foot on the box; foot on the box and hand on the table
    kinds = [sorted(s.split("@")[0] + "@" + s.split("@")[1].split("/")[0] for s in a.supports) for a in supported]
    assert ["l_sole@box"] in kinds, kinds
    assert ["l_palm@table", "l_sole@box"] in kinds, kinds
    assert len(ps.feasible) >= 3
    # support forces are real: the box and the table carry load
    best = supported[0].result
    assert all(c.normal_force > 1.0 for c in best.contacts if c.surface != "floor")
    _no_penetration(b, ps)


def test_c_chair_with_armrests(scenario_runs):
    b, ps = scenario_runs("c_chair_armrests")
    assert ps.support_needed and monitored_joints(b.task) == ("r_knee", "l_knee")
    armrest = [a for a in ps.feasible if any("armrest_left" in s or "armrest_right" in s for s in a.supports)]
    assert armrest
    both = [a for a in armrest if {s.split("@")[0] for s in a.supports} == {"l_palm", "r_palm"}]
    assert both, [(a.id, a.supports) for a in armrest]
    for a in both:
        assert a.result.task_position_error_m <= 1e-3
    _no_penetration(b, ps)


def test_d_box_with_bar(scenario_runs):
    b, ps = scenario_runs("d_box_with_bar")
    bar = [a for a in ps.feasible if any("cylinder" in s for s in a.supports)]
    assert bar
    # the cylinder carries a real force within its friction cone
    c = next(c for c in bar[0].result.contacts if "cylinder" in c.surface)
    assert c.normal_force > 1.0 and c.friction_angle_deg <= np.degrees(np.arctan(c.mu)) + 1e-6
    _no_penetration(b, ps)
    # a hand on the bar in some sets, on a bar post in others: the hands in the general support form,
    # one structure per set of hand sites and keep-out slot count (3 x 2; 12 with one per surface kind)
    general = [p for p in predictor_for(b.model).problems if any(f.kind == "general" for f in p.forms)]
    assert len(general) == 6


def test_unstable_reach_without_surfaces_is_no_feasible_posture(male):
    far = trimesh.creation.box(extents=(0.3, 0.3, 0.3))
    far.apply_translation([6.0, 6.0, 0.15])
    env = Environment.from_meshes({"far_box": far})
    # 1.5 m in front, 0.6 m high: kinematically reachable only by tipping over
    ps = find_postures(male, Task("r_palm", Target([1.5, -0.1, 0.6])), env)
    assert ps.status == "infeasible"
    assert ps.reason.startswith("no feasible posture")
    assert not ps.feasible
    assert ps.support_needed and "balance" in ps.support_reason
    assert ps.alternatives[0].result.reason_code == "unstable"


def test_b_vertical_face_used_at_different_places(scenario_runs):
    b, ps = scenario_runs("b_constrained_workstation")
    assert ps.support_needed
    on_vertical: dict[str, list] = {}
    for a in ps.feasible:
        for c in a.result.contacts:
            if c.site == "l_palm" and abs(c.normal[2]) < 0.05:          # a vertical face
                face = c.surface.split("#")[0]
                on_vertical.setdefault(face, []).append((c.surface, np.asarray(c.position)))
    assert on_vertical, [(a.id, a.supports) for a in ps.alternatives]
    face, uses = max(on_vertical.items(), key=lambda kv: len(kv[1]))
    assert len({u[0] for u in uses}) >= 3, uses                          # three support regions of one face
    assert max(np.linalg.norm(u[1] - v[1]) for u in uses for v in uses) >= 0.3   # far apart on it
    base = ps.alternatives[0].result
    for a in ps.feasible:
        if a.supports:
            assert a.result.lambda_overall < base.lambda_overall
    _no_penetration(b, ps)
