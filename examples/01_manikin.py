# /// script
# requires-python = ">=3.11"
# dependencies = ["dhm_posture"]
# ///
"""01 - Build a manikin, pose it, and read joint torques and effort.

A 50th-percentile man holds a 5 kg part with the right arm stretched forward; the script prints
the shoulder and elbow torques and the normalised efforts, rooted at the right foot (standing on
that foot alone: sharing the weight with the other foot is the posture solver's job).
"""

from __future__ import annotations

import argparse

import numpy as np

from dhm_posture import HumanModel, Posture


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sex", default="male", choices=["male", "female"])
    parser.add_argument("--percentile", type=float, default=50.0)
    parser.add_argument("--load-kg", type=float, default=5.0)
    args = parser.parse_args()

    model = HumanModel.from_percentile(args.sex, args.percentile)
    posture = Posture.from_angles(model, {"r_shoulder_flexion": 90.0}, degrees=True, strict=True)
    tau = model.joint_torques(posture.q, root="r_foot",
                              site_wrenches={"r_grip": [0.0, 0.0, -9.81 * args.load_kg]})
    lam, _lam_joint, lam_overall = model.effort(tau)
    print(model)
    for name in ("r_shoulder_flexion", "r_elbow_flexion", "lumbar_flexion", "r_ankle_dorsiflexion"):
        i = model.dof_index(name)
        print(f"{name:<24} tau = {tau[i]:8.2f} N m   lambda = {lam[i]:.3f}")
    print(f"lambda_overall = {lam_overall:.3f}")
    com = model.center_of_mass(posture.q)
    print("COM [m]:", np.round(com, 4))


if __name__ == "__main__":
    main()
