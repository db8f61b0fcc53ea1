"""Cartesian point-to-point (P2P) motion of the TCP, as the paper plans it (Section II.C).

Translation follows the straight line from start to target with a cubic time law and zero velocity at
both ends, the paper's equation (1)::

    p(t) = a0 + a1 t + a2 t^2 + a3 t^3,   a0 = p0, a1 = 0, a2 = 3 dp / T^2, a3 = -2 dp / T^3

Orientation follows the shortest great-circle arc between the start and target quaternions (SLERP, the
paper's equation (2)) with a scale factor ``s(t)``:

* ``"linear"``: ``s = t / T`` as in the paper; the angular velocity is constant and jumps at both ends;
* ``"cubic"``: ``s = 3 tau^2 - 2 tau^3`` with ``tau = t / T``, so ``s(0) = s'(0) = s'(T) = 0``, ``s(T) = 1``:
  the orientation starts and stops smoothly, which shortens the settling time.

``T`` is the execution time ``t_exc``. Poses are ``T_base_tcp`` in whatever frame the caller plans in
(usually the robot base); velocities are expressed in that same frame, the linear one at the TCP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rpsdt_cosim.spatial import Pose, quat_multiply

Vector = NDArray[np.float64]
OrientationProfile = Literal["linear", "cubic"]

# Below this half-angle (rad) SLERP's 1/sin(Omega) loses digits; normalised linear interpolation differs
# from it by O(Omega^3) there, far below any tolerance.
_SMALL_HALF_ANGLE = 1e-6


class Twist(NamedTuple):
    """TCP velocity: ``linear_m_s`` (3,) of the TCP point and ``angular_rad_s`` (3,), in the planning frame."""

    linear_m_s: Vector
    angular_rad_s: Vector


def cubic_blend(tau: ArrayLike) -> Vector:
    """``3 tau^2 - 2 tau^3``: 0 -> 1 on ``tau`` in [0, 1] with zero slope at both ends."""
    x = np.asarray(tau, dtype=float)
    blend: Vector = x * x * (3.0 - 2.0 * x)
    return blend


def cubic_blend_rate(tau: ArrayLike) -> Vector:
    """Derivative of :func:`cubic_blend` with respect to ``tau``: ``6 tau (1 - tau)``."""
    x = np.asarray(tau, dtype=float)
    return 6.0 * x * (1.0 - x)


@dataclass(frozen=True, eq=False)
class CartesianP2P:
    """Straight-line, shortest-arc P2P motion of the TCP from ``start`` to ``target`` in ``t_exc_s``.

    Parameters
    ----------
    start, target
        TCP poses at ``t = 0`` and ``t = t_exc_s`` (m, unit quaternions), in one frame.
    t_exc_s
        Execution time ``t_exc`` (s), > 0.
    orientation_profile
        ``"linear"`` (``s = t / t_exc``, the paper's eq. 2) or ``"cubic"`` (zero end rates).

    Notes
    -----
    Times outside ``[0, t_exc_s]`` are clamped: before the motion the TCP is at ``start``, after it at
    ``target`` (where it rests while the robot settles), with zero velocity.
    """

    start: Pose
    target: Pose
    t_exc_s: float
    orientation_profile: OrientationProfile = "linear"
    _delta_m: Vector = field(init=False, repr=False)
    _q0: Vector = field(init=False, repr=False)
    _q1: Vector = field(init=False, repr=False)
    _half_angle: float = field(init=False, repr=False)
    _rotvec: Vector = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.t_exc_s) and self.t_exc_s > 0.0):
            raise ValueError(f"t_exc_s must be a positive number of seconds, got {self.t_exc_s!r}")
        if self.orientation_profile not in ("linear", "cubic"):
            raise ValueError(f"orientation_profile must be 'linear' or 'cubic', got {self.orientation_profile!r}")
        q0 = self.start.quat_wxyz
        q1 = self.target.quat_wxyz
        # q and -q are the same rotation; SLERP between them takes the arc through whichever sign is nearer,
        # so flip the target into the start's hemisphere to get the shortest arc.
        if float(np.dot(q0, q1)) < 0.0:
            q1 = -q1
        q_rel = quat_multiply(q1, q0 * np.array([1.0, -1.0, -1.0, -1.0]))  # q1 * q0^-1, w >= 0
        sin_half = float(np.linalg.norm(q_rel[1:]))
        # atan2 keeps full precision at small angles, where arccos(q0 . q1) loses half the digits.
        half_angle = math.atan2(sin_half, float(q_rel[0]))
        rotvec = q_rel[1:] * (2.0 * half_angle / sin_half) if sin_half > 0.0 else np.zeros(3)
        object.__setattr__(self, "_delta_m", self.target.position_m - self.start.position_m)
        object.__setattr__(self, "_q0", q0)
        object.__setattr__(self, "_q1", q1)
        object.__setattr__(self, "_half_angle", half_angle)
        object.__setattr__(self, "_rotvec", rotvec)

    # -- geometry of the motion ---------------------------------------------------------------------------

    @property
    def distance_m(self) -> float:
        """Length of the straight translation (m)."""
        return float(np.linalg.norm(self._delta_m))

    @property
    def rotation_angle_rad(self) -> float:
        """Angle of the shortest rotation from start to target orientation (rad, in [0, pi])."""
        return 2.0 * self._half_angle

    @property
    def rotation_vector_rad(self) -> Vector:
        """Axis times angle (rad) of ``R_target R_start^T``, in the planning frame."""
        rotvec: Vector = self._rotvec.copy()
        return rotvec

    def _tau(self, times_s: ArrayLike) -> Vector:
        tau: Vector = np.clip(np.asarray(times_s, dtype=float) / self.t_exc_s, 0.0, 1.0)
        return tau

    def _s_and_rate(self, tau: Vector) -> tuple[Vector, Vector]:
        """``s(tau)`` and ``ds/dt`` (1/s) of the orientation profile."""
        if self.orientation_profile == "linear":
            return tau, np.full_like(tau, 1.0 / self.t_exc_s)
        return cubic_blend(tau), cubic_blend_rate(tau) / self.t_exc_s

    def _positions(self, tau: Vector) -> Vector:
        sigma = cubic_blend(tau)[..., None]
        # (1 - sigma) p0 + sigma p1: a convex combination, so every point is on the segment and the ends
        # are the given positions bit for bit.
        return (1.0 - sigma) * self.start.position_m + sigma * self.target.position_m

    def _slerp(self, s: Vector) -> Vector:
        """Quaternions (..., 4) at fractions ``s`` along the shortest arc (not sign-canonicalised)."""
        s_col = s[..., None]
        omega = self._half_angle
        if omega < _SMALL_HALF_ANGLE:
            q = (1.0 - s_col) * self._q0 + s_col * self._q1
            out: Vector = q / np.linalg.norm(q, axis=-1, keepdims=True)
            return out
        sin_omega = math.sin(omega)
        w0 = np.sin((1.0 - s_col) * omega) / sin_omega
        w1 = np.sin(s_col * omega) / sin_omega
        slerped: Vector = w0 * self._q0 + w1 * self._q1
        return slerped

    @property
    def arc(self) -> tuple[Vector, Vector, float]:
        """The SLERP's start and end quaternions (the end in the start's hemisphere) and half-angle (rad)."""
        return self._q0, self._q1, self._half_angle

    # -- evaluation ----------------------------------------------------------------------------------------

    def pose_at(self, t_s: float) -> Pose:
        """TCP pose at time ``t_s`` (s from the start of the motion), clamped to ``[0, t_exc_s]``."""
        if t_s <= 0.0:
            return self.start
        if t_s >= self.t_exc_s:
            return self.target
        # _tau, _s_and_rate, _positions and _slerp on one float: the same IEEE operations (math.sin is the
        # C library's, as numpy's float64 sin), without numpy's per-call cost on 0-d arrays.
        tau = min(max(float(t_s) / self.t_exc_s, 0.0), 1.0)
        sigma = tau * tau * (3.0 - 2.0 * tau)
        s = tau if self.orientation_profile == "linear" else sigma
        position = (1.0 - sigma) * self.start.position_m + sigma * self.target.position_m
        omega = self._half_angle
        if omega < _SMALL_HALF_ANGLE:
            q = (1.0 - s) * self._q0 + s * self._q1
            return Pose(position, q / np.linalg.norm(q))
        sin_omega = math.sin(omega)
        w0 = math.sin((1.0 - s) * omega) / sin_omega
        w1 = math.sin(s * omega) / sin_omega
        return Pose(position, w0 * self._q0 + w1 * self._q1)

    def velocity_at(self, t_s: float) -> Twist:
        """TCP velocity at ``t_s``: linear (m/s) at the TCP and angular (rad/s), in the planning frame.

        Zero outside ``[0, t_exc_s]``. With the ``"linear"`` profile the angular velocity is the constant
        ``rotation_vector_rad / t_exc_s`` on the closed interval, so it jumps at both ends.
        """
        if t_s < 0.0 or t_s > self.t_exc_s:
            return Twist(np.zeros(3), np.zeros(3))
        tau = float(self._tau(t_s))
        _, s_rate = self._s_and_rate(np.array(tau))
        linear = self._delta_m * (float(cubic_blend_rate(tau)) / self.t_exc_s)
        return Twist(linear, self._rotvec * float(s_rate))

    def sample(self, times_s: ArrayLike) -> tuple[Vector, Vector]:
        """TCP positions (N, 3) in m and quaternions (N, 4) ``(w, x, y, z)`` at ``times_s`` (N,).

        The quaternions stay on the arc from the start's sign, so the sequence is continuous (it may have
        ``w < 0`` after a half turn); ``Pose`` canonicalises them.
        """
        tau = np.atleast_1d(self._tau(times_s))
        sigma = cubic_blend(tau)
        return self.sample_fractions(sigma, tau if self.orientation_profile == "linear" else sigma)

    def sample_fractions(self, sigma: Vector, s: Vector) -> tuple[Vector, Vector]:
        """:meth:`sample` from the translation fractions ``sigma = cubic_blend(tau)`` (N,) and orientation
        fractions ``s`` (N,) of the times, which depend on ``t_exc_s`` and the profile only, so a planner
        that replans the same timing keeps them."""
        quats = self._slerp(s)
        quats[s >= 1.0] = self._q1  # the exact target at and after t_exc
        col = sigma[:, None]
        # As _positions: a convex combination, so the ends are the given positions bit for bit.
        return (1.0 - col) * self.start.position_m + col * self.target.position_m, quats

    def reversed(self) -> CartesianP2P:
        """The same motion from ``target`` back to ``start``."""
        return CartesianP2P(self.target, self.start, self.t_exc_s, self.orientation_profile)
