"""Human-readable summaries of a manikin (tables for the terminal, dicts for JSON)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dhm_posture.model.human import HumanModel

__all__ = ["format_summary", "model_summary"]


def model_summary(model: HumanModel) -> dict[str, Any]:
    """Key figures of ``model`` at the neutral standing posture (SI units).

    Returns a dict with ``total_mass_kg``, ``stature_m`` (requested), ``standing_height_m`` (the
    height of the ``head_top`` site above the soles, by forward kinematics), the relative stature
    error, the whole-body COM (world, standing on z = 0, facing +x), and the model description.
    """
    q = np.zeros(model.n_dof)
    sites = model.site_poses(q)
    soles = min(sites["r_sole"][2, 3], sites["l_sole"][2, 3])
    height = float(sites["head_top"][2, 3] - soles)
    com = model.center_of_mass(q)
    a = model.anthropometry
    return {
        "sex": a.sex,
        "percentile": a.percentile,
        "source": a.source,
        "n_segments": len(model.segment_names),
        "n_dof": model.n_dof,
        "total_mass_kg": model.total_mass,
        "body_mass_kg": a.mass,
        "stature_m": a.stature,
        "standing_height_m": height,
        "stature_error_rel": abs(height - a.stature) / a.stature,
        "com_neutral_m": [float(c) for c in com],
        "com_height_over_stature": float(com[2] / a.stature),
        "model": model.to_dict(),
    }


def format_summary(model: HumanModel) -> str:
    """A terminal table of segments and joints plus the summary figures."""
    s = model_summary(model)
    lines = [f"{model!r}  [{s['source']}]",
             f"{'segment':<14}{'parent':<14}{'joint':<20}{'length m':>9}{'mass kg':>9}  DOFs"]
    sk = model.skeleton
    joints = {j.name: j for j in sk.joints}
    for seg in sk.segments:
        j = joints.get(seg.joint) if seg.joint else None
        dofs = ", ".join(sk.dofs[i].name.split("_", 1 if seg.name.startswith(("r_", "l_")) else 0)[-1]
                         for i in j.dofs) if j else "(root of the canonical tree)"
        lines.append(f"{seg.name:<14}{seg.parent or '-':<14}{seg.joint or '-':<20}"
                     f"{seg.length:>9.4f}{seg.mass:>9.3f}  {dofs}")
    lines.append(f"{len(sk.segments)} segments, {model.n_dof} DOFs, {len(sk.sites)} contact sites")
    lines.append(f"total mass {s['total_mass_kg']:.3f} kg (body mass {s['body_mass_kg']:.3f} kg)")
    lines.append(f"stature {s['stature_m']:.4f} m, standing height by FK {s['standing_height_m']:.4f} m "
                 f"(error {100 * s['stature_error_rel']:.3f} %)")
    c = s["com_neutral_m"]
    lines.append(f"whole-body COM at neutral stance: x={c[0]:+.4f} y={c[1]:+.4f} z={c[2]:.4f} m "
                 f"({100 * s['com_height_over_stature']:.1f} % of stature)")
    rom = [(d.name, math.degrees(d.lower), math.degrees(d.upper), d.tau_pos, d.tau_neg) for d in sk.dofs]
    lines.append(f"{'DOF':<28}{'ROM min':>8}{'max deg':>8}{'tau+ Nm':>9}{'tau- Nm':>9}")
    lines.extend(f"{n:<28}{lo:>8.1f}{hi:>8.1f}{tp:>9.1f}{tn:>9.1f}" for n, lo, hi, tp, tn in rom)
    return "\n".join(lines)
