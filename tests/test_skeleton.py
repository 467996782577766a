"""Skeleton structure, names and the documented sign conventions of every joint."""

from __future__ import annotations

import numpy as np
import pytest

from dhm_posture import HumanModel, Posture
from dhm_posture.model.skeleton import mirror_axis


def test_counts_and_names(male: HumanModel) -> None:
    assert len(male.segment_names) == 18
    assert male.n_dof == 41
    assert len(set(male.dof_names)) == 41
    for name in ("r_shoulder_flexion", "l_hip_abduction", "lumbar_flexion", "r_knee_flexion",
                 "l_ankle_dorsiflexion", "r_elbow_pronation", "neck_rotation"):
        assert name in male.dof_names
    for site in ("r_palm", "l_palm", "r_sole", "l_sole", "pelvis_seat", "r_ischium", "l_ischium",
                 "r_thigh_back", "l_thigh_back"):
        assert site in male.site_names


def test_rom_and_strength_tables_are_sane(manikin: HumanModel) -> None:
    for d in manikin.skeleton.dofs:
        assert d.lower <= 0.0 <= d.upper, d.name  # neutral posture is inside the ROM
        assert d.upper - d.lower > np.radians(20), d.name
        assert d.tau_pos > 0 and d.tau_neg > 0, d.name
        assert d.rom_source and d.tau_source


def test_left_is_the_mirror_of_right(male: HumanModel) -> None:
    for d in male.skeleton.dofs:
        if d.name.startswith("r_"):
            left = male.dof("l_" + d.name[2:])
            assert left.axis == mirror_axis(d.axis)
            assert (left.lower, left.upper) == (d.lower, d.upper)


def _site(model: HumanModel, angles: dict[str, float], site: str) -> np.ndarray:
    q = Posture.from_angles(model, angles, degrees=True).q
    return model.site_poses(q)[site][:3, 3]


def _seg(model: HumanModel, angles: dict[str, float], seg: str) -> np.ndarray:
    q = Posture.from_angles(model, angles, degrees=True).q
    return model.segment_poses(q)[seg][:3, 3]


@pytest.mark.parametrize(
    "dof,point,kind,axis,sign",
    [
        ("r_shoulder_flexion", "r_grip", "site", 0, +1),   # hand forward
        ("l_shoulder_flexion", "l_grip", "site", 0, +1),
        ("r_shoulder_abduction", "r_grip", "site", 1, -1),  # right hand out to the right (-y)
        ("l_shoulder_abduction", "l_grip", "site", 1, +1),
        ("r_elbow_flexion", "r_grip", "site", 0, +1),
        ("r_hip_flexion", "r_shank", "seg", 0, +1),         # knee forward
        ("r_hip_abduction", "r_shank", "seg", 1, -1),
        ("l_hip_abduction", "l_shank", "seg", 1, +1),
        ("r_knee_flexion", "r_foot", "seg", 0, -1),         # ankle backward
        ("lumbar_flexion", "head_top", "site", 0, +1),       # head forward
        ("thoracic_flexion", "head_top", "site", 0, +1),
        ("neck_flexion", "head_top", "site", 0, +1),
        ("lumbar_lateral_bend", "head_top", "site", 1, -1),  # to the right
        ("r_ankle_dorsiflexion", "r_toe", "site", 2, +1),    # toes up
        ("r_sternoclavicular_elevation", "r_upper_arm", "seg", 2, +1),
        ("l_sternoclavicular_elevation", "l_upper_arm", "seg", 2, +1),
        ("r_sternoclavicular_protraction", "r_upper_arm", "seg", 0, +1),
        ("l_sternoclavicular_protraction", "l_upper_arm", "seg", 0, +1),
    ],
)
def test_sign_conventions(male: HumanModel, dof: str, point: str, kind: str, axis: int, sign: int) -> None:
    f = _site if kind == "site" else _seg
    before = f(male, {}, point)
    after = f(male, {dof: 20.0}, point)
    assert sign * (after[axis] - before[axis]) > 0.005


def test_rotation_conventions(male: HumanModel) -> None:
    # internal rotation of the right upper arm with the elbow flexed 90 deg swings the hand medially
    base = {"r_elbow_flexion": 90.0}
    y0 = _site(male, base, "r_grip")[1]
    y1 = _site(male, {**base, "r_shoulder_rotation": 30.0}, "r_grip")[1]
    assert y1 > y0 + 0.05
    base = {"l_elbow_flexion": 90.0}
    y0 = _site(male, base, "l_grip")[1]
    y1 = _site(male, {**base, "l_shoulder_rotation": 30.0}, "l_grip")[1]
    assert y1 < y0 - 0.05
    # wrist flexion moves the fingers towards the palm: medially (+y for the right hand) at neutral
    assert _site(male, {"r_wrist_flexion": 30.0}, "r_grip")[1] > _site(male, {}, "r_grip")[1]
    # pronation turns the right palm from facing medially (+y) towards the back (-x)
    q = Posture.from_angles(male, {"r_elbow_pronation": 60.0}, degrees=True).q
    normal = male.site_poses(q)["r_palm"][:3, 2]
    assert normal[0] < -0.8 and normal[1] > 0.4
    # ulnar deviation (positive) moves the fingers backward at neutral (thumb forward)
    assert _site(male, {"r_wrist_deviation": 20.0}, "r_grip")[0] < _site(male, {}, "r_grip")[0]
    # inversion turns the right sole to face medially (+y)
    q = Posture.from_angles(male, {"r_ankle_inversion": 20.0}, degrees=True).q
    assert male.site_poses(q)["r_sole"][1, 2] > 0.3


def test_neutral_sites(male: HumanModel) -> None:
    sites = male.site_poses(np.zeros(male.n_dof))
    for side, s in (("r_", -1), ("l_", 1)):
        assert sites[side + "sole"][2, 3] == pytest.approx(0.0, abs=1e-12)
        assert np.allclose(sites[side + "sole"][:3, 2], [0, 0, -1])  # sole normal points down
        assert np.allclose(sites[side + "palm"][:3, 2], [0, -s, 0])  # palms face the thighs
        assert np.sign(sites[side + "palm"][1, 3]) == s
    assert sites["head_top"][2, 3] == pytest.approx(male.anthropometry.stature)
