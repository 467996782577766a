"""OCRA index against De Magistris et al. (seed 000) Tables 3-4, and the multiplier lookups."""

from __future__ import annotations

import math

import pytest

from dhm_posture.assess import AssessmentError
from dhm_posture.assess.ocra import (
    OcraMultipliers,
    OcraTask,
    awkward_shares,
    duration_multiplier,
    force_multiplier,
    ocra_from_time_series,
    ocra_index,
    posture_multiplier,
    repetitiveness_multiplier,
    risk_level,
)
from dhm_posture.solve.result import PostureResult


def test_table3_one_hand_task_rul() -> None:
    # Table 3, human subjects, RUL: NTC 3, CT 3.89 s, D 0.39 min -> F = 180/3.89 = 46.27/min,
    # ATA = 46.27 * 0.39 = 18.05 -> 18; RPA = 30 * 0.55 * 0.7 * 1 * 0.64 * 0.39 = 2.8829
    # (the paper's 2.93 is a mean over six subjects), Rc = Du = 1 -> RTA = RPA.
    m = OcraMultipliers(posture=0.55, repetitiveness=0.7, additional=1.0, force=0.64, recovery=1.0, duration=1.0)
    r = ocra_index(3, 3.89, 0.39, m)
    assert r.frequency_per_min == pytest.approx(46.71, abs=0.5)  # paper: 46.71 +- 4.87 (mean of ratios)
    assert r.ata == 18
    assert r.rpa == pytest.approx(2.8829, abs=1e-4)
    assert r.rta == pytest.approx(r.rpa)
    assert r.rpa == pytest.approx(2.93, abs=0.06)
    assert r.index == pytest.approx(18 / 2.88288, rel=1e-6)
    assert r.index > 3.5 and r.level == 3 and r.risk == "Risk"


def test_table4_two_hands_task() -> None:
    # Table 4, human subjects. LUL: NTC 1, CT 4.14, D 0.41 -> ATA 5.94 -> 6; RPA = 30*0.63*0.7*1*1*0.41
    # = 5.4243 (paper 5.41); index 6/5.4243 = 1.106 -> "No risk" as in the paper.
    lul = ocra_index(1, 4.14, 0.41, OcraMultipliers(posture=0.63, repetitiveness=0.7, force=1.0), limb="left")
    assert lul.ata == 6 and lul.rpa == pytest.approx(5.4243, abs=1e-4)
    assert lul.risk == "No risk"
    # RUL: NTC 3 -> ATA 17.83 -> 18; RPA = 30*0.53*0.7*0.57*0.41 = 2.6011 (paper 2.60) -> "Risk"
    rul = ocra_index(3, 4.14, 0.41, OcraMultipliers(posture=0.53, repetitiveness=0.7, force=0.57))
    assert rul.ata == 18 and rul.rpa == pytest.approx(2.6011, abs=1e-4)
    assert rul.risk == "Risk"


def test_ata_unrounded_and_rta_factors() -> None:
    m = OcraMultipliers(recovery=0.5, duration=2.0)
    r = ocra_index(3, 3.89, 0.39, m, round_ata=False)
    assert r.ata == pytest.approx(3 * 60 / 3.89 * 0.39)
    assert r.rta == pytest.approx(30 * 0.39 * 0.5 * 2.0)


def test_risk_levels_table1() -> None:
    assert risk_level(2.2)[:2] == (1, "No risk")
    assert risk_level(2.3)[:2] == (2, "Low risk")
    assert risk_level(3.5)[:2] == (2, "Low risk")
    assert risk_level(3.51)[:2] == (3, "Risk")
    # seed 000 Table 5 calls 2.49 and 3.30 "Very Low Risk": the yellow band
    assert "very low" in risk_level(2.49)[2] and "very low" in risk_level(3.30)[2]
    assert risk_level(9.5)[2].startswith("purple")


def test_multiplier_tables() -> None:
    assert force_multiplier(borg=0.5) == 1.0
    assert force_multiplier(borg=2) == pytest.approx(0.65)
    assert force_multiplier(percent_mvc=30) == pytest.approx(0.35)
    assert force_multiplier(borg=1.5) == pytest.approx(0.75)  # halfway between 0.85 and 0.65
    assert force_multiplier(percent_mvc=80) == pytest.approx(0.01)
    assert posture_multiplier(0.1) == 1.0 and posture_multiplier(0.3) == 0.7
    assert posture_multiplier(0.6) == 0.6 and posture_multiplier(0.9) == 0.5
    assert repetitiveness_multiplier(3.89) == 0.7 and repetitiveness_multiplier(30) == 1.0
    assert duration_multiplier(60) == 2.0 and duration_multiplier(300) == 1.0 and duration_multiplier(500) == 0.5
    with pytest.raises(AssessmentError, match="borg"):
        force_multiplier()
    with pytest.raises(AssessmentError, match="multipliers.posture"):
        OcraMultipliers(posture=1.5)
    with pytest.raises(AssessmentError, match="cycle_time_s"):
        ocra_index(3, 0.0, 1.0, OcraMultipliers())


def _posture(**deg: float) -> PostureResult:
    names = ["r_shoulder_flexion", "r_shoulder_abduction", "r_elbow_flexion", "r_elbow_pronation",
             "r_wrist_flexion", "r_wrist_deviation"]
    angles = {n: math.radians(deg.get(n, 0.0)) for n in names}
    lam = {"r_shoulder_flexion": deg.get("lam", 0.2), "r_elbow_flexion": 0.1}
    return PostureResult(status="feasible", joint_angles=angles, lambda_dof=lam)


def test_from_time_series() -> None:
    # a 4-posture cycle, equal durations: shoulder flexed 90 deg in 2 of 4 (share 0.5 -> 0.7), wrist
    # flexed 50 deg in 3 of 4 (0.75 -> 0.6), elbow never awkward (1.0): Po = 0.6.
    cycle = [_posture(r_shoulder_flexion=90, r_wrist_flexion=50), _posture(r_shoulder_flexion=90, r_wrist_flexion=50),
             _posture(r_wrist_flexion=50), _posture(r_elbow_flexion=30)]
    sh = awkward_shares(cycle)
    assert sh == {"shoulder": 0.5, "elbow": 0.0, "wrist": 0.75}
    task = OcraTask(ntc=3, cycle_time_s=3.89, duration_min=0.39, borg=2.0)
    r = ocra_from_time_series(cycle, task)
    assert r.multipliers["posture"] == pytest.approx(0.6)
    assert r.multipliers["force"] == pytest.approx(0.65)
    assert r.multipliers["repetitiveness"] == pytest.approx(0.7)  # CT < 15 s
    assert r.multipliers["duration"] == pytest.approx(2.0)       # D = 0.39 min < 120 min
    assert r.rta == pytest.approx(30 * 0.6 * 0.7 * 0.65 * 0.39 * 2.0)
    # without a Borg score the force is the mean limb effort: lambda 0.2 -> 20 % -> Fo = 0.65
    r2 = ocra_from_time_series(cycle, OcraTask(ntc=3, cycle_time_s=3.89, duration_min=0.39))
    assert r2.inputs["percent_capability"] == pytest.approx(20.0)
    assert r2.multipliers["force"] == pytest.approx(0.65)
    # durations weight the shares: the first posture held 7 of 10 s
    sh2 = awkward_shares(cycle, durations_s=[7, 1, 1, 1])
    assert sh2["shoulder"] == pytest.approx(0.8) and sh2["wrist"] == pytest.approx(0.9)
