"""Grasp poses in the robot base frame from objects seen by a calibrated camera (pure maths).

Chain (docs/frames.md#rigs): a point seen by camera k is, in the base frame,
``p_in_base = base_T_cam0 @ cam0_T_camk @ p_in_camk`` with ``base_T_cam0 = X``
(eye-to-hand, ``X = base_T_cam``) or ``base_T_flange @ X`` (eye-in-hand,
``X = flange_T_cam``, ``base_T_flange`` the robot pose when the object was seen).

The ``grasp`` frame is the flange pose to command at the grasp. On a 4-DOF robot
(section 4) its rotation is ``Rz(yaw) R0`` with ``R0 = I`` (flange z up) or
``Rx(pi)`` (flange z down), so its x axis is ``Rz(yaw) e_x`` either way and lies
along the object's principal axis; on a 6-DOF arm its z axis points along the
approach direction (towards the object) and its x axis along the principal axis.
A principal axis is a line: ``yaw`` and ``yaw + pi`` (``x`` and ``-x``) are the same
grasp for a symmetric gripper. Metres and radians throughout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3

#: An axis whose horizontal part is shorter than this (5 deg from vertical) gives no yaw.
MIN_HORIZONTAL_AXIS = float(np.sin(np.deg2rad(5.0)))
#: Angles are compared with this slack, rad, so a yaw computed at a range bound stays inside.
_ANGLE_TOL = 1e-9


def wrap_angle(angle_rad: float) -> float:
    """The same angle in ``(-pi, pi]``, radians."""
    wrapped = float(np.arctan2(np.sin(angle_rad), np.cos(angle_rad)))
    return np.pi if wrapped == -np.pi else wrapped


def yaw_of_axis(axis_in_base: np.ndarray) -> float | None:
    """Yaw of an axis projected on the horizontal plane of the base frame.

    Parameters
    ----------
    axis_in_base : ndarray, shape (3,)
        Principal axis direction in the base frame (any length).

    Returns
    -------
    float or None
        ``atan2(a_y, a_x)`` in ``(-pi, pi]``, radians; None when the axis is
        within 5 deg of vertical (its projection gives no yaw).
    """
    a = np.asarray(axis_in_base, dtype=float)
    if np.hypot(a[0], a[1]) < MIN_HORIZONTAL_AXIS * np.linalg.norm(a):
        return None
    return wrap_angle(np.arctan2(a[1], a[0]))


def yaw_of_pose(base_T_flange: np.ndarray) -> float:
    """Yaw of a flange pose: the angle of its x axis in the base xy plane, radians.

    For ``R = Rz(phi) R0`` with ``R0`` = I or ``Rx(pi)`` the first column is
    ``Rz(phi) e_x``, so this returns ``phi`` whichever way the flange z points.
    """
    R = np.asarray(base_T_flange, dtype=float)[:3, :3]
    return float(np.arctan2(R[1, 0], R[0, 0]))


def select_yaw(
    axis_yaw_rad: float, yaw_range_rad: tuple[float, float] | None, prefer_rad: float | None = None
) -> tuple[float, bool]:
    """Pick ``axis_yaw + k pi`` inside the robot's yaw range (the axis is a line).

    Parameters
    ----------
    axis_yaw_rad : float
        Yaw of the principal axis, radians.
    yaw_range_rad : (float, float) or None
        Reachable yaw ``[lo, hi]`` of the flange, radians; None for ``[-pi, pi]``.
    prefer_rad : float, optional
        The current yaw: of several candidates in range, the nearest is taken
        (least rotation); without it, the one nearest the range's centre.

    Returns
    -------
    yaw_rad : float
        The chosen yaw, radians; when none is in range, the candidate nearest
        to the range (never moved into it).
    in_range : bool
        Whether ``yaw_rad`` lies in the range.
    """
    lo, hi = yaw_range_rad if yaw_range_rad is not None else (-np.pi, np.pi)
    k = np.arange(np.floor((lo - axis_yaw_rad) / np.pi) - 1, np.ceil((hi - axis_yaw_rad) / np.pi) + 2)
    candidates = axis_yaw_rad + k * np.pi
    inside = candidates[(candidates >= lo - _ANGLE_TOL) & (candidates <= hi + _ANGLE_TOL)]
    if inside.size:
        target = prefer_rad if prefer_rad is not None else 0.5 * (lo + hi)
        return float(inside[np.argmin(np.abs(inside - target))]), True
    outside = np.maximum(lo - candidates, candidates - hi)
    return float(candidates[np.argmin(outside)]), False


def grasp_pose_4dof(position_in_base: np.ndarray, yaw_rad: float, flange_z: str) -> np.ndarray:
    """``base_T_grasp`` of a 4-DOF robot: ``Rz(yaw) R0`` at the object (docs/four-dof.md).

    Parameters
    ----------
    position_in_base : ndarray, shape (3,)
        Object position in the base frame, metres.
    yaw_rad : float
        Flange yaw, radians.
    flange_z : {"up", "down"}
        Which way the controller's flange z axis points.

    Returns
    -------
    ndarray, shape (4, 4)
        ``base_T_grasp``, metres.
    """
    R0 = np.eye(3) if flange_z == "up" else se3.Rx(np.pi)
    return se3.make_T(se3.Rz(yaw_rad) @ R0, position_in_base)


def grasp_pose_6dof(
    position_in_base: np.ndarray,
    approach_in_base: np.ndarray,
    axis_in_base: np.ndarray | None,
    reference_x_in_base: np.ndarray | None = None,
) -> tuple[np.ndarray, bool]:
    """``base_T_grasp`` of a 6-DOF arm: z along the approach, x along the principal axis.

    Parameters
    ----------
    position_in_base : ndarray, shape (3,)
        Object position in the base frame, metres.
    approach_in_base : ndarray, shape (3,)
        Direction the gripper moves in to reach the object, base frame (any length).
    axis_in_base : ndarray, shape (3,) or None
        Principal axis, base frame; None when the object has none (round fruit).
    reference_x_in_base : ndarray, shape (3,), optional
        The current gripper x axis: picks the sign of the axis (least rotation)
        and stands in for a missing or degenerate axis; base x if omitted.

    Returns
    -------
    base_T_grasp : ndarray, shape (4, 4)
        Metres.
    axis_used : bool
        False when the axis was missing or within 5 deg of the approach
        direction, so x came from the reference instead.
    """
    z = np.asarray(approach_in_base, dtype=float)
    z = z / np.linalg.norm(z)
    ref = np.array([1.0, 0.0, 0.0]) if reference_x_in_base is None else np.asarray(reference_x_in_base, float)

    def perpendicular(v: np.ndarray) -> np.ndarray:
        result: np.ndarray = v - z * (z @ v)
        return result

    x, axis_used = np.zeros(3), False  # x from the axis, else (below) from the reference
    if axis_in_base is not None:
        a = np.asarray(axis_in_base, dtype=float)
        x = perpendicular(a)
        axis_used = np.linalg.norm(x) >= MIN_HORIZONTAL_AXIS * np.linalg.norm(a)
        if axis_used and x @ ref < 0:
            x = -x
    if not axis_used:
        x = perpendicular(ref)
        if np.linalg.norm(x) < MIN_HORIZONTAL_AXIS:  # reference along the approach: any x will do
            x = perpendicular(np.eye(3)[np.argmin(np.abs(z))])
    x = x / np.linalg.norm(x)
    return se3.make_T(np.stack([x, np.cross(z, x), z], axis=1), position_in_base), bool(axis_used)


def approach_pose(base_T_grasp: np.ndarray, offset_m: float, approach_in_base: np.ndarray) -> np.ndarray:
    """``base_T_approach``: the grasp pose backed off ``offset_m`` against the approach direction.

    Parameters
    ----------
    base_T_grasp : ndarray, shape (4, 4)
        Grasp pose, metres.
    offset_m : float
        Distance of the approach pose from the grasp pose, metres.
    approach_in_base : ndarray, shape (3,)
        Direction of the final move, base frame; ``(0, 0, -1)`` puts the
        approach pose ``offset_m`` above the grasp along base z.

    Returns
    -------
    ndarray, shape (4, 4)
        Same rotation as the grasp, metres.
    """
    d = np.asarray(approach_in_base, dtype=float)
    T = np.array(base_T_grasp, dtype=float)
    T[:3, 3] -= offset_m * d / np.linalg.norm(d)
    return T


def position_jacobian(base_T_left: np.ndarray, X: np.ndarray, point_in_cam0: np.ndarray) -> np.ndarray:
    """Derivative of ``p_in_base = base_T_left @ X @ p_in_cam0`` by a left perturbation of X.

    The perturbation is the calibration's own (refine.py): ``R_X = exp(dr) R_X_hat``,
    ``t_X = t_X_hat + dt``, so ``dp = R_left (dt - [R_X p_in_cam0]_x dr)``.

    Parameters
    ----------
    base_T_left : ndarray, shape (4, 4)
        Identity (eye-to-hand) or ``base_T_flange`` at the observation (eye-in-hand).
    X : ndarray, shape (4, 4)
        ``base_T_cam`` or ``flange_T_cam``, metres.
    point_in_cam0 : ndarray, shape (3,)
        Object position in the reference camera, metres.

    Returns
    -------
    ndarray, shape (3, 6)
        ``d p_in_base / d [dr (rad), dt (m)]``, metres per radian and unitless.
    """
    R_left = np.asarray(base_T_left, dtype=float)[:3, :3]
    v = np.asarray(X, dtype=float)[:3, :3] @ np.asarray(point_in_cam0, dtype=float)
    result: np.ndarray = R_left @ np.hstack([-se3.skew(v), np.eye(3)])
    return result


def position_sigma(jacobian: np.ndarray, covariance_X: np.ndarray, object_sigma_m: float = 0.0) -> np.ndarray:
    """First-order 1-sigma of a base-frame position, per base axis.

    ``C = J C_X J^T + s_o^2 I``: the calibration's covariance of X pushed through
    :func:`position_jacobian`, plus an isotropic observation sigma (a rotation
    keeps ``s_o^2 I`` as it is, whichever camera frame it was stated in).

    Parameters
    ----------
    jacobian : ndarray, shape (3, 6)
        From :func:`position_jacobian`.
    covariance_X : ndarray, shape (6, 6)
        Of X's left perturbation ``[dr (rad), dt (m)]``. Per-axis sigmas alone
        (a diagonal) overstate the result: rotation and translation errors of
        a calibrated camera pose are strongly correlated.
    object_sigma_m : float
        1-sigma of the observed position per camera axis, metres.

    Returns
    -------
    ndarray, shape (3,)
        1-sigma of x, y, z in the base frame, metres.
    """
    cov = jacobian @ covariance_X @ jacobian.T + object_sigma_m**2 * np.eye(3)
    return np.sqrt(np.diag(cov))


@dataclass(frozen=True, kw_only=True, eq=False)
class Cylinder:
    """Vertical workspace cylinder in the base frame."""

    centre_xy_m: np.ndarray  # (2,) axis of the cylinder in base x, y, m
    z_min_m: float  # lowest reachable z in base, m
    z_max_m: float  # highest reachable z in base, m
    radius_m: float  # m

    def violation(self, position_in_base: np.ndarray) -> str | None:
        """Why a base-frame position (metres) lies outside, or None if it lies inside."""
        p = np.asarray(position_in_base, dtype=float)
        r = float(np.hypot(*(p[:2] - self.centre_xy_m)))
        if r > self.radius_m:
            return f"outside workspace cylinder: r = {r:.3f} m > {self.radius_m:.3g} m"
        if p[2] < self.z_min_m:
            return f"outside workspace cylinder: z = {p[2]:.3f} m < z_min {self.z_min_m:.3f} m"
        if p[2] > self.z_max_m:
            return f"outside workspace cylinder: z = {p[2]:.3f} m > z_max {self.z_max_m:.3f} m"
        return None


@dataclass(frozen=True, kw_only=True, eq=False)
class Box:
    """Axis-aligned workspace box in the base frame."""

    min_m: np.ndarray  # (3,) lower corner in base, m
    max_m: np.ndarray  # (3,) upper corner in base, m

    def violation(self, position_in_base: np.ndarray) -> str | None:
        """Why a base-frame position (metres) lies outside, or None if it lies inside."""
        p = np.asarray(position_in_base, dtype=float)
        for k, name in enumerate("xyz"):
            if p[k] < self.min_m[k]:
                return f"outside workspace box: {name} = {p[k]:.3f} m < {name}_min {self.min_m[k]:.3f} m"
            if p[k] > self.max_m[k]:
                return f"outside workspace box: {name} = {p[k]:.3f} m > {name}_max {self.max_m[k]:.3f} m"
        return None
