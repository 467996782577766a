"""Benchmark: forward kinematics + whole-body COM + gravity joint torques for one posture.

Ours: the CasADi function ``fk_com_gravity`` (18 segment frames, COM, 41 gravity torques),
JIT-compiled and called through a ``casadi.FunctionBuffer`` (FastEvaluator). Peer, in the same
run: Pinocchio on the URDF export of the same manikin, ``forwardKinematics + centerOfMass +
computeGeneralizedGravity``. Goals: ours <= 3x Pinocchio's time; building the CasADi functions
<= 2 s without JIT.

Run: ``.venv/bin/python benchmarks/bench_model.py``
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import figure, machine, time_per_call

from dhm_posture import HumanModel
from dhm_posture.model.functions import ManikinFunctions
from dhm_posture.model.urdf import to_urdf


def main() -> None:
    import casadi
    import pinocchio as pin

    print("machine:", machine())
    print(f"casadi {casadi.__version__}, pinocchio {pin.__version__}")
    model = HumanModel.from_percentile("male", 50)
    root = "r_foot"

    t = time.perf_counter()
    ManikinFunctions(model.skeleton, root, jit=False)
    build_s = time.perf_counter() - t
    t = time.perf_counter()
    fj = ManikinFunctions(model.skeleton, root, jit=True)
    ev = fj.fast_evaluator()
    ev(np.zeros(model.n_dof), np.eye(4))  # first call triggers nothing more; compile is in the ctor
    build_jit_s = time.perf_counter() - t
    f_nojit = model.functions(root).fast_evaluator()

    pm = pin.buildModelFromXML(to_urdf(model, root=root))
    pd = pm.createData()
    rng = np.random.default_rng(0)
    q = rng.uniform(model.lower, model.upper)
    qp = np.zeros(pm.nq)
    for jid in range(1, pm.njoints):
        qp[pm.joints[jid].idx_q] = q[model.dof_index(pm.names[jid])]
    T = np.eye(4)

    # same numbers from both (sanity: the benchmark compares equal work)
    _, _, tau = ev(q, T)
    g = pin.computeGeneralizedGravity(pm, pd, qp)
    g_ours = np.array([g[pm.joints[pm.getJointId(n)].idx_v] for n in model.dof_names])
    assert np.abs(g_ours - tau.ravel()).max() < 1e-9

    def ours() -> None:
        ev(q, T)

    def ours_nojit() -> None:
        f_nojit(q, T)

    def peer() -> None:
        pin.forwardKinematics(pm, pd, qp)
        pin.centerOfMass(pm, pd, qp)
        pin.computeGeneralizedGravity(pm, pd, qp)

    rounds = []
    for _ in range(3):  # interleave to share the machine's noise
        rounds.append((time_per_call(ours), time_per_call(ours_nojit), time_per_call(peer)))
    t_ours = float(np.median([r[0] for r in rounds]))
    t_nojit = float(np.median([r[1] for r in rounds]))
    t_peer = float(np.median([r[2] for r in rounds]))
    print(f"ours (JIT, FunctionBuffer)      {t_ours * 1e6:8.2f} us")
    print(f"ours (no JIT, FunctionBuffer)   {t_nojit * 1e6:8.2f} us")
    print(f"Pinocchio FK + COM + gravity    {t_peer * 1e6:8.2f} us")
    print(f"ratio ours/Pinocchio            {t_ours / t_peer:8.2f}")
    print(f"build CasADi functions (no JIT) {build_s:8.3f} s;  with JIT compile {build_jit_s:8.3f} s")
    figure("bench_model", "fk_com_gravity_time_jit", t_ours * 1e6, "us", "", "pinocchio")
    figure("bench_model", "fk_com_gravity_time_nojit", t_nojit * 1e6, "us", "", "pinocchio")
    figure("bench_model", "pinocchio_fk_com_gravity_time", t_peer * 1e6, "us", "", "self")
    figure("bench_model", "ratio_ours_jit_over_pinocchio", t_ours / t_peer, "x", "<= 3", "pinocchio")
    figure("bench_model", "build_functions_nojit", build_s, "s", "<= 2", "")
    figure("bench_model", "build_functions_jit", build_jit_s, "s", "", "")


if __name__ == "__main__":
    main()
