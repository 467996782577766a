"""Core-only smoke test: the package imports and works without the test extras (no Pinocchio)."""

from __future__ import annotations

import subprocess
import sys


def test_core_import_without_test_extras() -> None:
    code = (
        "import sys; sys.modules['pinocchio'] = None; sys.modules['hypothesis'] = None\n"
        "import numpy as np\n"
        "from dhm_posture import HumanModel\n"
        "m = HumanModel.from_stature_mass('female', 1.62, 60.0)\n"
        "assert abs(m.total_mass - 60.0) < 1e-9\n"
        "print(m.center_of_mass(np.zeros(m.n_dof))[2])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    z = float(out.stdout.strip())
    assert 0.54 * 1.62 < z < 0.59 * 1.62
