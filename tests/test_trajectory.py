"""Minimum-jerk / Todorov trajectories: analytic cases and the Appendix A example of De Magistris et al."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from dhm_posture.dynamics.trajectory import (
    MinJerkTrajectory,
    PoseTrajectory,
    TrajectoryError,
    todorov,
    todorov_pose,
)

# Appendix A, eq. (A.1): right-hand position [m] and quaternion of the five via points, T_D = 1.3 s
A1 = np.array([
    [0.26, 0.01, 0.86, -0.50, -0.53, -0.51, 0.45],
    [0.31, 0.11, 0.92, -0.50, -0.53, -0.51, 0.45],
    [0.36, 0.06, 0.94, -0.50, -0.53, -0.51, 0.45],
    [0.26, 0.01, 0.86, -0.50, -0.53, -0.51, 0.45],
    [0.36, 0.16, 0.96, -0.50, -0.53, -0.51, 0.45],
])
P = A1[:, :3]
T_D = 1.3


@pytest.fixture(scope="module")
def example() -> MinJerkTrajectory:
    return todorov(P, T_D)


def test_single_segment_is_the_flash_hogan_polynomial() -> None:
    x0, x1, T = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.1, 0.2]), 0.8
    tr = MinJerkTrajectory([x0, x1], [0.0, T])
    D = x1 - x0
    t = np.linspace(0, T, 41)
    tau = t / T
    ref = x0 + np.outer(10 * tau**3 - 15 * tau**4 + 6 * tau**5, D)
    assert np.abs(tr.position(t) - ref).max() <= 1e-14
    # symmetric bell: one maximum, at T/2, of 1.875 |D| / T; jerk cost 720 |D|^2 / T^5
    sp = tr.speed(np.linspace(0, T, 2001))
    assert int(np.argmax(sp)) == 1000
    assert np.all(np.diff(sp[:1001]) > 0) and np.all(np.diff(sp[1000:]) < 0)
    assert sp.max() == pytest.approx(1.875 * np.linalg.norm(D) / T, rel=1e-12)
    assert tr.total_jerk() == pytest.approx(720 * D @ D / T**5, rel=1e-12)


def test_midpoint_via_point_on_a_line_changes_nothing() -> None:
    """A via point at the middle of a straight rest-to-rest move, passed at T/2, is on the one-segment optimum."""
    x0, x1, T = np.zeros(3), np.array([0.3, 0.2, -0.1]), 1.0
    one = MinJerkTrajectory([x0, x1], [0, T])
    two = MinJerkTrajectory([x0, 0.5 * (x0 + x1), x1], [0, T / 2, T])
    t = np.linspace(0, T, 101)
    assert np.abs(two.position(t) - one.position(t)).max() <= 1e-12
    assert two.via_velocities[1] == pytest.approx(1.875 * x1 / T, abs=1e-12)
    assert two.total_jerk() == pytest.approx(one.total_jerk(), rel=1e-12)
    # and Todorov's time optimisation keeps the passage time at T/2
    assert todorov([x0, 0.5 * (x0 + x1), x1], T).times[1] == pytest.approx(T / 2, abs=1e-6)


def test_linear_solve_is_the_minimum_over_via_velocities_and_accelerations(example: MinJerkTrajectory) -> None:
    """Independent minimisation of J over the interior (v, a) finds the same optimum."""
    t = example.times

    def J(z: np.ndarray) -> float:
        v = np.zeros((5, 3))
        a = np.zeros((5, 3))
        v[1:4] = z[:9].reshape(3, 3)
        a[1:4] = z[9:].reshape(3, 3)
        return MinJerkTrajectory(P, t, velocities=v, accelerations=a).total_jerk()

    z_opt = np.concatenate([example.via_velocities[1:4].ravel(), example.via_accelerations[1:4].ravel()])
    res = minimize(J, np.zeros(18), method="BFGS", options={"gtol": 1e-10})
    assert res.fun == pytest.approx(example.total_jerk(), rel=1e-8)
    assert np.abs(res.x - z_opt).max() <= 1e-4 * np.abs(z_opt).max()


def test_appendix_a_end_conditions_via_points_and_continuity(example: MinJerkTrajectory) -> None:
    tr = example
    assert tr.times[0] == 0 and tr.times[-1] == T_D
    for t in (0.0, T_D):
        assert np.abs(tr.velocity(t)).max() <= 1e-9
        assert np.abs(tr.acceleration(t)).max() <= 1e-9
    # passes through the via points exactly, at the passage times (from either side)
    for side in ("left", "right"):
        assert np.abs(tr.derivative(tr.times, 0, side=side) - P).max() <= 1e-12
    # continuity at the interior via points: velocity, acceleration, and (optimality) jerk and snap
    for ti in tr.times[1:-1]:
        for order, tol in ((1, 1e-9), (2, 1e-9), (3, 1e-8), (4, 1e-6)):
            jump = tr.derivative(ti, order, side="left") - tr.derivative(ti, order, side="right")
            assert np.abs(jump).max() <= tol, (ti, order)
    assert np.all(np.diff(tr.times) > 0)


def test_appendix_a_times_are_a_jerk_minimum(example: MinJerkTrajectory) -> None:
    """Nelder-Mead's passage times: moving any interior time by 2 ms raises the optimal jerk."""
    J = example.total_jerk()
    for i in (1, 2, 3):
        for dt in (-2e-3, 2e-3):
            t = example.times.copy()
            t[i] += dt
            assert MinJerkTrajectory(P, t).total_jerk() > J
    # not optimising the times (chord-length times) gives more jerk; so does stopping at each via point
    chord = todorov(P, T_D, optimise_times=False)
    naive = MinJerkTrajectory(P, example.times, velocities=0.0, accelerations=0.0)
    assert J < chord.total_jerk() < naive.total_jerk()
    print(f"\nA.1 passage times {np.round(example.times, 4)} s; jerk {J:.1f} (Todorov) vs "
          f"{chord.total_jerk():.1f} (chord times) vs {naive.total_jerk():.1f} (zero via velocities) m^2/s^5")


