"""URDF export structure, posed export, and the command line."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from conftest import random_posture

from dhm_posture import HumanModel
from dhm_posture.cli import main
from dhm_posture.model.urdf import to_urdf


def test_urdf_structure(male: HumanModel) -> None:
    root = ET.fromstring(to_urdf(male, root="r_foot"))
    joints = root.findall("joint")
    revolute = [j for j in joints if j.get("type") == "revolute"]
    assert sorted(j.get("name") for j in revolute) == sorted(male.dof_names)
    links = {link.get("name") for link in root.findall("link")}
    assert set(male.segment_names) <= links
    masses = [float(m.get("value")) for m in root.iter("mass")]
    assert sum(masses) == pytest.approx(male.total_mass)
    assert len(root.findall("link/collision/geometry/cylinder")) >= 17


def test_posed_urdf_matches_our_kinematics(male: HumanModel) -> None:
    pin = pytest.importorskip("pinocchio")
    q = random_posture(male, np.random.default_rng(8))
    pm = pin.buildModelFromXML(to_urdf(male, root="pelvis", q=q))
    assert pm.nq == 0
    pd = pm.createData()
    pin.framesForwardKinematics(pm, pd, np.zeros(0))
    T = male.segment_poses(q, T_root=np.eye(4))
    for s in male.segment_names:
        M = pd.oMf[pm.getFrameId(s)]
        assert np.allclose(M.homogeneous, T[s], atol=1e-9)


def test_cli_model_writes_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m.json"
    assert main(["model", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert [d["sex"] for d in data] == ["male", "female"]
    for d in data:
        assert d["total_mass_kg"] == pytest.approx(d["body_mass_kg"])
        assert d["stature_error_rel"] < 0.01
        assert len(d["model"]["dofs"]) == 41
    text = capsys.readouterr().out
    assert "r_shoulder" in text and "whole-body COM" in text


def test_cli_errors_exit_nonzero(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["model", "--stature", "3.0", "--mass", "70"]) == 2
    assert "stature_m" in capsys.readouterr().err
    assert main(["urdf", "--sex", "male", "--out", str(tmp_path / "m.urdf")]) == 0
    assert (tmp_path / "m.urdf").read_text().startswith("<?xml")
