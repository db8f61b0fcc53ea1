"""Robot kinematics on Pinocchio: forward kinematics, Jacobian and joint-limited inverse kinematics.

Frames
------
* ``base``: the robot's base frame (URDF ``base_link``, on the mounting surface, z up, x forward). Every
  pose and Jacobian in this module is expressed in it; placing the base in the lab is the setup layer's job.
* ``flange``: the mounting flange, z out of the flange face, x along the base's +z when all joints are at
  zero (the same convention for both robots).
* ``TCP``: ``flange @ tool``, where ``tool`` is the offset ``T_flange_tcp`` given to :meth:`RobotModel.load`
  (the F/T sensor, a probe, a drogue adapter...).

Joint angles are the controller's own axis angles in radians (KUKA A1..A6, ABB axes 1..6), so the
published joint limits apply to them directly.

A ``RobotModel`` owns one Pinocchio ``Data`` buffer that every call reuses for speed, so one instance must
not be shared between threads.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

from rpsdt_cosim.errors import KinematicsError
from rpsdt_cosim.kernels.kinematics import chain_arrays
from rpsdt_cosim.spatial import Pose, PoseBatch
from rpsdt_cosim.transfer.robot import kinematics_batch

Vector = NDArray[np.float64]

# The IK runs ~250 times per pseudostep; the raw LAPACK calls are 3-4x cheaper than numpy.linalg's.
_dgesv: Any = lapack.dgesv
_dgesdd: Any = lapack.dgesdd

#: Robots with a URDF in ``transfer/robot/urdf``.
ROBOT_NAMES: tuple[str, ...] = ("kuka_kr5_sixx_r650", "abb_irb120")

# Home configurations (deg): upper arm up, forearm forward, flange pointing down (-z of base). The wrist is
# bent by 90 deg so that axes 4 and 6 are not aligned (the zero-angle wrist is singular).
_HOME_DEG: dict[str, tuple[float, ...]] = {
    "kuka_kr5_sixx_r650": (0.0, -90.0, 90.0, 0.0, 90.0, 0.0),
    "abb_irb120": (0.0, 0.0, 0.0, 0.0, 90.0, 0.0),
}

_URDF_DIR = Path(__file__).resolve().parent / "urdf"
_FLANGE_FRAME = "flange"
_TCP_FRAME = "tcp"


@dataclass(frozen=True)
class IkOptions:
    """Settings of the inverse-kinematics solver.

    Attributes
    ----------
    tol_position_m, tol_rotation_rad
        Convergence tolerances on the TCP position (m) and orientation (rad).
    max_iterations
        Newton iterations before the pose is declared unreachable from the seed.
    max_step_rad
        Largest change of any joint in one iteration (rad); keeps cold starts on the seed's branch.
    damping
        Levenberg-Marquardt factor ``mu``: the damping is ``mu * |e|^2`` so it vanishes at the solution
        and the warm-started convergence stays quadratic.
    min_singular_value
        Smallest singular value of the dimensionless Jacobian (linear rows divided by ``reach_m``) accepted
        at a solution. 0.02 is about 3.5 deg from the wrist singularity of both robots.
    """

    tol_position_m: float = 1e-9
    tol_rotation_rad: float = 1e-9
    max_iterations: int = 100
    max_step_rad: float = 0.5
    damping: float = 1e-2
    min_singular_value: float = 0.02


@dataclass(frozen=True)
class IkSolution:
    """Outcome of :meth:`RobotModel.solve_ik`.

    Attributes
    ----------
    q
        Joint angles (rad) of the last iterate, inside the joint limits.
    position_error_m, rotation_error_rad
        Residual between ``fk(q)`` and the target.
    iterations
        Newton iterations used.
    problem
        ``None`` if ``q`` reaches the target within tolerance, inside the limits and away from singularities;
        otherwise why not, in words that name the robot, the target and the joint or residual.
    """

    q: Vector
    position_error_m: float
    rotation_error_rad: float
    iterations: int
    problem: str | None

    @property
    def ok(self) -> bool:
        """``True`` if the solution can be commanded."""
        return self.problem is None


def _deg(values: ArrayLike) -> str:
    return np.array2string(np.degrees(np.asarray(values, dtype=float)), precision=2, suppress_small=True)


def _urdf_path(name: str) -> Path:
    if name not in ROBOT_NAMES:
        raise KinematicsError(f"unknown robot {name!r}; known robots are {', '.join(ROBOT_NAMES)}")
    # A path beside this module: Pinocchio's parser needs a real file, and the URDFs ship as package data.
    return _URDF_DIR / f"{name}.urdf"


def urdf_path(name: str) -> Path:
    """The shipped URDF of robot ``name`` (kinematics and primitive visuals)."""
    return _urdf_path(name)


class RobotModel:
    """Kinematic model of one 6-axis robot with a tool, in its base frame.

    Build it with :meth:`load`. Attributes are read-only by convention: ``name``, ``n_joints``,
    ``joint_names``, ``q_min``, ``q_max`` (rad), ``v_max`` (rad/s), ``q_home`` (rad), ``tool``
    (``T_flange_tcp``), ``reach_m`` (an upper bound of the TCP's distance from the shoulder, m: the point on
    axis 1 level with joint 2) and ``ik_options``.
    """

    _jacobian_frame: ClassVar[Any] = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def __init__(self, name: str, model: Any, tool: Pose, ik_options: IkOptions) -> None:
        self.name = name
        self.tool = tool
        self.ik_options = ik_options
        self._model = model
        flange_id = model.getFrameId(_FLANGE_FRAME)
        flange = model.frames[flange_id]
        placement = flange.placement * pin.SE3(tool.rotation, tool.position_m)
        self._tcp_id = int(
            model.addFrame(pin.Frame(_TCP_FRAME, flange.parentJoint, flange_id, placement, pin.FrameType.OP_FRAME))
        )
        self._data = model.createData()  # after addFrame, so that data.oMf has the TCP slot
        self.n_joints = int(model.nq)
        self.joint_names: tuple[str, ...] = tuple(str(n) for n in model.names[1:])
        # The URDF link each joint moves (the BODY frame it carries at its own origin), for link_poses.
        bodies = {int(f.parentJoint): str(f.name) for f in model.frames
                  if f.type == pin.FrameType.BODY and f.placement.isIdentity()}
        self._link_names = tuple(bodies.get(j, str(model.names[j])) for j in range(1, model.njoints))
        self.q_min: Vector = np.array(model.lowerPositionLimit, dtype=float)
        self.q_max: Vector = np.array(model.upperPositionLimit, dtype=float)
        self.v_max: Vector = np.array(model.velocityLimit, dtype=float)
        self.q_home: Vector = np.radians(_HOME_DEG[name])
        self._shoulder_centre, self.reach_m = self._reach_bound()
        # Dimensionless Jacobian for the singularity test: linear rows per unit of reach.
        self._row_scale = np.array([1.0 / self.reach_m] * 3 + [1.0] * 3)[:, None]
        self._eye = np.eye(self.n_joints)
        self._chain = kinematics_batch.serial_chain(self)
        self._fits: dict[tuple[Any, ...], Vector] = {}
        self._axis_signs = np.array([link[1] for link in self._chain[:-1]]) if self._chain else np.ones(0)
        self._chain_arrays = chain_arrays(self._chain) if self._chain else None

    # -- construction -------------------------------------------------------------------------------------

    @staticmethod
    def load(name: str, tool: Pose | None = None, ik_options: IkOptions | None = None) -> RobotModel:
        """Load a robot from its URDF in this package.

        Parameters
        ----------
        name
            One of :data:`ROBOT_NAMES`.
        tool
            ``T_flange_tcp``: the TCP in the flange frame (m); identity if ``None``.
        ik_options
            Solver settings; defaults of :class:`IkOptions` if ``None``.
        """
        model = pin.buildModelFromUrdf(str(_urdf_path(name)))
        return RobotModel(name, model, tool or Pose.identity(), ik_options or IkOptions())

    def _reach_bound(self) -> tuple[Vector, float]:
        """Centre of the circle joint 2 travels on about axis 1, and an upper bound of its TCP distance.

        The bound is the circle's radius plus the lengths of the links from joint 2 to the TCP (triangle
        inequality), so a target farther than that from the centre is unreachable in any configuration.
        """
        model, data = self._model, self._data
        q0 = np.zeros(self.n_joints)
        pin.forwardKinematics(model, data, q0)
        pin.updateFramePlacement(model, data, self._tcp_id)
        J = pin.computeJointJacobians(model, data, q0)
        axis1 = np.asarray(J[3:6, 0], dtype=float)
        o1 = np.asarray(data.oMi[1].translation, dtype=float)
        p2 = np.asarray(data.oMi[2].translation, dtype=float)
        centre = o1 + axis1 * float(np.dot(p2 - o1, axis1))
        points = [np.asarray(data.oMi[j].translation, dtype=float) for j in range(2, model.njoints)]
        points.append(np.asarray(data.oMf[self._tcp_id].translation, dtype=float))
        arm = sum(float(np.linalg.norm(b - a)) for a, b in itertools.pairwise(points))
        return centre, float(np.linalg.norm(p2 - centre)) + arm

    # -- forward quantities -------------------------------------------------------------------------------

    def _check_q(self, q: ArrayLike, what: str) -> Vector:
        arr = np.asarray(q, dtype=float).reshape(-1)
        # A sum is finite only if every angle is (a NaN or an infinity carries through), at a fraction of
        # np.all(np.isfinite(...))'s cost; this runs several times a motion.
        if arr.shape != (self.n_joints,) or not math.isfinite(arr.sum()):
            raise ValueError(f"{self.name}: {what} must be {self.n_joints} finite joint angles, got {arr}")
        return arr

    def fk(self, q: ArrayLike) -> Pose:
        """TCP pose ``T_base_tcp`` at joint angles ``q`` (rad)."""
        qv = self._check_q(q, "q")
        pin.forwardKinematics(self._model, self._data, qv)
        placement = pin.updateFramePlacement(self._model, self._data, self._tcp_id)
        return Pose.from_rotation(placement.translation, placement.rotation)

    def fk_batch(self, q: ArrayLike) -> PoseBatch:
        """TCP poses ``T_base_tcp`` at many joint configurations ``q`` (m, n) (rad) at once.

        Pinocchio's chain (joint placement, then the joint's rotation), formed column by column of the
        rotation over all rows: a 250-cycle motion costs ~0.1 ms here against ~13 us per :meth:`fk` call.
        Agrees with :meth:`fk` to rounding (~2e-16). See :func:`.kinematics_batch.fk_batch`.
        """
        return kinematics_batch.fk_batch(self, q)

    def ik_batch(self, targets: PoseBatch, q_seed: ArrayLike, profile: ArrayLike | None = None) -> Vector | None:
        """Joint angles (m, n) (rad) for many nearby TCP targets, or None where this shortcut cannot vouch.

        A chord Newton iteration from ``q_seed`` for all rows at once, accepted only once every row is
        within the :class:`IkOptions` tolerances, inside the joint limits and provably clear of
        singularities; otherwise None: solve row by row with :meth:`ik`, whose errors say what is wrong.
        ``profile`` (m, k) are the path parameters the targets' offsets are linear in, if known. See
        :func:`.kinematics_batch.ik_batch` for the details.
        """
        return kinematics_batch.ik_batch(self, targets, q_seed, profile)

    def link_poses(self, q: ArrayLike) -> dict[str, Pose]:
        """Every link's frame ``T_base_link`` at joint angles ``q`` (rad), by URDF link name (for viewers:
        the link frame is the child joint's frame, so a URDF's visuals of that link sit in it)."""
        qv = self._check_q(q, "q")
        pin.forwardKinematics(self._model, self._data, qv)
        out = {}
        for j in range(1, self._model.njoints):
            m = self._data.oMi[j]
            out[self._link_names[j - 1]] = Pose.from_rotation(np.array(m.translation), np.array(m.rotation))
        return out

    def flange_pose(self, q: ArrayLike) -> Pose:
        """Flange pose ``T_base_flange`` at joint angles ``q`` (rad)."""
        return self.fk(q) @ self.tool.inverse()

    def jacobian(self, q: ArrayLike) -> Vector:
        """Geometric Jacobian (6, n) of the TCP: rows ``[v (m/s); omega (rad/s)]`` in base-frame axes.

        ``v`` is the velocity of the TCP point itself (not of the base origin).
        """
        qv = self._check_q(q, "q")
        J = pin.computeFrameJacobian(self._model, self._data, qv, self._tcp_id, self._jacobian_frame)
        return np.array(J, dtype=float)

    def manipulability(self, q: ArrayLike) -> float:
        """Yoshikawa manipulability ``sqrt(det(J J^T))`` of the TCP Jacobian (zero at a singularity)."""
        J = self.jacobian(q)
        return float(np.sqrt(max(0.0, float(np.linalg.det(J @ J.T)))))

    def min_singular_value(self, q: ArrayLike) -> float:
        """Smallest singular value of the dimensionless TCP Jacobian (linear rows divided by ``reach_m``)."""
        return self._sigma_min(self.jacobian(q))

    def _sigma_min(self, J: Vector) -> float:
        # LAPACK directly: numpy's wrapper costs more than the 6x6 decomposition itself.
        _, sigma, _, info = _dgesdd(self._row_scale * J, compute_uv=0)
        return float(sigma[-1]) if info == 0 else float(np.linalg.svd(self._row_scale * J, compute_uv=False)[-1])

    def within_limits(self, q: ArrayLike) -> bool:
        """``True`` if every joint of ``q`` (rad) is inside its limits."""
        qv = self._check_q(q, "q")
        return bool(np.all(qv >= self.q_min) and np.all(qv <= self.q_max))

    # -- inverse kinematics -------------------------------------------------------------------------------

    def ik(self, target: Pose, q_seed: ArrayLike) -> Vector:
        """Joint angles (rad) that put the TCP at ``target`` (``T_base_tcp``), found near ``q_seed``.

        Newton iterations on SE(3) with vanishing Levenberg-Marquardt damping, projected onto the joint
        limits; from a warm start (the previous control cycle) it converges in one or two iterations.

        Raises
        ------
        KinematicsError
            If the target is beyond reach, cannot be reached near the seed without leaving the joint limits,
            does not converge, or lies at (or close to) a singular configuration.
        """
        solution = self.solve_ik(target, q_seed)
        if solution.problem is not None:
            raise KinematicsError(solution.problem)
        return solution.q

    def is_reachable(self, target: Pose, q_seed: ArrayLike) -> bool:
        """``True`` if :meth:`ik` would succeed for ``target`` from ``q_seed``."""
        return self.solve_ik(target, q_seed).ok

    def solve_ik(self, target: Pose, q_seed: ArrayLike) -> IkSolution:
        """Inverse kinematics that reports instead of raising; see :meth:`ik`.

        The seed is clipped into the joint limits first. ``IkSolution.problem`` says what is wrong, if
        anything.
        """
        seed = np.clip(self._check_q(q_seed, "q_seed"), self.q_min, self.q_max)
        distance = self._distance_from_shoulder(target)
        if distance > self.reach_m:
            err_p, err_r = target.distance_to(self.fk(seed))
            return IkSolution(
                seed,
                err_p,
                err_r,
                0,
                f"{self.name}: target {target!r} is {distance:.3f} m from the shoulder, beyond the reach of at "
                f"most {self.reach_m:.3f} m (flange and tool included); move the target or the robot base",
            )
        q, J, err_p, err_r, iterations = self._newton(target, seed)
        opts = self.ik_options
        if err_p > opts.tol_position_m or err_r > opts.tol_rotation_rad:
            why = self._why_not(q, f"residual {err_p:.3e} m / {math.degrees(err_r):.3e} deg after {iterations}")
            problem = f"{self.name}: target {target!r} not reached {why}"
            return IkSolution(q, err_p, err_r, iterations, problem)
        sigma = self._sigma_min(J)
        if sigma < opts.min_singular_value:
            problem = (
                f"{self.name}: target {target!r} is at or near a singular configuration: smallest scaled "
                f"singular value {sigma:.2e} < {opts.min_singular_value:.2e} at q = {_deg(q)} deg; move the "
                "target or change the tool orientation (e.g. keep the wrist bent)"
            )
            return IkSolution(q, err_p, err_r, iterations, problem)
        return IkSolution(q, err_p, err_r, iterations, None)

    def _distance_from_shoulder(self, target: Pose) -> float:
        rel: Vector = np.asarray(target.position_m, dtype=float) - self._shoulder_centre
        return float(np.linalg.norm(rel))

    def _why_not(self, q: Vector, residual: str) -> str:
        span = self.q_max - self.q_min
        pinned = [
            f"{name} at its {'lower' if qi - lo < hi - qi else 'upper'} limit "
            f"{np.degrees(lo if qi - lo < hi - qi else hi):+.1f} deg"
            for name, qi, lo, hi, s in zip(self.joint_names, q, self.q_min, self.q_max, span, strict=True)
            if min(qi - lo, hi - qi) < 1e-9 * max(1.0, s)
        ]
        if pinned:
            return (
                f"within the joint limits near the seed: {', '.join(pinned)} ({residual} iterations); the pose "
                "needs that joint beyond its limit on this branch, so move the target or start from another "
                "configuration"
            )
        return f"near the seed ({residual} iterations, q = {_deg(q)} deg); move the target or give a closer seed"

    def _newton(self, target: Pose, q: Vector) -> tuple[Vector, Vector, float, float, int]:
        """Projected damped Newton iterations from ``q`` (inside the limits).

        Returns ``(q, J, position error, rotation error, iterations)`` with ``J`` the TCP Jacobian at ``q``.
        """
        opts = self.ik_options
        model, data, frame_id, ref = self._model, self._data, self._tcp_id, self._jacobian_frame
        tol_p, tol_r, mu, max_step = opts.tol_position_m, opts.tol_rotation_rad, opts.damping, opts.max_step_rad
        p_target = target.position_m
        R_target = target.rotation
        q_min, q_max, eye = self.q_min, self.q_max, self._eye
        iterations = 0
        while True:
            J = pin.computeFrameJacobian(model, data, q, frame_id, ref)  # also updates data.oMf[frame_id]
            placement = data.oMf[frame_id]
            err_lin = p_target - placement.translation
            # World-frame rotation vector from the current to the target orientation; its rate along the
            # joint motion is omega + O(|err|) * omega, so the Newton step stays quadratically convergent.
            err_ang = pin.log3(R_target @ placement.rotation.T)
            err_p = math.sqrt(err_lin.dot(err_lin))
            err_r = math.sqrt(err_ang.dot(err_ang))
            if (err_p <= tol_p and err_r <= tol_r) or iterations >= opts.max_iterations:
                return q, J, err_p, err_r, iterations
            err = np.concatenate((err_lin, err_ang))
            JT = J.T
            # Levenberg-Marquardt damping proportional to |err|^2: robust far from the solution (cold
            # starts, near-singular passes), negligible close to it.
            _, _, dq, info = _dgesv(JT @ J + (mu * (err_p * err_p + err_r * err_r)) * eye, JT @ err)
            if info != 0:  # needs an exactly singular J and an underflowing damping; stop, don't step on garbage
                return q, J, err_p, err_r, iterations
            largest = float(np.abs(dq).max())
            if largest > max_step:
                dq *= max_step / largest
            q = np.minimum(np.maximum(q + dq, q_min), q_max)
            iterations += 1

    def __repr__(self) -> str:
        return f"RobotModel({self.name!r}, tool={self.tool!r})"