def test_appendix_a_speed_profile_is_bell_shaped(example: MinJerkTrajectory) -> None:
    t = np.linspace(0, T_D, 13001)
    sp = example.speed(t)
    assert np.all(sp[1:-1] > 0)  # never stops at a via point
    inner = (sp[1:-1] > sp[:-2]) & (sp[1:-1] >= sp[2:])
    peaks = t[1:-1][inner]
    lows = t[1:-1][(sp[1:-1] < sp[:-2]) & (sp[1:-1] <= sp[2:])]
    # at most one speed maximum per segment, and the profile rises from rest to the first peak
    # and falls back to rest after the last one (bell-shaped ends)
    assert 1 <= len(peaks) <= len(example.times) - 1
    first, last = np.searchsorted(t, peaks[0]), np.searchsorted(t, peaks[-1])
    assert np.all(np.diff(sp[: first + 1]) > 0) and np.all(np.diff(sp[last:]) < 0)
    print(f"\nA.1 speed maxima {np.round(sp[1:-1][inner], 3)} m/s at {np.round(peaks, 3)} s; "
          f"minima at {np.round(lows, 3)} s")


def test_appendix_a_two_thirds_power_law(example: MinJerkTrajectory) -> None:
    """c = v kappa^(1/3) is roughly constant away from the start and end (Fig. A.8 D)."""
    t = np.linspace(0, T_D, 2601)
    c = example.power_law_gain(t)
    stats = {}
    for lo in (0.1, 0.2):
        m = (t > lo * T_D) & (t < (1 - lo) * T_D)
        stats[lo] = (float(np.mean(c[m])), float(np.std(c[m]) / np.mean(c[m])))
    print(f"\n2/3 power law gain c [m^(2/3)/s]: 10-90 % of T: mean {stats[0.1][0]:.3f}, CV {stats[0.1][1]:.3f}; "
          f"20-80 %: mean {stats[0.2][0]:.3f}, CV {stats[0.2][1]:.3f}")
    assert stats[0.1][1] < 0.25
    assert stats[0.2][1] < 0.10
    # log-log fit of speed against radius of curvature over 20-80 % of T: exponent near 1/3, tight fit
    m = (t > 0.2 * T_D) & (t < 0.8 * T_D)
    logR = np.log(1.0 / example.curvature(t[m]))
    logv = np.log(example.speed(t[m]))
    beta, _ = np.polyfit(logR, logv, 1)
    r = np.corrcoef(logR, logv)[0, 1]
    print(f"speed ~ R^beta over 20-80 % of T: beta = {beta:.3f} (law: 1/3), r = {r:.3f}")
    assert 0.2 < beta < 0.45 and r > 0.9


