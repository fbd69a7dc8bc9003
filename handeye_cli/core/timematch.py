"""The robot pose at each image's stamp (pure maths; used by `handeye detect`).

Robot controllers stream poses at tens to hundreds of hertz; cameras stamp
their images on their own clock. Each image gets the flange pose
interpolated at its stamp (SLERP for the rotation) between the two robot
samples around it, provided a sample lies within ``max_dt``; the robot's
speed there says whether the image was taken while moving.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3


@dataclass(frozen=True, kw_only=True, eq=False)
class Matched:
    """Robot poses at image stamps.

    Attributes
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Interpolated flange pose at each image stamp, metres; identity where ``ok`` is False.
    ok : ndarray, shape (N,), bool
        A robot sample lies within ``max_dt`` of the stamp and the stamp is inside the stream.
    dt_ns : ndarray, shape (N,), int64
        Distance to the nearest robot sample, ns (large where none).
    speed_m_s : ndarray, shape (N,)
        Flange speed at the stamp from the two samples around it, m/s.
    angular_speed_rad_s : ndarray, shape (N,)
        Flange angular speed at the stamp, rad/s.
    """

    base_T_flange: np.ndarray
    ok: np.ndarray
    dt_ns: np.ndarray
    speed_m_s: np.ndarray
    angular_speed_rad_s: np.ndarray

    def moving(self, max_speed_m_s: float, max_angular_speed_rad_s: float) -> np.ndarray:
        """Images taken while the robot moved faster than either threshold."""
        return (self.speed_m_s > max_speed_m_s) | (self.angular_speed_rad_s > max_angular_speed_rad_s)


def match_poses(
    image_stamps_ns: np.ndarray,
    robot_stamps_ns: np.ndarray,
    base_T_flange: np.ndarray,
    *,
    max_dt_ns: int,
    offset_ns: int = 0,
) -> Matched:
    """Interpolate the robot pose at every image stamp (shifted by ``offset_ns``).

    Parameters
    ----------
    image_stamps_ns : ndarray, shape (N,)
        Image stamps, ns, camera clock.
    robot_stamps_ns : ndarray, shape (M,)
        Robot sample stamps, ns, increasing.
    base_T_flange : ndarray, shape (M, 4, 4)
        Flange in base per robot sample, metres.
    max_dt_ns : int
        The nearest robot sample must be at most this far from the stamp.
    offset_ns : int
        Camera clock minus robot clock: the robot pose is looked up at
        ``stamp - offset_ns``.
    """
    t_img = np.asarray(image_stamps_ns, dtype=np.int64) - int(offset_ns)
    t_rob = np.asarray(robot_stamps_ns, dtype=np.int64)
    if len(t_rob) < 2:
        n = len(t_img)
        return Matched(
            base_T_flange=np.tile(np.eye(4), (n, 1, 1)),
            ok=np.zeros(n, bool),
            dt_ns=np.full(n, np.iinfo(np.int64).max),
            speed_m_s=np.zeros(n),
            angular_speed_rad_s=np.zeros(n),
        )
    j = np.clip(np.searchsorted(t_rob, t_img), 1, len(t_rob) - 1)
    t0, t1 = t_rob[j - 1], t_rob[j]
    span = np.maximum(t1 - t0, 1)
    s = np.clip((t_img - t0) / span, 0.0, 1.0)
    P0, P1 = base_T_flange[j - 1], base_T_flange[j]
    poses = se3.interpolate_T(P0, P1, s)
    dt = np.minimum(np.abs(t_img - t0), np.abs(t_img - t1))
    inside = (t_img >= t_rob[0]) & (t_img <= t_rob[-1])
    ok = inside & (dt <= max_dt_ns)
    seconds = span / 1e9
    speed = np.linalg.norm(P1[:, :3, 3] - P0[:, :3, 3], axis=1) / seconds
    angular = se3.rotation_distance(P0[:, :3, :3], P1[:, :3, :3]) / seconds
    poses[~ok] = np.eye(4)
    return Matched(base_T_flange=poses, ok=ok, dt_ns=dt, speed_m_s=speed, angular_speed_rad_s=angular)


def estimate_time_offset(
    image_stamps_ns: np.ndarray,
    cam_T_target: np.ndarray,
    robot_stamps_ns: np.ndarray,
    base_T_flange: np.ndarray,
    *,
    search_ns: int,
    step_ns: int,
) -> tuple[int, np.ndarray, np.ndarray]:
    """Constant camera-minus-robot clock offset, from the screw invariant of rotation angles.

    For every pair of consecutive images, the robot's relative rotation angle
    must equal the camera's (docs/invariants-and-conventions.md#screw-invariants), whatever X is. The
    offset that minimises the summed squared angle difference, on a grid of
    ``step_ns`` over ``[-search_ns, search_ns]`` refined by a parabola
    through the best three, is returned with the grid and its cost.
    Only images taken while the robot turns carry information.

    Returns
    -------
    offset_ns : int
    grid_ns : ndarray, shape (K,)
    cost_rad2 : ndarray, shape (K,)
    """
    stamps = np.asarray(image_stamps_ns, dtype=np.int64)
    R_cam = np.asarray(cam_T_target)[:, :3, :3]
    cam_angle = se3.rotation_distance(R_cam[:-1], R_cam[1:])
    grid = np.arange(-search_ns, search_ns + 1, step_ns, dtype=np.int64)
    cost = np.empty(len(grid))
    for k, off in enumerate(grid):
        m = match_poses(
            stamps, robot_stamps_ns, base_T_flange, max_dt_ns=np.iinfo(np.int64).max, offset_ns=int(off)
        )
        R = m.base_T_flange[:, :3, :3]
        diff = se3.rotation_distance(R[:-1], R[1:]) - cam_angle
        both = m.ok[:-1] & m.ok[1:]
        cost[k] = np.sum(diff[both] ** 2) if np.any(both) else np.inf
    best = int(np.argmin(cost))
    offset = float(grid[best])
    if 0 < best < len(grid) - 1:
        c0, c1, c2 = cost[best - 1 : best + 2]
        denom = c0 - 2 * c1 + c2
        if denom > 0:
            offset += 0.5 * (c0 - c2) / denom * step_ns
    return int(round(offset)), grid, cost
