"""The main job: a task in a workstation -> ranked alternative (supported) postures.

``find_postures`` solves the task without auxiliary support, decides whether support is needed
(sec. 3.2.1), selects feasible and reachable support features (sec. 3.2-3.3), builds target sites,
support regions and contact sets (sec. 3.4), solves every contact set with the three-stage
solver (collision-checked), drops infeasible ones and near-duplicates and ranks the rest by
lambda_overall.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from dhm_posture.contact.surfaces import PlanarRegion, SupportForm
from dhm_posture.environment.collision import CollisionChecker
from dhm_posture.environment.extraction import extract_features
from dhm_posture.environment.features import FeatureSet
from dhm_posture.environment.meshes import Environment
from dhm_posture.environment.proximity import objects_near
from dhm_posture.environment.selection import (
    SEATED_SITES,
    ContactSet,
    SelectionError,
    SelectionOptions,
    contact_sets,
    counter_moment,
    feasible_features,
    limb_reach,
    monitored_joints,
    reachable_features,
    support_candidates,
    support_need,
)
from dhm_posture.model.human import HumanModel
from dhm_posture.solve.inputs import all_supports
from dhm_posture.solve.parallel import assign, map_grouped
from dhm_posture.solve.pipeline import PosturePredictor, predictor_for
from dhm_posture.solve.problem import structure_key
from dhm_posture.solve.result import PostureResult
from dhm_posture.solve.task import KeepOut, SolverOptions, Stance, SupportContact, Task, TaskDefinitionError

__all__ = ["Alternative", "PostureSet", "find_postures", "write_results"]


@dataclass
class Alternative:
    """One posture of a :class:`PostureSet`.

    Attributes:
        id: short identifier: ``"p0"`` is the unsupported posture, ``"p1"``, ``"p2"``, ... the
            feasible supported postures in rank order, then the rejected contact sets.
        supports: ``"<body site>@<support region>"`` for every auxiliary support used (empty:
            none); a region is ``"<feature>#<k>"``, the k-th target site on that feature.
        result: the solver's result.
        rank: 0 for the best (lowest lambda_overall among the feasible ones); -1 when infeasible.
        collision_depth_m: deepest body-environment penetration outside designated contacts [m].
    """

    id: str
    supports: list[str]
    result: PostureResult
    rank: int = -1
    collision_depth_m: float = 0.0

    def summary(self) -> dict[str, Any]:
        """The row of ``summary.json``."""
        r = self.result
        return {"id": self.id, "status": r.status, "reason": r.reason, "supports": list(self.supports),
                "lambda_overall": _num(r.lambda_overall), "zmp_margin_m": _num(r.fsr_margin_m),
                "equilibrium_margin": _num(r.equilibrium_margin), "rank": self.rank,
                "collision_depth_m": _num(self.collision_depth_m), "file": f"posture_{self.id}.json",
                "ergonomics": _ergonomics(r)}


@dataclass
class PostureSet:
    """All postures found for a task.

    Attributes:
        status: ``"feasible"`` when at least one posture is feasible, else ``"infeasible"``.
        reason: why none is feasible (``"no feasible posture: ..."``), else empty.
        support_needed: the unsupported posture is unstable, over a joint's strength, over the
            effort threshold, or collides with the workstation (see
            :func:`~dhm_posture.environment.selection.support_need`).
        support_reason: why support is needed (``"balance: ..."``, ``"strength: ..."``,
            ``"effort: ..."``, ``"collision: ..."``) or why not (``"not needed: lumbar effort 0.21
            is within the threshold 0.3 and the posture is stable (...)"``); empty when the
            unsupported posture is unreachable (``reason`` then says so).
        alternatives: the unsupported posture first (whatever its status), then the feasible
            supported ones by rank.
        rejected: the supported contact sets that gave no feasible posture (infeasible, colliding,
            no benefit), with their reasons, for inspection.
        features: names of the support features considered (after the distance filter).
        timings_s: wall time per step [s].
    """

    status: str
    reason: str = ""
    support_needed: bool = False
    support_reason: str = ""
    alternatives: list[Alternative] = field(default_factory=list)
    rejected: list[Alternative] = field(default_factory=list)
    features: list[str] = field(default_factory=list)
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def feasible(self) -> list[Alternative]:
        """The feasible alternatives, best first."""
        return sorted((a for a in self.alternatives if a.result.feasible), key=lambda a: a.rank)

    def summary(self) -> list[dict[str, Any]]:
        """The list written as ``summary.json``."""
        return [a.summary() for a in self.alternatives]


def _ergonomics(r: PostureResult) -> dict[str, Any]:
    """Low back and percent capable of ``r`` (as stored with it, else computed; see :mod:`dhm_posture.assess.ergonomic_summary`)."""
    from dhm_posture.assess.ergonomic_summary import ergonomic_summary

    return dict(r.ergonomics) or ergonomic_summary(r).to_dict()


def _num(v: float) -> float | None:
    return float(v) if v is not None and math.isfinite(v) else None


def write_results(postures: PostureSet, out_dir: str | Path) -> Path:
    """Write ``summary.json`` (the alternatives), ``run.json`` (support decision, features,
    timings and the rejected contact sets with their reasons) and one ``posture_<id>.json`` per
    posture (rejected ones included) into ``out_dir``. Each alternative's result gains its
    ``ergonomics`` (low back and percent capable, :mod:`dhm_posture.assess.ergonomic_summary`),
    which the summary rows and posture files carry.

    Files are written to temporary names first and renamed, so an interrupted run leaves no
    half-written file. Returns the folder.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    def put(name: str, text: str) -> None:
        tmp = out / (name + ".tmp")
        tmp.write_text(text)
        tmp.replace(out / name)

    for a in (*postures.alternatives, *postures.rejected):  # computed once, kept with the result
        a.result = replace(a.result, ergonomics=_ergonomics(a.result))
    for a in postures.alternatives:
        put(f"posture_{a.id}.json", a.result.to_json(indent=1))
    put("summary.json", json.dumps(postures.summary(), indent=1))
    for a in postures.rejected:
        put(f"posture_{a.id}.json", a.result.to_json(indent=1))
    meta = {k: v for k, v in asdict(postures).items() if k not in ("alternatives", "rejected")}
    meta["rejected"] = [a.summary() for a in postures.rejected]
    put("run.json", json.dumps(meta, indent=1))
    return out



#: keep-out slots of the problems solved with collision constraints (two per separating plane)
KEEP_OUT_SLOTS = 16
#: iterate-and-constrain rounds of the collision loop
COLLISION_ROUNDS = 3
#: default starting postures of a collision round after the colliding posture it repairs (its
#: half-spaces are linearised there; ``SolverOptions.starts`` of the plain solves is 3): on the six
#: shipped scenarios every round that met its targets did so from the colliding posture
COLLISION_ROUND_STARTS = 1


class _Solver:
    """Solves one contact set with the iterate-and-constrain collision loop."""

    def __init__(self, model: HumanModel, predictor: PosturePredictor, options: SolverOptions,
                 checker: CollisionChecker | None, selection: SelectionOptions, task: Task,
                 environment: Environment) -> None:
        self.model, self.predictor, self.options = model, predictor, options
        self.checker, self.selection, self.task = checker, selection, task
        self.target_objects: tuple[str, ...] = ()
        if checker is not None:
            # the object the task target lies on is touched by the task's segment by design
            self.target_objects = tuple(objects_near(environment, task.target.position, 0.03))

    def allowed(self, supports: Sequence[SupportContact], objects: Sequence[str]) -> list[tuple[str, str]]:
        m = self.model
        out = []
        task_seg = m.site(self.task.end_effector).segment
        seated = self.task.end_effector in SEATED_SITES
        hand_task = self.task.end_effector.endswith(("_palm", "_grip"))
        for o in self.target_objects:
            out.append((task_seg, o))
            if hand_task:   # the wrist end of the forearm, as for palm supports
                out.append((task_seg.replace("hand", "forearm"), o))
            if seated:   # sitting: pelvis and thighs rest on the seat
                out += [("pelvis", o), ("r_thigh", o), ("l_thigh", o)]
        for c, o in zip(supports, objects, strict=True):
            seg = m.site(c.site).segment
            out.append((seg, o))
            if c.site.endswith("_palm"):
                out.append((seg.replace("hand", "forearm"), o))  # the wrist end of the forearm
        for name in (self.checker.object_names if self.checker is not None else ()):
            if name.lower().startswith("floor"):
                out += [("r_foot", name), ("l_foot", name)]
        return out

    def solve(self, stance: Stance, supports: Sequence[SupportContact], objects: Sequence[str],
              initial: np.ndarray | None = None) -> tuple[PostureResult, float]:
        t_start = time.perf_counter()
        m = self.model
        # collision constraints enter only when a penetration shows (cheaper problems otherwise)
        plain = replace(self.options, keep_out_slots=0)
        r = self.predictor.predict(self.task, stance=stance, supports=supports, options=plain, initial=initial)
        allowed = self.allowed(supports, objects)
        tol = self.selection.collision_tolerance
        def score(x: PostureResult) -> tuple[bool, bool, float]:
            free = self.checker is None or not x.segment_frames or \
                self.checker.max_depth(x.segment_frames, allowed=allowed) <= tol
            return (not x.feasible, not free, x.lambda_overall)

        if initial is not None and (self.selection.default_starts == "always" or score(r)[:2] != (False, False)):
            # the problem is non-convex: also start from the default postures; keep the better
            # optimum, a collision-free one before one that penetrates
            r2 = self.predictor.predict(self.task, stance=stance, supports=supports, options=plain)
            if r2.feasible and score(r2) < score(r):
                r = r2
        if self.checker is None or not r.segment_frames:
            return r, float("nan")
        keep: dict[tuple[str, str, int], KeepOut] = {}
        round_options = replace(self.options, starts=min(self.options.starts, COLLISION_ROUND_STARTS))
        for _ in range(COLLISION_ROUNDS):
            if not r.feasible or not self.checker.penetrations(r.segment_frames, allowed=allowed, tolerance=tol):
                break
            planes = self.checker.separating_planes(r.segment_frames, allowed=allowed, clearance=0.002,
                                                    tolerance=0.03)
            # penetrating pairs first, then the nearest: the slots are few
            def depth_of(pl: Any, frames: dict = r.segment_frames) -> float:
                p0, p1 = self.checker.capsule_end_points(pl.segment, frames)
                return -float(np.min(pl.margins(p0, p1, self.checker.capsule_radius(pl.segment))))

            planes.sort(key=lambda pl: -depth_of(pl))
            for pl in reversed(planes):
                cap = next(c for c in self.checker.capsules if c.segment == pl.segment)
                rad = self.checker.capsule_radius(pl.segment)
                for k, pt in enumerate((cap.p0_local, cap.p1_local)):
                    key = (pl.segment, pl.object_name, tuple(np.round(pl.normal, 1)), k)
                    keep.pop(key, None)   # re-insert: the latest planes are kept when slots run out
                    keep[key] = KeepOut(pl.segment, pt, pl.normal, pl.offset + rad)
            kos = list(keep.values())[-KEEP_OUT_SLOTS:]
            q = r.q(m)
            # a round without a posture is not used, whatever the reason: its stage 1 is not diagnosed
            rk = self.predictor.predict(self.task, stance=stance, supports=supports, options=round_options,
                                        initial=q, keep_out=kos, diagnose=False)
            if not rk.feasible:
                # the linearised separation made the task infeasible: keep the colliding posture
                # (reported as a collision below) rather than a posture that misses the task
                break
            r = rk
        depth = self.checker.max_depth(r.segment_frames, allowed=allowed) if r.segment_frames else float("nan")
        r = replace(r, solve_time_s=time.perf_counter() - t_start)
        if r.feasible and depth > tol:
            worst = self.checker.penetrations(r.segment_frames, allowed=allowed, tolerance=tol)[0]
            r = r.with_verdict("collision", f"collision: the {worst.segment} penetrates {worst.object_name} by "
                               f"{1000 * worst.depth:.0f} mm after {COLLISION_ROUNDS} rounds of separation constraints")
        return r, depth


def _triangles(environment: Environment) -> dict[str, np.ndarray]:
    return {o.name: np.asarray(o.mesh.triangles, float) for o in environment.objects}


def _segment_hits(p: np.ndarray, q: np.ndarray, tris: np.ndarray) -> bool:
    """Whether the segment p -> q crosses any triangle (Moller-Trumbore, vectorised)."""
    d = q - p
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    h = np.cross(d, e2)
    a = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(a) > 1e-12
    f = np.where(ok, 1.0 / np.where(ok, a, 1.0), 0.0)
    sv = p - tris[:, 0]
    u = f * np.einsum("ij,ij->i", sv, h)
    qv = np.cross(sv, e1)
    v = f * (qv @ d)
    t = f * np.einsum("ij,ij->i", e2, qv)
    return bool(np.any(ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (t < 1)))


def _line_blocked(model: HumanModel, r0: PostureResult, cand: Any, tris: dict[str, np.ndarray]) -> bool:
    """A candidate that cannot be reached without going through an object (not in the paper): a
    planar face that looks away from the limb's driving joint (shoulder, hip) in the unsupported
    posture, or, for a leg, a straight line from the hip to the target site that crosses an object
    (the supporting object excepted within 5 mm of the site). Such supports lie behind obstacles (not in the paper)."""
    j = r0.frame(limb_reach(model, cand.site).driving_segment)[:3, 3]
    surf = cand.contact.surface
    init = np.asarray(cand.contact.initial, float)
    target, R = surf.frame(init)
    if isinstance(surf, PlanarRegion) and float((target - j) @ R[:, 2]) > 0:
        return True   # the face looks away from the joint: reaching it means going through its object
    if not cand.site.endswith(("_sole", "_heel", "_toe")):
        return False  # an arm bends around an edge (over a lip, into an opening): only legs are tested
    for name, t in tris.items():
        end = target
        if name == cand.object_name:   # stop just short of the supporting face itself
            d = target - j
            end = target - 0.005 * d / max(float(np.linalg.norm(d)), 1e-9)
        if _segment_hits(j, end, t):
            return True
    return False


def _q(model: HumanModel, r: PostureResult) -> np.ndarray:
    return r.q(model)


def find_postures(model: HumanModel, task: Task, environment: Environment, *, stance: Stance | None = None,
                  options: SolverOptions | None = None, selection: SelectionOptions | None = None,
                  features: FeatureSet | None = None, predictor: PosturePredictor | None = None,
                  progress: Callable[[str, int, int], None] | None = None, workers: int = 1) -> PostureSet:
    """Alternative postures for ``task`` in ``environment`` (the whole chain of sec. 3).

    Args:
        model: the manikin.
        task: the task (reach or exertion).
        environment: the workstation meshes.
        stance: primary support (default: both feet at the origin, facing +x).
        options: solver options.
        selection: support-selection options.
        features: precomputed support features (default: extracted from ``environment``).
        predictor: a predictor to reuse built problems (default: one kept with the model).
        progress: called as ``progress(step, done, total)`` while contact sets are solved.
        workers: processes solving the contact sets (1: in this process; see
            :func:`~dhm_posture.solve.parallel.map_grouped`). The results do not depend on it.

    Returns:
        A :class:`PostureSet`: the unsupported posture first (``id="p0"``), then the supported
        ones; ``rank`` orders the feasible ones by lambda_overall. An infeasible task is a normal
        result (``status="infeasible"``, ``reason="no feasible posture: ..."``).
    """
    if not isinstance(model, HumanModel):
        raise TaskDefinitionError(f"model must be a HumanModel, got {type(model).__name__}")
    if not isinstance(task, Task):
        raise TaskDefinitionError(f"task must be a Task, got {type(task).__name__}")
    if not isinstance(environment, Environment):
        raise TaskDefinitionError(f"environment must be an Environment (see load_environment), "
                                  f"got {type(environment).__name__}")
    stance = stance or Stance()
    options = options or SolverOptions()
    selection = selection or SelectionOptions()
    if not isinstance(selection, SelectionOptions):
        raise SelectionError(f"selection must be SelectionOptions, got {type(selection).__name__}")
    for s in selection.support_sites:
        model.site(s)
    timings: dict[str, float] = {}
    t = time.perf_counter()
    if features is None:
        features = extract_features(environment)
    timings["features"] = time.perf_counter() - t
    checker = None
    if selection.collision_free:
        t = time.perf_counter()
        checker = CollisionChecker(model, environment)
        options = replace(options, keep_out_slots=max(options.keep_out_slots, KEEP_OUT_SLOTS))
        timings["collision_setup"] = time.perf_counter() - t
    if predictor is None:
        predictor = predictor_for(model)
    solver = _Solver(model, predictor, options, checker, selection, task, environment)
    mu = {o.name: o.mu for o in environment.objects}

    # ---- the task without auxiliary support
    t = time.perf_counter()
    r0, d0 = solver.solve(stance, (), ())
    timings["unsupported"] = time.perf_counter() - t
    out = PostureSet(status="infeasible", alternatives=[Alternative("p0", [], r0, collision_depth_m=d0)],
                     timings_s=timings)
    if r0.reason_code in ("unreachable", "rom"):
        out.reason = f"no feasible posture: {r0.reason}"
        return out
    need, why = support_need(r0, task, selection)
    out.support_needed, out.support_reason = need, why
    if not need:
        _finish(out, selection, model)
        if not r0.feasible:
            out.reason = f"no feasible posture: {r0.reason}"
        return out

    # ---- support selection (sec. 3.2-3.4)
    t = time.perf_counter()
    cause = "balance" if r0.reason_code in ("unstable", "friction") else "effort"
    cm = counter_moment(model, r0, task, stance, cause)
    pelvis = r0.frame("pelvis")[:3, 3]
    near = features.near(pelvis, selection.max_feature_distance)
    out.features = [f.name for f in (*near.planes, *near.cylinders)]
    sites = [s for s in selection.support_sites if s != task.end_effector
             and model.site(s).segment != model.site(task.end_effector).segment]
    sets: list[ContactSet] = []
    if cm is not None:
        feas = feasible_features(near, cm, selection.eps0)
        cands = {s: support_candidates(model, r0, reachable_features(model, r0, feas, s,
                                                                     reach_margin=selection.reach_margin),
                                       s, selection, mu)
                 for s in sites}
        tris = _triangles(environment)
        cands = {s: [c for c in cs if not _line_blocked(model, r0, c, tris)] for s, cs in cands.items()}
        sets = contact_sets(cands, stance, task, selection)
    timings["selection"] = time.perf_counter() - t

    # ---- solve every contact set
    t = time.perf_counter()
    if _forms_shared(sets):
        solver.options = replace(solver.options, general_supports=True)
    for k, (cs, (r, d)) in enumerate(zip(sets, _solve_sets(solver, sets, _q(model, r0), workers, progress),
                                         strict=True)):
        out.alternatives.append(Alternative(f"p{k + 1}", [f"{c.site}@{c.contact.surface.name}" for c in cs.candidates],
                                            r, collision_depth_m=d))
    timings["supported"] = time.perf_counter() - t
    if selection.require_benefit:
        _mark_no_benefit(out, task)
    _finish(out, selection, model)
    if not any(a.result.feasible for a in out.alternatives):
        reasons = "; ".join(sorted({a.result.reason_code or "?" for a in out.alternatives + out.rejected}))
        out.reason = (f"no feasible posture: support is needed ({why}) and "
                      + (f"none of the {len(sets)} contact sets gives a feasible posture ({reasons})" if sets
                         else "no support feature within reach can supply the counter-moment"))
    return out


def _forms_shared(sets: list[ContactSet]) -> bool:
    """Whether the general support form gives the contact sets fewer problem structures: a site
    on surfaces of different forms (a hand on a plane in one set, on a cylinder in another)."""
    own: dict[str, set[tuple[str, int]]] = {}
    general: dict[str, set[tuple[str, int]]] = {}
    for c in (c for cs in sets for c in cs.supports if not c.area_contact):
        own.setdefault(c.site, set()).add(SupportForm.of(c.surface, general=False).key)
        general.setdefault(c.site, set()).add(SupportForm.of(c.surface, general=True).key)
    return any(len(own[s]) > len(general[s]) for s in own)


def _solve_sets(solver: _Solver, sets: list[ContactSet], q0: np.ndarray, workers: int,
                progress: Callable[[str, int, int], None] | None) -> list[tuple[PostureResult, float]]:
    """Every contact set solved from the unsupported posture ``q0``, in ``workers`` processes
    (the sets of one problem structure kept on one worker)."""
    if not (isinstance(workers, int) and workers >= 1):
        raise TaskDefinitionError(f"workers={workers!r} must be an integer >= 1 (processes solving the contact sets)")
    m, plain = solver.model, replace(solver.options, keep_out_slots=0)
    sups = [all_supports(m, cs.stance, cs.supports) for cs in sets]
    groups = [structure_key(m, cs.stance, solver.task, sup, plain) for cs, sup in zip(sets, sups, strict=True)]
    if workers > 1:
        # a structure whose sets are split between workers is built here once, before the fork,
        # rather than once in each of them (its stage solvers too: they are built on first use)
        seen: dict[Any, int] = {}
        for k, idx in enumerate(assign(groups, workers)):
            for i in idx:
                if seen.setdefault(groups[i], k) != k:
                    solver.predictor.problem(sets[i].stance, solver.task, sups[i], plain).build_solvers()

    def one(cs: ContactSet) -> tuple[PostureResult, float]:
        return solver.solve(cs.stance, cs.supports, [c.object_name for c in cs.candidates], initial=q0)

    if progress is not None:
        progress("contact sets", 0, len(sets))
    tick = None if progress is None else (lambda done, total: progress("contact sets", done, total))
    return map_grouped(one, sets, groups, workers=workers, progress=tick)


def _mark_no_benefit(out: PostureSet, task: Task) -> None:
    """Supported postures that do not lower both lambda_overall and the monitored joints' effort
    below the (feasible) unsupported posture's are marked ``no-benefit`` (sec. 3.1: support is
    taken to relieve the body; a support that loads it more is not an alternative)."""
    base = out.alternatives[0].result
    if not base.feasible:
        return
    joints = monitored_joints(task)
    ref = max(base.lambda_joint.get(j, 0.0) for j in joints)
    for a in out.alternatives[1:]:
        r = a.result
        if not r.feasible:
            continue
        lam = max(r.lambda_joint.get(j, 0.0) for j in joints)
        if r.lambda_overall >= base.lambda_overall or lam >= ref:
            a.result = r.with_verdict("no-benefit", f"no-benefit: with this support lambda_overall = "
                                      f"{r.lambda_overall:.3f} and {'/'.join(joints)} effort = {lam:.3f}, not both "
                                      f"below the unsupported posture's ({base.lambda_overall:.3f}, {ref:.3f})")


def _features(a: Alternative) -> list[str]:
    """The (site, feature) pairs of an alternative, support regions of one feature merged."""
    return sorted(x.split("#")[0] for x in a.supports)


def _same_contacts(a: PostureResult, b: PostureResult, tol: float = 0.05) -> bool:
    """Whether two postures touch their supports at the same places (within ``tol`` [m])."""
    pa = {c.site: np.asarray(c.position) for c in a.contacts if c.surface != "floor"}
    pb = {c.site: np.asarray(c.position) for c in b.contacts if c.surface != "floor"}
    return pa.keys() == pb.keys() and all(float(np.linalg.norm(pa[k] - pb[k])) <= tol for k in pa)


def _renumber(out: PostureSet) -> None:
    """Ids in rank order: ``p0`` stays the unsupported posture, the supported alternatives (already
    best first) become ``p1``, ``p2``, ..., the rejected contact sets follow."""
    for k, a in enumerate([*out.alternatives[1:], *out.rejected]):
        a.id = f"p{k + 1}"


def _finish(out: PostureSet, selection: SelectionOptions, model: HumanModel) -> PostureSet:
    """Drop near-duplicates (same supports touched at the same places, joint angles within
    ``duplicate_tolerance_deg`` RMS), rank the feasible postures by lambda_overall, set the status."""
    tol = math.radians(selection.duplicate_tolerance_deg)
    kept: list[Alternative] = []
    for a in out.alternatives:
        if a.result.feasible:
            qa = _q(model, a.result)
            dup = any(b.result.feasible and _features(b) == _features(a)
                      and _same_contacts(a.result, b.result)
                      and float(np.sqrt(np.mean((_q(model, b.result) - qa) ** 2))) < tol for b in kept)
            if dup:
                continue
        kept.append(a)
    feas = sorted((a for a in kept if a.result.feasible), key=lambda a: a.result.lambda_overall)
    for i, a in enumerate(feas):
        a.rank = i
    base, rest = kept[0], kept[1:]
    out.alternatives = [base] + sorted((a for a in rest if a.result.feasible), key=lambda a: a.rank)
    out.rejected = out.rejected + [a for a in rest if not a.result.feasible]
    _renumber(out)
    out.status = "feasible" if feas else "infeasible"
    if feas:
        out.reason = ""
    return out
