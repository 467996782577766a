# /// script
# requires-python = ">=3.11"
# dependencies = ["dhm_posture"]
# ///
"""02 - Predict a posture: a 50 N push with the right hand, with and without a hand support.

The left palm may take support on a table top in front of the manikin. The script prints, for
both cases, the status, overall effort, ZMP margin and the support force, and writes the supported
posture as JSON.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dhm_posture import HumanModel
from dhm_posture.contact import PlanarRegion
from dhm_posture.solve import PosturePredictor, SupportContact, Target, Task


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--force", type=float, default=50.0, help="push force [N]")
    parser.add_argument("--out", type=Path, default=None, help="write the supported posture JSON here")
    args = parser.parse_args()

    man = HumanModel.from_percentile("male", 50)
    predictor = PosturePredictor(man)
    table = PlanarRegion.rectangle("table", [0.6, 0.3, 0.9], [0, 0, 1], [1, 0, 0], (0.6, 0.6), mu=0.5)
    push = Task("r_palm", Target([0.62, -0.25, 1.1], z_axis=[1, 0, 0]), force=[args.force, 0, 0])
    for label, supports in (("no support", []), ("left hand on table", [SupportContact("l_palm", table)])):
        r = predictor.predict(push, supports=supports)
        line = f"{label:<20} {r.status:<10} lambda_overall={r.lambda_overall:.3f}  ZMP margin={1000 * r.fsr_margin_m:.1f} mm"
        hand = [c for c in r.contacts if c.site == "l_palm"]
        if hand:
            line += f"  table force={hand[0].normal_force:.1f} N (friction angle {hand[0].friction_angle_deg:.1f} deg)"
        print(line + f"  [{r.solve_time_s:.2f} s]")
        if hand and args.out:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(r.to_json(indent=1))
            print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
