# /// script
# requires-python = ">=3.11"
# dependencies = ["dhm_posture"]
# ///
"""04 - The main job: alternative supported postures in a workstation given as meshes.

Loads scenario (a) (a reach over a floor box to an object on a table, Selvan & Sen Fig. 9),
extracts the support features from its meshes, solves the task without support, selects supports
and solves every contact set (collision-checked), then prints the ranked alternatives with their
support forces, and with ``--out`` writes the results folder (as ``dhm-posture solve`` does).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dhm_posture.environment import extract_features, find_postures, write_results
from dhm_posture.scenario import load_scenario

SCENARIO = Path(__file__).resolve().parents[1] / "environments" / "a_reach_over_box.yaml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, default=SCENARIO, help="scenario YAML file")
    parser.add_argument("--out", type=Path, default=None, help="write the results folder here")
    args = parser.parse_args()

    b = load_scenario(args.scenario).build()
    features = extract_features(b.environment)
    print(f"{len(features.planes)} planar and {len(features.cylinders)} cylindrical features in "
          f"{len(b.environment)} objects")
    postures = find_postures(b.model, b.task, b.environment, stance=b.stance, options=b.options,
                             selection=b.selection, features=features)
    print(f"support needed: {postures.support_needed} ({postures.support_reason or 'no'})")
    for a in postures.alternatives:
        r = a.result
        torso = max(r.lambda_joint.get("lumbar", 0.0), r.lambda_joint.get("thoracic", 0.0))
        print(f"{a.id:<4} rank {a.rank:>2}  {r.status:<10} lambda_overall={r.lambda_overall:.3f}  "
              f"torso={torso:.3f}  ZMP margin={1000 * r.fsr_margin_m:5.1f} mm  "
              f"supports: {', '.join(a.supports) or 'none'}")
        for c in r.contacts:
            if c.surface != "floor":
                print(f"       {c.site} on {c.surface}: {c.normal_force:.0f} N normal, "
                      f"friction angle {c.friction_angle_deg:.1f} deg")
    print(f"rejected contact sets: {len(postures.rejected)}")
    if args.out:
        print(f"wrote {write_results(postures, args.out)}")


if __name__ == "__main__":
    main()
