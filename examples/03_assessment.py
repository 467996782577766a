# /// script
# requires-python = ">=3.11"
# dependencies = ["dhm_posture"]
# ///
"""03 - Ergonomic assessment of a push, with and without a hand support.

Predicts the 80 N push of example 02 with and without the left hand on a table, then prints for
both postures the joint effort levels, the shoulder and elbow compressive forces and overloading
torques (Fortini et al.), the arm swivel angles, RULA and REBA, and the largest push each frozen
posture could sustain; reads the two postures as one work cycle for the OCRA index; and with
``--out`` writes the HTML report (and its JSON).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dhm_posture import HumanModel
from dhm_posture.assess import (
    OcraTask,
    RulaTask,
    compressive_forces,
    joint_effort,
    max_exertion_fixed,
    ocra_from_time_series,
    reba,
    rula,
    swivel_angles,
    write_report,
)
from dhm_posture.contact import PlanarRegion
from dhm_posture.solve import PosturePredictor, SupportContact, Target, Task


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--force", type=float, default=80.0, help="push force [N]")
    parser.add_argument("--out", type=Path, default=None, help="write the HTML report here (JSON next to it)")
    args = parser.parse_args()

    man = HumanModel.from_percentile("male", 50)
    predictor = PosturePredictor(man)
    table = PlanarRegion.rectangle("table", [0.6, 0.3, 0.9], [0, 0, 1], [1, 0, 0], (0.6, 0.6), mu=0.5)
    push = Task("r_palm", Target([0.62, -0.25, 1.1], z_axis=[1, 0, 0]), force=[args.force, 0, 0])
    loads = [("r_palm", push.force)]
    results = []
    for label, supports in (("no support", []), ("left hand on table", [SupportContact("l_palm", table)])):
        r = predictor.predict(push, supports=supports)
        results.append(r)
        print(f"== {label}: {r.status}, lambda_overall={r.lambda_overall:.3f}")
        if not r.feasible:
            continue
        e = joint_effort(r)
        high = [j for j, lv in e.joint_level.items() if lv != "LOW"]
        print(f"   effort level {e.overall_level} (worst DOF {e.worst_dof}); not LOW: {', '.join(high) or 'none'}")
        for c in compressive_forces(r, loads, model=man):
            if c.joint in ("r_shoulder", "r_elbow", "lumbar"):
                print(f"   {c.joint:<11} compressive {c.compressive_N:7.1f} N ({c.compressive_level}), shear "
                      f"{c.shear_N:6.1f} N, overloading {max(c.overloading_ratio.values()):.2f} x strength "
                      f"({c.overloading_level})")
        sw = swivel_angles(r)
        print(f"   swivel angle right {sw['r'].angle_deg:.1f} deg, left {sw['l'].angle_deg:.1f} deg")
        ru, re = rula(r, RulaTask(load_kg=args.force / 9.81)), reba(r)
        print(f"   RULA right {ru['r'].grand} (action level {ru['r'].action_level}), REBA right {re['r'].score} "
              f"({re['r'].risk})")
        cap = max_exertion_fixed(r, "r_palm", [1, 0, 0], model=man)
        print(f"   this posture frozen sustains up to {cap.max_force_N:.0f} N forward (limit: {cap.limit})")
    ocra = ocra_from_time_series([r for r in results if r.feasible],
                                 OcraTask(ntc=3, cycle_time_s=4.0, duration_min=240.0, borg=3.0))
    print(f"OCRA (the postures as one cycle, 3 actions / 4 s, 4 h): index {ocra.index:.2f} -> {ocra.risk}")
    if args.out:
        path = write_report(results, args.out, ids=["unsupported", "supported"], loads=loads,
                            ocra=OcraTask(ntc=3, cycle_time_s=4.0, duration_min=240.0, borg=3.0))
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
