"""Value objects for rigid-body poses and wrenches, shared by every layer.

Conventions
-----------
* Positions in metres, angles in radians, forces in newtons, moments in newton-metres.
* Quaternions are unit quaternions stored scalar-first, ``(w, x, y, z)``, and always kept with ``w >= 0``
  so that equal rotations compare equal.
* A ``Pose`` ``T_a_b`` maps coordinates in frame ``b`` to frame ``a``: ``p_a = R @ p_b + t``.  The frame
  names live in the variable names (``pose_lab_flange``), not in the object.
* A ``Wrench`` is expressed in some frame at some reference point; ``Wrench.expressed_in`` moves it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

Vector = NDArray[np.floating[Any]]


def _vec3(value: ArrayLike, what: str) -> Vector:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f"{what} must have 3 components, got shape {arr.shape}")
    return arr


def quat_normalize(q: ArrayLike) -> Vector:
    """Return the unit quaternion ``(w, x, y, z)`` with ``w >= 0`` for ``q``."""
    arr = np.asarray(q, dtype=float).reshape(4)
    norm = math.sqrt(float(arr.dot(arr)))  # what np.linalg.norm computes, without its dispatch
    if not math.isfinite(norm) or norm < 1e-12:
        raise ValueError(f"quaternion {arr} has no direction")
    arr = arr / norm
    return -arr if arr[0] < 0.0 else arr


def quat_multiply(a: Vector, b: Vector) -> Vector:
    """Hamilton product ``a * b`` of scalar-first quaternions."""
    # On Python floats: numpy scalars do the same IEEE arithmetic several times slower.
    aw, ax, ay, az = a.tolist() if isinstance(a, np.ndarray) else a
    bw, bx, by, bz = b.tolist() if isinstance(b, np.ndarray) else b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def cross_rows(a: Vector, b: Vector) -> Vector:
    """Row-wise ``a x b`` of (m, 3) arrays (either may be one (3,) vector): numpy.cross's axis handling
    costs more than the products on the few hundred rows of a motion."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def cross3(a: Vector, b: Vector) -> Vector:
    # numpy.cross costs ~10 us on 3-vectors (axis handling); this is the hot path of every cycle.
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def quat_to_matrix(q: Vector) -> Vector:
    """Rotation matrix of the unit quaternion ``q = (w, x, y, z)``."""
    w, x, y, z = q.tolist() if isinstance(q, np.ndarray) else q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(R: ArrayLike) -> Vector:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix (Shepperd's method, robust near 180 deg)."""
    # Python floats, as in quat_multiply; sqrt is correctly rounded in math and numpy alike.
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = np.asarray(R, dtype=float).reshape(3, 3).tolist()
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s]
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = [(m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s]
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = [(m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = [(m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s]
    return quat_normalize(q)


def quat_from_axis_angle(axis: ArrayLike, angle_rad: float) -> Vector:
    """Unit quaternion for a rotation of ``angle_rad`` about ``axis`` (any non-zero length)."""
    a = _vec3(axis, "axis")
    a = a / np.linalg.norm(a)
    half = 0.5 * angle_rad
    return quat_normalize(np.concatenate([[np.cos(half)], np.sin(half) * a]))


def quat_angle_between(a: Vector, b: Vector) -> float:
    """Smallest rotation angle (rad, in [0, pi]) taking orientation ``a`` to ``b``."""
    # atan2 of the relative quaternion keeps full precision for tiny angles, where arccos(dot) does not.
    rel = quat_multiply(np.array([a[0], -a[1], -a[2], -a[3]]), np.asarray(b, dtype=float))
    return 2.0 * float(np.arctan2(np.linalg.norm(rel[1:]), abs(rel[0])))


@dataclass(frozen=True, eq=False, init=False)
class Pose:
    """A rigid transform: ``position_m`` (3,) and unit quaternion ``quat_wxyz`` (4,)."""

    position_m: Vector
    quat_wxyz: Vector

    def __init__(self, position_m: ArrayLike = (0.0, 0.0, 0.0), quat_wxyz: ArrayLike = (1.0, 0.0, 0.0, 0.0)) -> None:
        object.__setattr__(self, "position_m", _vec3(position_m, "position_m"))
        object.__setattr__(self, "quat_wxyz", quat_normalize(quat_wxyz))

    def __getstate__(self) -> dict[str, Any]:
        # The pose only: caches (the rotation matrix, a repeated batch) are rebuilt on demand.
        return {"position_m": self.position_m, "quat_wxyz": self.quat_wxyz}

    def __setstate__(self, state: dict[str, Any]) -> None:
        object.__setattr__(self, "position_m", state["position_m"])
        object.__setattr__(self, "quat_wxyz", state["quat_wxyz"])

    @staticmethod
    def identity() -> Pose:
        return Pose()

    @staticmethod
    def _trusted(position_m: Vector, quat_wxyz: Vector) -> Pose:
        """Build from values already checked (a float (3,) array and a unit quaternion): no re-validation."""
        pose = object.__new__(Pose)
        object.__setattr__(pose, "position_m", position_m)
        object.__setattr__(pose, "quat_wxyz", -quat_wxyz if quat_wxyz[0] < 0.0 else quat_wxyz)
        return pose

    @staticmethod
    def from_matrix(T: ArrayLike) -> Pose:
        """Pose of a 4x4 homogeneous transform."""
        m = np.asarray(T, dtype=float).reshape(4, 4)
        return Pose(m[:3, 3].copy(), matrix_to_quat(m[:3, :3]))

    @staticmethod
    def from_rotation(position_m: ArrayLike, R: ArrayLike) -> Pose:
        # matrix_to_quat already returns a unit quaternion with w >= 0: no second normalisation.
        return Pose._trusted(_vec3(position_m, "position_m").copy(), matrix_to_quat(R))

    @property
    def rotation(self) -> Vector:
        """3x3 rotation matrix (computed once per pose)."""
        cached: Vector | None = self.__dict__.get("_rotation")
        if cached is None:
            cached = quat_to_matrix(self.quat_wxyz)
            object.__setattr__(self, "_rotation", cached)
        return cached

    def matrix(self) -> Vector:
        """4x4 homogeneous transform."""
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.position_m
        return T

    def compose(self, other: Pose) -> Pose:
        """``self * other``: with ``self = T_a_b`` and ``other = T_b_c`` this is ``T_a_c``."""
        q = quat_multiply(self.quat_wxyz, other.quat_wxyz)
        # Renormalise cheaply: products of unit quaternions drift only at round-off level.
        q = q / float(np.sqrt(q @ q))
        return Pose._trusted(self.rotation @ other.position_m + self.position_m, q)

    def __matmul__(self, other: Pose) -> Pose:
        return self.compose(other)

    def inverse(self) -> Pose:
        q = self.quat_wxyz
        q_inv = np.array([q[0], -q[1], -q[2], -q[3]])
        return Pose._trusted(-(self.rotation.T @ self.position_m), q_inv)

    def transform_point(self, p: ArrayLike) -> Vector:
        return self.rotation @ _vec3(p, "point") + self.position_m

    def distance_to(self, other: Pose) -> tuple[float, float]:
        """``(translation error in m, rotation error in rad)`` between two poses."""
        return (
            float(np.linalg.norm(self.position_m - other.position_m)),
            quat_angle_between(self.quat_wxyz, other.quat_wxyz),
        )

    def to_list(self) -> list[float]:
        """``[x, y, z, qw, qx, qy, qz]`` for logs."""
        return [*map(float, self.position_m), *map(float, self.quat_wxyz)]

    @staticmethod
    def from_list(values: ArrayLike) -> Pose:
        arr = np.asarray(values, dtype=float).reshape(7)
        return Pose(arr[:3], arr[3:])

    def __repr__(self) -> str:
        p = np.array2string(self.position_m, precision=6)
        q = np.array2string(self.quat_wxyz, precision=6)
        return f"Pose(position_m={p}, quat_wxyz={q})"


def quats_to_matrices(quats_wxyz: Vector) -> Vector:
    """Rotation matrices (m, 3, 3) of unit quaternions (m, 4) ``(w, x, y, z)``; :func:`quat_to_matrix` row by row."""
    q = np.asarray(quats_wxyz, dtype=float).reshape(-1, 4)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    R = np.empty((q.shape[0], 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - w * z)
    R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y)
    R[:, 2, 1] = 2 * (y * z + w * x)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


@dataclass(frozen=True, eq=False)
class PoseBatch:
    """Many rigid transforms at once, e.g. one per controller cycle of a motion (the vectorised hot paths).

    ``rotation`` (m, 3, 3) and ``position_m`` (m, 3); row ``k`` is the transform ``T_a_b`` of a :class:`Pose`
    (same convention). Rotation matrices rather than quaternions: composing and applying them is what the
    batch paths do, and a matrix product is one vectorised call. ``constant`` says every row is the same
    pose (a body at rest, :meth:`repeat`), so a consumer may work on one row.
    """

    rotation: Vector
    position_m: Vector
    constant: bool = False

    def __post_init__(self) -> None:
        m = self.position_m.shape[0] if self.position_m.ndim == 2 else -1
        if self.position_m.shape != (m, 3) or self.rotation.shape != (m, 3, 3):
            raise ValueError(f"PoseBatch expected rotation (m, 3, 3) and position_m (m, 3), got "
                             f"{self.rotation.shape} and {self.position_m.shape}")

    def __len__(self) -> int:
        return int(self.position_m.shape[0])

    def __getitem__(self, k: int) -> Pose:
        return Pose.from_rotation(self.position_m[k], self.rotation[k])

    @staticmethod
    def repeat(pose: Pose, m: int) -> PoseBatch:
        """``m`` copies of ``pose`` (a body that does not move): read-only views, kept on the pose for its
        last ``m`` (a body at rest is repeated over every motion of the same length)."""
        kept: tuple[int, PoseBatch] | None = pose.__dict__.get("_repeated")
        if kept is not None and kept[0] == m:
            return kept[1]
        batch = PoseBatch(np.broadcast_to(pose.rotation, (m, 3, 3)), np.broadcast_to(pose.position_m, (m, 3)), True)
        object.__setattr__(pose, "_repeated", (m, batch))
        return batch

    def premultiplied(self, pose: Pose) -> PoseBatch:
        """``pose @ self[k]`` for every ``k`` (e.g. ``T_lab_base @ T_base_tcp``)."""
        R = pose.rotation
        if not np.any(pose.quat_wxyz[1:]):  # identity rotation: the product is R itself, exactly
            return PoseBatch(self.rotation, self.position_m + pose.position_m, self.constant)
        return PoseBatch(R @ self.rotation, self.position_m @ R.T + pose.position_m, self.constant)

    def postmultiplied(self, pose: Pose) -> PoseBatch:
        """``self[k] @ pose`` for every ``k`` (e.g. ``T_lab_body @ T_body_shape``)."""
        moved = self.rotation @ pose.position_m + self.position_m
        if not np.any(pose.quat_wxyz[1:]):  # identity rotation: the product is the rotation itself, exactly
            return PoseBatch(self.rotation, moved, self.constant)
        return PoseBatch(self.rotation @ pose.rotation, moved, self.constant)

    def transform_points(self, p: ArrayLike) -> Vector:
        """``self[k]`` applied to ``p[k]`` (m, 3), or to one point (3,) for every ``k``."""
        pts = np.asarray(p, dtype=float)
        moved: Vector = np.einsum("kij,kj->ki", self.rotation, np.broadcast_to(pts, self.position_m.shape))
        return moved + self.position_m


@dataclass(frozen=True, eq=False, init=False)
class Wrench:
    """A force (N) and moment (N m), both expressed in one frame, the moment about one reference point."""

    force_n: Vector
    torque_nm: Vector

    def __init__(self, force_n: ArrayLike = (0.0, 0.0, 0.0), torque_nm: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        object.__setattr__(self, "force_n", _vec3(force_n, "force_n"))
        object.__setattr__(self, "torque_nm", _vec3(torque_nm, "torque_nm"))

    @staticmethod
    def zero() -> Wrench:
        return Wrench()

    @staticmethod
    def _trusted(force_n: Vector, torque_nm: Vector) -> Wrench:
        """Build from float (3,) arrays without re-validation (hot paths only)."""
        wrench = object.__new__(Wrench)
        object.__setattr__(wrench, "force_n", force_n)
        object.__setattr__(wrench, "torque_nm", torque_nm)
        return wrench

    def __add__(self, other: Wrench) -> Wrench:
        return Wrench(self.force_n + other.force_n, self.torque_nm + other.torque_nm)

    def scaled(self, force_scale: float, length_scale: float = 1.0) -> Wrench:
        """Scale forces by ``force_scale`` and moments by ``force_scale * length_scale``."""
        return Wrench(self.force_n * force_scale, self.torque_nm * force_scale * length_scale)

    def expressed_in(self, pose_new_old: Pose) -> Wrench:
        """The same wrench in another frame and about that frame's origin.

        ``pose_new_old`` is ``T_new_old``: it maps the wrench's current frame (whose origin is the current
        reference point) into the new frame.
        """
        R = pose_new_old.rotation
        f = R @ self.force_n
        m = R @ self.torque_nm + cross3(pose_new_old.position_m, f)
        return Wrench._trusted(f, m)

    def as_array(self) -> Vector:
        """``[fx, fy, fz, mx, my, mz]``."""
        return np.concatenate([self.force_n, self.torque_nm])

    @staticmethod
    def from_array(values: ArrayLike) -> Wrench:
        arr = np.asarray(values, dtype=float).reshape(6)
        return Wrench(arr[:3], arr[3:])

    @property
    def force_magnitude_n(self) -> float:
        return float(np.linalg.norm(self.force_n))

    def __repr__(self) -> str:
        return f"Wrench(force_n={np.array2string(self.force_n, precision=4)}, " \
               f"torque_nm={np.array2string(self.torque_nm, precision=4)})"
