"""Minimum-jerk trajectories through via points (De Magistris et al., sec. 3.2 and App. A).

A trajectory through via points ``x_0 .. x_n`` (any dimension d) with passage times
``t_0 < .. < t_n`` is one 5th-order polynomial per segment, fixed by the position, velocity and
acceleration at both of its ends (Flash & Hogan 1985). With the positions and times given, the
total jerk

.. math:: J = \\int_{t_0}^{t_n} \\lVert \\dddot x(t) \\rVert^2 \\, dt

is a quadratic form in the via-point velocities and accelerations; Todorov's method (Todorov &
Jordan 1998) sets its gradient with respect to the *interior* velocities and accelerations to
zero and solves the resulting linear system (the ends are at rest: zero velocity and
acceleration). The optimum is C4 at the via points: jerk and snap are continuous as well, not
only velocity and acceleration. The passage times are then chosen by minimising that optimal
jerk over the interior times with the total duration fixed, by the Nelder-Mead simplex method.

Per segment k of duration ``h_k`` with local time ``s = (t - t_k) / h_k`` in [0, 1], the
polynomial is ``x(s) = sum_i c_i s^i`` with boundary values ``(x, h v, h^2 a)`` at both ends;
its jerk cost is ``h^-5 b^T M^T Q M b`` with ``Q = [[36, 72, 120], [72, 192, 360],
[120, 360, 720]]`` on ``(c_3, c_4, c_5)``.

Orientation (:class:`PoseTrajectory`): orientations are expressed as rotation vectors relative
to the start orientation, ``r_i = log(R_0^T R_i)`` (each via orientation's rotation vector is
taken on the branch nearest to the previous one, so a path does not jump by 2 pi), and the
rotation vector is interpolated by the same minimum-jerk scheme with the same passage times;
``R(t) = R_0 exp(r(t))``. The via orientations are met exactly and the angular velocity and
acceleration are zero at both ends (``r``'s derivatives are). For rotations about a fixed axis
this is exactly min-jerk of the angle; otherwise it is min-jerk in the rotation-vector chart of
the start orientation (accurate while the rotations stay well below pi).

Units: times [s]; positions in the units of the points ([m] for positions, [rad] for
rotation vectors); velocities per second, etc.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from dhm_posture.errors import DhmPostureError

__all__ = [
    "MinJerkTrajectory",
    "PoseTrajectory",
    "TrajectoryError",
    "TrajectorySamples",
    "jerk_quadratic_form",
    "todorov",
    "todorov_pose",
]


class TrajectoryError(DhmPostureError, ValueError):
    """Bad via points, passage times or durations (the message names the field and the fix)."""


# quintic in s on [0, 1]: rows are (p, p', p'') at s = 0 and at s = 1 applied to c_0..c_5
_A = np.array([
    [1, 0, 0, 0, 0, 0],
    [0, 1, 0, 0, 0, 0],
    [0, 0, 2, 0, 0, 0],
    [1, 1, 1, 1, 1, 1],
    [0, 1, 2, 3, 4, 5],
    [0, 0, 2, 6, 12, 20],
], dtype=float)
_M = np.linalg.inv(_A)  # coefficients from normalised boundary values (x0, h v0, h^2 a0, x1, h v1, h^2 a1)
_Q = np.zeros((6, 6))
_Q[3:, 3:] = [[36.0, 72.0, 120.0], [72.0, 192.0, 360.0], [120.0, 360.0, 720.0]]
_H1 = _M.T @ _Q @ _M  # jerk cost of a unit-duration segment in its normalised boundary values


def jerk_quadratic_form(h: float) -> np.ndarray:
    """6x6 matrix H with ``J = b^T H b`` the jerk cost of one segment of duration ``h`` [s].

    ``b = (x0, v0, a0, x1, v1, a1)`` (one coordinate); J in [unit^2 / s^5].
    """
    S = np.diag([1.0, h, h * h, 1.0, h, h * h])
    return S @ _H1 @ S / h**5


@dataclass(frozen=True)
class TrajectorySamples:
    """A sampled trajectory.

    Attributes:
        t: sample times (k,) [s].
        position, velocity, acceleration: (k, d) arrays [unit], [unit/s], [unit/s^2].
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (lists)."""
        return {"t": self.t.tolist(), "position": self.position.tolist(), "velocity": self.velocity.tolist(),
                "acceleration": self.acceleration.tolist()}


def _as_points(points: ArrayLike, field: str = "points") -> np.ndarray:
    x = np.array(points, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] < 2 or x.shape[1] < 1:
        raise TrajectoryError(f"{field} must be an (n, d) array of n >= 2 via points (start, via points, end), "
                              f"got shape {np.shape(points)}")
    if not np.all(np.isfinite(x)):
        raise TrajectoryError(f"{field} has non-finite values")
    return x


def _as_times(times: ArrayLike, n: int) -> np.ndarray:
    t = np.array(times, dtype=float).reshape(-1)
    if t.size != n:
        raise TrajectoryError(f"times must have one passage time per via point ({n}), got {t.size}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise TrajectoryError(f"times must be finite and strictly increasing [s], got {t.tolist()}")
    return t


def _optimal_boundary(x: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Interior velocities / accelerations minimising the total jerk (rest at both ends).

    Returns:
        ``(v, a, J)``: (n, d) velocities and accelerations and the minimal total jerk.
    """
    n, d = x.shape
    H = np.zeros((3 * n, 3 * n))
    for k, h in enumerate(np.diff(t)):
        H[3 * k: 3 * k + 6, 3 * k: 3 * k + 6] += jerk_quadratic_form(float(h))
    # unknowns per point i: (x_i, v_i, a_i) at 3i, 3i+1, 3i+2; free: v and a of interior points
    free = np.array([3 * i + j for i in range(1, n - 1) for j in (1, 2)], dtype=int)
    y = np.zeros((3 * n, d))
    y[0::3] = x
    if free.size:
        fixed = np.setdiff1d(np.arange(3 * n), free)
        y[free] = np.linalg.solve(H[np.ix_(free, free)], -H[np.ix_(free, fixed)] @ y[fixed])
    J = float(np.einsum("id,ij,jd->", y, H, y))
    return y[1::3].copy(), y[2::3].copy(), J


