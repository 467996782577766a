"""Bad input gives project errors (ValueError subclasses) naming the field and the valid range."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dhm_posture import (
    AnthropometryError,
    DhmPostureError,
    HumanModel,
    Posture,
    PostureError,
    UnknownJoint,
    UnknownSegment,
    UnknownSite,
)


@pytest.mark.parametrize(
    "kwargs,field,hint",
    [
        ({"sex": "male", "stature_m": 1.0, "mass_kg": 70}, "stature_m", "[1.2, 2.3]"),
        ({"sex": "male", "stature_m": 2.5, "mass_kg": 70}, "stature_m", "[1.2, 2.3]"),
        ({"sex": "male", "stature_m": math.nan, "mass_kg": 70}, "stature_m", "finite"),
        ({"sex": "male", "stature_m": 1.7, "mass_kg": -3}, "mass_kg", "[25.0, 250.0]"),
        ({"sex": "robot", "stature_m": 1.7, "mass_kg": 70}, "sex", "'male' or 'female'"),
    ],
)
def test_bad_anthropometry(kwargs: dict, field: str, hint: str) -> None:
    with pytest.raises(AnthropometryError) as exc:
        HumanModel.from_stature_mass(**kwargs)
    assert isinstance(exc.value, ValueError) and isinstance(exc.value, DhmPostureError)
    assert exc.value.field == field
    assert field in str(exc.value) and hint in str(exc.value)


@pytest.mark.parametrize("p", [0, 100, -5, 120, math.nan])
def test_bad_percentile(p: float) -> None:
    with pytest.raises(AnthropometryError, match="percentile"):
        HumanModel.from_percentile("female", p)


def test_bad_lengths() -> None:
    with pytest.raises(AnthropometryError, match="valid keys"):
        HumanModel.from_segment_lengths("male", 70, {"tail": 0.3}, stature_m=1.7)
    with pytest.raises(AnthropometryError, match="stature_m"):
        HumanModel.from_segment_lengths("male", 70, {"thigh": 0.4})
    with pytest.raises(AnthropometryError, match="thigh"):
        HumanModel.from_segment_lengths("male", 70, {"thigh": -0.4}, stature_m=1.7)


def test_unknown_names_list_the_valid_ones(male: HumanModel) -> None:
    with pytest.raises(UnknownSegment) as e:
        male.functions("r_wing")
    assert "r_foot" in str(e.value) and isinstance(e.value, ValueError)
    with pytest.raises(UnknownJoint) as e2:
        male.dof("r_shoulder_flex")
    assert "r_shoulder_flexion" in str(e2.value)
    with pytest.raises(UnknownSite, match="r_palm"):
        male.wrench_matrix({"r_paw": [0, 0, 1]})
    with pytest.raises(UnknownJoint):
        Posture.from_angles(male, {"tail_wag": 0.1})


def test_bad_angles(male: HumanModel) -> None:
    q = np.zeros(male.n_dof)
    q[6] = np.nan
    with pytest.raises(PostureError, match="non-finite.*neck_flexion"):
        male.segment_poses(q)
    with pytest.raises(PostureError, match="41 DOFs"):
        male.center_of_mass(np.zeros(5))
    with pytest.raises(PostureError, match=r"r_knee_flexion.*range of motion \[0.0, 130.0\] deg"):
        Posture.from_angles(male, {"r_knee_flexion": -20}, degrees=True, strict=True)
    # without strict checking, angles outside the ROM are allowed (the solver bounds them)
    Posture.from_angles(male, {"r_knee_flexion": -20}, degrees=True)
    with pytest.raises(PostureError, match="rotation"):
        male.segment_poses(np.zeros(male.n_dof), T_root=np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(PostureError, match="site_wrenches"):
        male.joint_torques(np.zeros(male.n_dof), site_wrenches={"r_palm": [1.0, 2.0]})


def test_posture_is_read_only(male: HumanModel) -> None:
    p = Posture.from_angles(male, {"r_elbow_flexion": 90}, degrees=True)
    with pytest.raises(ValueError):
        p.q[0] = 1.0
    assert p.as_dict(degrees=True)["r_elbow_flexion"] == pytest.approx(90)