def test_finite_difference_velocity_acceleration(example: MinJerkTrajectory) -> None:
    rng = np.random.default_rng(5)
    ts = rng.uniform(0.01, T_D - 0.01, 50)
    h = 1e-6
    for tr in (example, MinJerkTrajectory(P, example.times, velocities=0.0, accelerations=0.0)):
        v_fd = (tr.position(ts + h) - tr.position(ts - h)) / (2 * h)
        a_fd = (tr.velocity(ts + h) - tr.velocity(ts - h)) / (2 * h)
        j_fd = (tr.acceleration(ts + h) - tr.acceleration(ts - h)) / (2 * h)
        assert np.abs(v_fd - tr.velocity(ts)).max() <= 1e-7 * np.abs(tr.velocity(ts)).max()
        assert np.abs(a_fd - tr.acceleration(ts)).max() <= 1e-6 * np.abs(tr.acceleration(ts)).max()
        assert np.abs(j_fd - tr.jerk(ts)).max() <= 1e-5 * np.abs(tr.jerk(ts)).max()


def test_sample(example: MinJerkTrajectory) -> None:
    s = example.sample(0.01)
    assert s.t[0] == 0 and s.t[-1] == pytest.approx(T_D) and len(s.t) == 131
    assert np.allclose(s.position, example.position(s.t)) and s.velocity.shape == (131, 3)
    s2 = example.sample(0.3)  # 1.3 is not a multiple: the end is appended
    assert s2.t.tolist() == pytest.approx([0, 0.3, 0.6, 0.9, 1.2, 1.3])
    assert set(s.to_dict()) == {"t", "position", "velocity", "acceleration"}


def test_pose_trajectory_appendix_a_and_fixed_axis_rotation() -> None:
    # A.1: constant orientation -> the orientation stays put, times as for the position alone
    pose = todorov_pose(P, A1[:, 3:], T_D)
    assert np.allclose(pose.times, todorov(P, T_D).times, atol=1e-9)
    q0 = A1[0, 3:] / np.linalg.norm(A1[0, 3:])
    q0 = q0 if q0[0] >= 0 else -q0
    t = np.linspace(0, T_D, 27)
    assert np.abs(pose.orientation(t) - q0).max() <= 1e-12
    assert np.abs(pose.angular_velocity(t)).max() <= 1e-9
    # a rotation about z through 0 -> 90 -> 200 deg (beyond pi: the branch continues) is min-jerk of the angle
    ang = np.radians([0.0, 90.0, 200.0])
    quats = np.stack([[np.cos(a / 2), 0, 0, np.sin(a / 2)] for a in ang])
    times = [0.0, 0.4, 1.0]
    rot = PoseTrajectory(np.zeros((3, 3)), quats, times)
    scalar = MinJerkTrajectory(ang, times)
    tt = np.linspace(0, 1, 51)
    th = scalar.position(tt)[:, 0]
    ref = np.stack([np.cos(th / 2), np.zeros_like(th), np.zeros_like(th), np.sin(th / 2)], axis=1)
    ref *= np.where(ref[:, :1] < 0, -1.0, 1.0)
    assert np.abs(rot.orientation(tt) - ref).max() <= 1e-12
    w = rot.angular_velocity(tt[1:-1])
    assert np.abs(w[:, 2] - scalar.velocity(tt[1:-1])[:, 0]).max() <= 1e-6
    assert np.abs(rot.angular_velocity(0.0)).max() <= 1e-9 and np.abs(rot.angular_velocity(1.0)).max() <= 1e-9


@pytest.mark.parametrize(("args", "match"), [
    (([[0, 0, 0]], [0.0]), "n >= 2"),
    (([[0, 0, 0], [1, 0, 0]], [0.0, 0.0]), "strictly increasing"),
    (([[0, 0, 0], [1, 0, 0]], [0.0, 1.0, 2.0]), "one passage time"),
    (([[0, 0, 0], [np.nan, 0, 0]], [0.0, 1.0]), "non-finite"),
])
def test_bad_input_raises(args: tuple, match: str) -> None:
    with pytest.raises(TrajectoryError, match=match):
        MinJerkTrajectory(*args)


def test_bad_duration_and_dt_raise(example: MinJerkTrajectory) -> None:
    with pytest.raises(TrajectoryError, match="T"):
        todorov(P, 0.0)
    with pytest.raises(TrajectoryError, match="dt"):
        example.sample(-0.1)
    with pytest.raises(TrajectoryError, match="0 to T"):
        todorov(P, T_D, times=[0, 0.2, 0.5, 0.8, 1.0])
    with pytest.raises(TrajectoryError, match="quaternions"):
        todorov_pose(P, np.zeros((5, 4)), T_D)