class MinJerkTrajectory:
    """Piecewise 5th-order (minimum-jerk) trajectory through via points.

    Args:
        points: (n, d) via points, start and end included (a 1-D array is one coordinate).
        times: (n,) strictly increasing passage times [s].
        velocities, accelerations: (n, d) via-point velocities and accelerations. Default
            (both ``None``): rest at both ends and the interior values that minimise the total
            jerk (Todorov's linear solve). Give both to prescribe them (e.g. zeros for the naive
            stop-at-every-via-point trajectory).

    Times outside ``[times[0], times[-1]]`` are clipped to it.

    Raises:
        TrajectoryError: malformed points, times, velocities or accelerations.
    """

    def __init__(self, points: ArrayLike, times: ArrayLike, *, velocities: ArrayLike | None = None,
                 accelerations: ArrayLike | None = None) -> None:
        x = _as_points(points)
        t = _as_times(times, x.shape[0])
        if (velocities is None) != (accelerations is None):
            raise TrajectoryError("give both velocities and accelerations, or neither (optimal interior values)")
        if velocities is None:
            v, a, _ = _optimal_boundary(x, t)
        else:
            v = np.broadcast_to(np.asarray(velocities, float), x.shape).copy()
            a = np.broadcast_to(np.asarray(accelerations, float), x.shape).copy()
            if not (np.all(np.isfinite(v)) and np.all(np.isfinite(a))):
                raise TrajectoryError("velocities and accelerations must be finite")
        h = np.diff(t)
        # normalised boundary values per segment: (n-1, 6, d)
        b = np.stack([x[:-1], h[:, None] * v[:-1], (h**2)[:, None] * a[:-1],
                      x[1:], h[:, None] * v[1:], (h**2)[:, None] * a[1:]], axis=1)
        self._coef = np.einsum("ij,kjd->kid", _M, b)
        self._x, self._t, self._v, self._a, self._h = x, t, v, a, h
        for arr in (self._x, self._t, self._v, self._a, self._coef):
            arr.setflags(write=False)

    # ------------------------------------------------------------------ data
    @property
    def points(self) -> np.ndarray:
        """Via points (n, d)."""
        return self._x

    @property
    def times(self) -> np.ndarray:
        """Passage times (n,) [s]."""
        return self._t

    @property
    def via_velocities(self) -> np.ndarray:
        """Velocities at the via points (n, d)."""
        return self._v

    @property
    def via_accelerations(self) -> np.ndarray:
        """Accelerations at the via points (n, d)."""
        return self._a

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(self._t[-1] - self._t[0])

    @property
    def dim(self) -> int:
        """Dimension d of the points."""
        return int(self._x.shape[1])

    def __repr__(self) -> str:
        return f"MinJerkTrajectory(n_points={len(self._t)}, dim={self.dim}, duration={self.duration:.4g} s)"

    # ------------------------------------------------------------------ evaluation
    def derivative(self, t: ArrayLike, order: int = 0, *, side: str = "right") -> np.ndarray:
        """The ``order``-th time derivative (0..5) at times ``t`` [s].

        Args:
            t: a time or an array of times [s].
            order: 0 position, 1 velocity, 2 acceleration, 3 jerk, 4 snap, 5 crackle.
            side: at a passage time, use the segment after it (``"right"``) or before it (``"left"``).

        Returns:
            (d,) for a scalar ``t``, else (k, d).
        """
        if order not in range(6):
            raise TrajectoryError(f"order must be 0..5, got {order!r}")
        if side not in ("left", "right"):
            raise TrajectoryError(f"side must be 'left' or 'right', got {side!r}")
        ts = np.asarray(t, dtype=float)
        scalar = ts.ndim == 0
        ts = np.clip(np.atleast_1d(ts), self._t[0], self._t[-1])
        seg = np.searchsorted(self._t, ts, side=side) - 1
        seg = np.clip(seg, 0, len(self._h) - 1)
        h = self._h[seg]
        s = (ts - self._t[seg]) / h
        # d^order/ds^order of s^i = i!/(i-order)! s^(i-order)
        out = np.zeros((ts.size, self.dim))
        for i in range(order, 6):
            fac = float(np.prod(np.arange(i - order + 1, i + 1))) if order else 1.0
            out += (fac * s ** (i - order))[:, None] * self._coef[seg, i, :]
        out /= (h**order)[:, None]
        return out[0] if scalar else out

    def position(self, t: ArrayLike) -> np.ndarray:
        """Position at ``t`` [s] ((d,) or (k, d))."""
        return self.derivative(t, 0)

    def velocity(self, t: ArrayLike) -> np.ndarray:
        """Velocity at ``t`` [s] ((d,) or (k, d)) [unit/s]."""
        return self.derivative(t, 1)

    def acceleration(self, t: ArrayLike) -> np.ndarray:
        """Acceleration at ``t`` [s] ((d,) or (k, d)) [unit/s^2]."""
        return self.derivative(t, 2)

    def jerk(self, t: ArrayLike) -> np.ndarray:
        """Jerk at ``t`` [s] ((d,) or (k, d)) [unit/s^3]."""
        return self.derivative(t, 3)

    def speed(self, t: ArrayLike) -> np.ndarray:
        """Norm of the velocity at ``t`` [unit/s]."""
        return np.linalg.norm(np.atleast_2d(self.velocity(t)), axis=1).reshape(np.shape(t))

    def curvature(self, t: ArrayLike) -> np.ndarray:
        """Path curvature ``|v x a| / |v|^3`` at ``t`` [1/unit] (3-D points only; NaN where at rest)."""
        if self.dim != 3:
            raise TrajectoryError(f"curvature needs 3-D points, these have dimension {self.dim}")
        v = np.atleast_2d(self.velocity(t))
        a = np.atleast_2d(self.acceleration(t))
        sp = np.linalg.norm(v, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            k = np.linalg.norm(np.cross(v, a), axis=1) / sp**3
        return np.where(sp > 0, k, np.nan).reshape(np.shape(t))

    def power_law_gain(self, t: ArrayLike) -> np.ndarray:
        """Velocity gain factor ``c = v kappa^(1/3)`` of the 2/3 power law (paper eq. 7, ``v = c R^(1/3)``)."""
        return self.speed(t) * np.cbrt(self.curvature(t))

    def total_jerk(self) -> float:
        """``J = integral |jerk|^2 dt`` over the trajectory (exact) [unit^2/s^5]."""
        J = 0.0
        for k, h in enumerate(self._h):
            b = np.stack([self._x[k], self._v[k], self._a[k], self._x[k + 1], self._v[k + 1], self._a[k + 1]])
            J += float(np.einsum("id,ij,jd->", b, jerk_quadratic_form(float(h)), b))
        return J

    def sample(self, dt: float) -> TrajectorySamples:
        """Samples every ``dt`` [s] from the start; the end time is always included.

        Raises:
            TrajectoryError: ``dt`` not positive.
        """
        if not np.isfinite(dt) or dt <= 0:
            raise TrajectoryError(f"dt must be a positive time step [s], got {dt!r}")
        n = int(np.floor(self.duration / dt + 1e-9))
        t = self._t[0] + dt * np.arange(n + 1)
        if self._t[-1] - t[-1] > 1e-9 * max(1.0, self.duration):
            t = np.append(t, self._t[-1])
        return TrajectorySamples(t, self.position(t), self.velocity(t), self.acceleration(t))


def _chord_times(x: np.ndarray, T: float) -> np.ndarray:
    """Passage times proportional to the chord length between via points (equal if all coincide)."""
    d = np.linalg.norm(np.diff(x, axis=0), axis=1)
    if d.sum() <= 0:
        d = np.ones_like(d)
    d = np.maximum(d, 1e-3 * d.sum())
    return np.concatenate([[0.0], np.cumsum(d) / d.sum() * T])


def _check_T(T: float) -> float:
    if not isinstance(T, int | float) or not np.isfinite(T) or T <= 0:
        raise TrajectoryError(f"T (total duration) must be a positive number of seconds, got {T!r}")
    return float(T)


def _optimise_times(cost: Any, n: int, T: float, t_init: np.ndarray) -> np.ndarray:
    """Nelder-Mead over the interior passage times; durations ``h = T softmax(w)`` keep them ordered."""
    if n <= 2:
        return t_init
    h0 = np.diff(t_init)
    w0 = np.log(h0[1:] / h0[0])  # w for segment 0 fixed at 0

    def times(w: np.ndarray) -> np.ndarray:
        e = np.exp(np.concatenate([[0.0], w]) - max(0.0, float(np.max(w))))
        return np.concatenate([[0.0], np.cumsum(e) / e.sum() * T])

    J0 = cost(t_init)
    if J0 <= 0:  # nothing moves
        return t_init
    res = minimize(lambda w: cost(times(w)) / J0, w0, method="Nelder-Mead",
                   options={"xatol": 1e-8, "fatol": 1e-12, "maxiter": 4000 * len(w0), "maxfev": 8000 * len(w0)})
    t = times(res.x)
    return t if cost(t) <= J0 else t_init


def todorov(points: ArrayLike, T: float, *, optimise_times: bool = True,
            times: ArrayLike | None = None) -> MinJerkTrajectory:
    """Minimum-jerk trajectory through via points in total time ``T`` (Todorov & Jordan 1998).

    The interior via-point velocities and accelerations come from the linear solve; with
    ``optimise_times`` the interior passage times minimise the total jerk (Nelder-Mead, start
    and end times fixed at 0 and ``T``).

    Args:
        points: (n, d) via points, start and end included.
        T: total duration [s].
        optimise_times: optimise the interior passage times; otherwise use the initial ones.
        times: initial passage times (n,) from 0 to ``T`` [s]; default proportional to the chord
            length between consecutive points.

    Returns:
        The trajectory (times start at 0).

    Raises:
        TrajectoryError: malformed points, ``T`` or times.
    """
    x = _as_points(points)
    T = _check_T(T)
    if times is None:
        t0 = _chord_times(x, T)
    else:
        t0 = _as_times(times, x.shape[0])
        if abs(t0[0]) > 1e-12 or abs(t0[-1] - T) > 1e-12 * max(1.0, T):
            raise TrajectoryError(f"times must run from 0 to T = {T} s, got {t0[0]} .. {t0[-1]}")
    t = _optimise_times(lambda tt: _optimal_boundary(x, tt)[2], x.shape[0], T, t0) if optimise_times else t0
    return MinJerkTrajectory(x, t)


# ---------------------------------------------------------------------- orientation
def _rot_from_wxyz(q: np.ndarray) -> Rotation:
    q = np.asarray(q, float)
    return Rotation.from_quat(q[..., [1, 2, 3, 0]])


def _wxyz(r: Rotation) -> np.ndarray:
    q = r.as_quat()
    return q[..., [3, 0, 1, 2]]


def _relative_rotvecs(quats: np.ndarray) -> np.ndarray:
    """Rotation vectors of ``R_0^T R_i`` on the branch continuing the previous one."""
    R0 = _rot_from_wxyz(quats[0])
    out = [np.zeros(3)]
    for q in quats[1:]:
        r = (R0.inv() * _rot_from_wxyz(q)).as_rotvec()
        th = np.linalg.norm(r)
        if th > 1e-12:  # same rotation: r + 2 pi k r/|r|; take the one nearest to the previous vector
            u = r / th
            ks = np.arange(-2, 3)
            cands = r[None, :] + (2 * np.pi * ks)[:, None] * u[None, :]
            r = cands[np.argmin(np.linalg.norm(cands - out[-1], axis=1))]
        out.append(r)
    return np.array(out)


def _as_quats(quaternions: ArrayLike, n: int) -> np.ndarray:
    q = np.array(quaternions, dtype=float)
    if q.shape != (n, 4) or not np.all(np.isfinite(q)):
        raise TrajectoryError(f"quaternions must be an ({n}, 4) finite array (w, x, y, z), one per via point; "
                              f"got shape {np.shape(quaternions)}")
    norm = np.linalg.norm(q, axis=1)
    if np.any(norm < 1e-6):
        raise TrajectoryError("quaternions must be non-zero (w, x, y, z); they are normalised here")
    return q / norm[:, None]


class PoseTrajectory:
    """Minimum-jerk position and orientation through via poses (same passage times for both).

    Args:
        positions: (n, 3) via positions [m].
        quaternions: (n, 4) via orientations, unit quaternions ``(w, x, y, z)`` (normalised here).
        times: (n,) passage times [s].

    The orientation is min-jerk in the rotation vector relative to the first orientation (see
    the module docstring).
    """

    def __init__(self, positions: ArrayLike, quaternions: ArrayLike, times: ArrayLike) -> None:
        x = _as_points(positions, "positions")
        if x.shape[1] != 3:
            raise TrajectoryError(f"positions must be (n, 3) [m], got shape {x.shape}")
        q = _as_quats(quaternions, x.shape[0])
        self.translation = MinJerkTrajectory(x, times)
        #: rotation vectors relative to the start orientation [rad]
        self.rotation = MinJerkTrajectory(_relative_rotvecs(q), times)
        self._R0 = _rot_from_wxyz(q[0])

    @property
    def times(self) -> np.ndarray:
        """Passage times [s]."""
        return self.translation.times

    def position(self, t: ArrayLike) -> np.ndarray:
        """Position at ``t`` [m]."""
        return self.translation.position(t)

    def velocity(self, t: ArrayLike) -> np.ndarray:
        """Linear velocity at ``t`` [m/s]."""
        return self.translation.velocity(t)

    def acceleration(self, t: ArrayLike) -> np.ndarray:
        """Linear acceleration at ``t`` [m/s^2]."""
        return self.translation.acceleration(t)

    def orientation(self, t: ArrayLike) -> np.ndarray:
        """Orientation at ``t`` as unit quaternions ``(w, x, y, z)`` ((4,) or (k, 4))."""
        r = self.rotation.position(t)
        q = _wxyz(self._R0 * Rotation.from_rotvec(r))
        return q * np.where(q[..., :1] < 0, -1.0, 1.0)

    def rotation_matrix(self, t: float) -> np.ndarray:
        """Orientation at time ``t`` as a 3x3 rotation matrix."""
        return (self._R0 * Rotation.from_rotvec(self.rotation.position(t))).as_matrix()

    def angular_velocity(self, t: ArrayLike, *, eps: float = 1e-6) -> np.ndarray:
        """World angular velocity at ``t`` [rad/s] (central difference of the orientation, step ``eps`` [s])."""
        ts = np.atleast_1d(np.asarray(t, float))
        lo = np.clip(ts - eps, self.times[0], self.times[-1])
        hi = np.clip(ts + eps, self.times[0], self.times[-1])
        Ra = self._R0 * Rotation.from_rotvec(self.rotation.position(lo))
        Rb = self._R0 * Rotation.from_rotvec(self.rotation.position(hi))
        w = (Rb * Ra.inv()).as_rotvec() / (hi - lo)[:, None]
        return w[0] if np.ndim(t) == 0 else w


def todorov_pose(positions: ArrayLike, quaternions: ArrayLike, T: float, *, optimise_times: bool = True,
                 rotation_length: float = 0.1) -> PoseTrajectory:
    """Todorov's minimum-jerk trajectory for via poses (position and orientation) in time ``T``.

    The passage times minimise ``J_translation + rotation_length^2 J_rotation`` (Nelder-Mead),
    so both are passed through the via poses at the same times.

    Args:
        positions: (n, 3) [m].
        quaternions: (n, 4) ``(w, x, y, z)``.
        T: total duration [s].
        optimise_times: optimise the interior passage times (else chord-length times).
        rotation_length: length [m/rad] weighting rotational against translational jerk.

    Returns:
        The pose trajectory.
    """
    x = _as_points(positions, "positions")
    q = _as_quats(quaternions, x.shape[0])
    T = _check_T(T)
    if not np.isfinite(rotation_length) or rotation_length < 0:
        raise TrajectoryError(f"rotation_length must be a non-negative length [m/rad], got {rotation_length!r}")
    r = _relative_rotvecs(q)
    y = np.hstack([x, rotation_length * r])
    t0 = _chord_times(y, T)
    t = _optimise_times(lambda tt: _optimal_boundary(y, tt)[2], x.shape[0], T, t0) if optimise_times else t0
    return PoseTrajectory(x, q, t)

