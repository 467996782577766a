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
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dhm_posture.environment.selection import SelectionOptions
from dhm_posture.solve.result import PostureResult

if TYPE_CHECKING:
    from dhm_posture.environment.features import FeatureSet
    from dhm_posture.environment.meshes import Environment
    from dhm_posture.model.human import HumanModel
    from dhm_posture.solve.task import SolverOptions, Stance, Task

__all__ = ["Alternative", "PostureSet", "find_postures", "write_results"]


@dataclass
class Alternative:
    """One posture of a :class:`PostureSet`.

    Attributes:
        id: short identifier (``"p0"`` is the unsupported posture).
        supports: ``"<body site>@<surface>"`` for every auxiliary support used (empty: none).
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
                "collision_depth_m": _num(self.collision_depth_m), "file": f"posture_{self.id}.json"}


@dataclass
class PostureSet:
    """All postures found for a task.

    Attributes:
        status: ``"feasible"`` when at least one posture is feasible, else ``"infeasible"``.
        reason: why none is feasible (``"no feasible posture: ..."``), else empty.
        support_needed: the unsupported posture violates stability or the effort threshold.
        support_reason: why support is needed (empty when not).
        alternatives: the unsupported posture first, then the supported ones by rank.
        features: names of the support features considered (after the distance filter).
        timings_s: wall time per step [s].
    """

    status: str
    reason: str = ""
    support_needed: bool = False
    support_reason: str = ""
    alternatives: list[Alternative] = field(default_factory=list)
    features: list[str] = field(default_factory=list)
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def feasible(self) -> list[Alternative]:
        """The feasible alternatives, best first."""
        return sorted((a for a in self.alternatives if a.result.feasible), key=lambda a: a.rank)

    def summary(self) -> list[dict[str, Any]]:
        """The list written as ``summary.json``."""
        return [a.summary() for a in self.alternatives]


def _num(v: float) -> float | None:
    return float(v) if v is not None and math.isfinite(v) else None


def write_results(postures: PostureSet, out_dir: str | Path) -> Path:
    """Write ``summary.json`` and one ``posture_<id>.json`` per posture into ``out_dir``.

    Files are written to temporary names first and renamed, so an interrupted run leaves no
    half-written file. Returns the folder.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    def put(name: str, text: str) -> None:
        tmp = out / (name + ".tmp")
        tmp.write_text(text)
        tmp.replace(out / name)

    for a in postures.alternatives:
        put(f"posture_{a.id}.json", a.result.to_json(indent=1))
    put("summary.json", json.dumps(postures.summary(), indent=1))
    meta = {k: v for k, v in asdict(postures).items() if k != "alternatives"}
    put("run.json", json.dumps(meta, indent=1))
    return out


def find_postures(model: HumanModel, task: Task, environment: Environment, *, stance: Stance | None = None,
                  options: SolverOptions | None = None, selection: SelectionOptions | None = None,
                  features: FeatureSet | None = None,
                  progress: Callable[[str, int, int], None] | None = None) -> PostureSet:
    """Alternative postures for ``task`` in ``environment`` (the whole chain of sec. 3).

    Args:
        model: the manikin.
        task: the task (reach or exertion).
        environment: the workstation meshes.
        stance: primary support (default: both feet at the origin, facing +x).
        options: solver options.
        selection: support-selection options.
        features: precomputed support features (default: extracted from ``environment``).
        progress: called as ``progress(step, done, total)`` while contact sets are solved.

    Returns:
        A :class:`PostureSet`; an infeasible task is a normal result (``status="infeasible"``).
    """
    raise NotImplementedError("find_postures: being written in session 2")
