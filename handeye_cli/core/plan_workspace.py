"""Where a plan's poses come from (docs/solvers.md#planning, steps 1 and 2): views, lattice, candidates.

The view test every camera of the rig must pass, the workspace lattice (parallel4: x, y, z in the
cylinder and the yaw range; arm6: camera positions on the cap of viewing directions and a roll),
its farthest-point spread into ideal poses and the candidates drawn near each. The choice among
them by predicted accuracy is :mod:`handeye_cli.core.plan`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import chain, se3
from handeye_cli.core import simulate as sim
from handeye_cli.core.camera import CameraModel

#: Every corner at least this far inside every image, px (as the simulator's stops).
DEFAULT_MARGIN_PX = 8.0
#: The board normal within this angle of the ray to the camera, deg.
DEFAULT_MAX_VIEW_ANGLE_DEG = 60.0
#: 4-DOF: yaw of a candidate within this of its ideal pose's, deg (the small random rotation).
YAW_JITTER_DEG = 10.0
#: 6-DOF: viewing direction and roll of a candidate within this of its ideal pose's, deg.
TILT_JITTER_DEG = 5.0
#: 6-DOF: roll of the camera about its optical axis spans +-this, deg (the simulator's +-0.5 rad).
ROLL_RANGE_DEG = 30.0
#: A candidate's translation from its ideal pose is uniform in a ball of this fraction of the spacing.
TRANSLATION_JITTER = 0.5
#: Lattice points per axis: parallel4 (x and y, z, yaw) and arm6 (distances, directions, rolls).
_PARALLEL4_LATTICE = (9, 5, 9)
_ARM6_LATTICE = (4, 60, 5)


# --- views ------------------------------------------------------------------------------------


def _all_visible(cam: CameraModel, cam_T_target: np.ndarray, obj: np.ndarray, margin_px: float) -> np.ndarray:
    """:func:`handeye_cli.core.render.visible_points` of every point, for a stack of poses (M,) bool.

    The same test, vectorised over the poses: the printed face towards the
    camera (camera centre at negative target z), every point in front and
    inside the image with the margin.
    """
    facing = se3.invert_T(cam_T_target)[:, 2, 3] < 0
    pts = se3.apply_T(cam_T_target, obj).reshape(-1, 3)
    inside = cam.in_front_and_inside(pts, margin_px).reshape(len(cam_T_target), -1)
    return facing & inside.all(axis=1)


def view_check(
    sc: sim.Scenario,
    cam_T_target: np.ndarray,
    *,
    margin_px: float = DEFAULT_MARGIN_PX,
    max_view_angle_deg: float = DEFAULT_MAX_VIEW_ANGLE_DEG,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Whether every camera of the rig sees the whole board, with a margin, at a usable angle.

    Parameters
    ----------
    sc : Scenario
        Cameras, rig transforms and board.
    cam_T_target : ndarray, shape (M, 4, 4)
        Board in cam0 per pose, metres.
    margin_px : float
        Every corner at least this far inside every image, px.
    max_view_angle_deg : float
        Largest angle between the board normal (its printed face) and the ray from the board centre to
        the camera, degrees.

    Returns
    -------
    in_view : ndarray, shape (M,), bool
        Every corner visible to every camera with the margin (as :func:`handeye_cli.core.render.visible_points`).
    angle_ok : ndarray, shape (M,), bool
        ``view_angle_deg <= max_view_angle_deg``.
    view_angle_deg : ndarray, shape (M,)
        Largest view angle over the cameras, degrees.
    border_px : ndarray, shape (M,)
        Smallest distance of a projected corner from the image border over the cameras, px.
    """
    C0 = np.asarray(cam_T_target, dtype=float)
    obj = sc.board.object_points()
    centre = sim.board_centre_m(sc.board)
    in_view = np.ones(len(C0), dtype=bool)
    angle = np.zeros(len(C0))
    border = np.full(len(C0), np.inf)
    for cam, cam0_T_cam in zip(sc.cameras, sc.cam0_T_cams, strict=True):
        C = se3.invert_T(cam0_T_cam) @ C0
        in_view &= _all_visible(cam, C, obj, margin_px)
        # the printed face looks along -z of the target frame (board.py)
        to_cam = -se3.apply_T(C, centre[None])[:, 0]
        normal = -C[:, :3, 2]
        cos = np.einsum("mi,mi->m", normal, to_cam) / np.linalg.norm(to_cam, axis=1)
        angle = np.maximum(angle, np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
        uv = cam.project(se3.apply_T(C, obj).reshape(-1, 3)).reshape(len(C), -1, 2)
        size = np.array([cam.width_px, cam.height_px]) - 0.5
        edge = np.minimum(uv + 0.5, size - uv).min(axis=(1, 2))
        border = np.minimum(border, np.where(np.isfinite(edge), edge, -np.inf))
    return in_view, angle <= max_view_angle_deg, angle, border


# --- the workspace: lattice, ideal poses, candidates ------------------------------------------


@dataclass(frozen=True, eq=False)
class Workspace:
    """Poses as points ``q`` of a box-like domain, with a metric for spreading them."""

    sc: sim.Scenario
    scale: np.ndarray  # (d,) multiplies q into the spreading metric (metres); q[:, :3] is a position

    def poses(self, q: np.ndarray) -> np.ndarray:
        """``base_T_flange`` (M, 4, 4) for points ``q`` (M, d)."""
        rb = self.sc.robot
        if rb.kind == "parallel4":
            return se3.make_T(sim._parallel4_rotation(q[:, 3], rb.flange_z), q[:, :3])
        return chain.base_T_flange(self.sc.configuration, self.sc.X, self.sc.Y, self._views(q))

    def _views(self, q: np.ndarray) -> np.ndarray:
        """arm6: ``cam0_T_target`` looking at the board centre from ``q[:, :3]`` (target frame), with
        the roll ``q[:, 3]`` and the small tilt of the viewing direction ``q[:, 4:6]`` (rad)."""
        centre = sim.board_centre_m(self.sc.board)
        z = centre - q[:, :3]
        z /= np.linalg.norm(z, axis=1, keepdims=True)
        x_ref = se3.Rz(q[:, 3]) @ np.array([1.0, 0.0, 0.0])
        x = x_ref - z * np.einsum("mi,mi->m", z, x_ref)[:, None]
        x /= np.linalg.norm(x, axis=1, keepdims=True)
        R = np.stack([x, np.cross(z, x), z], axis=2)
        tilt = np.concatenate([q[:, 4:6], np.zeros((len(q), 1))], axis=1)
        R = R @ se3.matrix_from_rotvec(tilt)  # about the camera's own x and y axes
        return se3.invert_T(se3.make_T(R, q[:, :3]))

    def clip(self, q: np.ndarray) -> np.ndarray:
        """Points moved back into the domain (radially, and angle by angle)."""
        rb = self.sc.robot
        q = q.copy()
        if rb.kind == "parallel4":
            c = rb.cylinder_center_m
            d = q[:, :2] - c[:2]
            r = np.linalg.norm(d, axis=1, keepdims=True)
            q[:, :2] = c[:2] + d * np.minimum(1.0, rb.cylinder_radius_m / np.maximum(r, 1e-12))
            q[:, 2] = np.clip(q[:, 2], c[2] - rb.cylinder_height_m / 2, c[2] + rb.cylinder_height_m / 2)
            q[:, 3] = np.clip(q[:, 3], *rb.yaw_range_rad)
            return q
        centre = sim.board_centre_m(self.sc.board)
        v = q[:, :3] - centre
        dist = np.linalg.norm(v, axis=1)
        tilt = np.arccos(np.clip(-v[:, 2] / dist, -1.0, 1.0))
        az = np.arctan2(v[:, 1], v[:, 0])
        tilt = np.minimum(tilt, rb.tilt_max_rad)
        dist = np.clip(dist, *rb.distance_range_m)
        q[:, :3] = centre + dist[:, None] * _cap_direction(tilt, az)
        roll = np.radians(ROLL_RANGE_DEG)
        q[:, 3] = np.clip(q[:, 3], -roll, roll)
        return q


def _cap_direction(tilt: np.ndarray, az: np.ndarray) -> np.ndarray:
    """Unit vectors from the board centre at ``tilt`` from the face normal (-z of target), (M, 3)."""
    return np.stack([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), -np.cos(tilt)], axis=1)


def workspace_lattice(sc: sim.Scenario) -> tuple[Workspace, np.ndarray]:
    """The workspace and its lattice ``q`` (L, d)."""
    rb = sc.robot
    if rb.kind == "parallel4":
        n_xy, n_z, n_yaw = _PARALLEL4_LATTICE
        c, R, H = rb.cylinder_center_m, rb.cylinder_radius_m, rb.cylinder_height_m
        s = np.linspace(-R, R, n_xy)
        gx, gy = np.meshgrid(s, s, indexing="ij")
        inside = np.hypot(gx, gy) <= R * (1 + 1e-9)
        xy = np.stack([gx[inside], gy[inside]], axis=1) + c[:2]
        z = c[2] + (np.linspace(-H / 2, H / 2, n_z) if H > 0 else np.zeros(1))
        yaw = np.linspace(*rb.yaw_range_rad, n_yaw)
        grid = np.array([[*p, h, a] for p in xy for h in z for a in yaw])
        span = max(rb.yaw_range_rad[1] - rb.yaw_range_rad[0], 1e-9)
        # the full yaw range spreads as far as the cylinder's diameter
        return Workspace(sc=sc, scale=np.array([1.0, 1.0, 1.0, 2 * R / span])), grid
    n_d, n_dir, n_roll = _ARM6_LATTICE
    dists = np.linspace(*rb.distance_range_m, n_d)
    # Fibonacci points, uniform in area over the cap of half-angle tilt_max
    k = np.arange(n_dir) + 0.5
    tilt = np.arccos(1.0 - (1.0 - np.cos(rb.tilt_max_rad)) * k / n_dir)
    az = k * np.pi * (3.0 - np.sqrt(5.0))
    dirs = _cap_direction(tilt, az)
    centre = sim.board_centre_m(sc.board)
    roll = np.linspace(-np.radians(ROLL_RANGE_DEG), np.radians(ROLL_RANGE_DEG), n_roll)
    grid = np.array([[*(centre + d * u), r, 0.0, 0.0] for d in dists for u in dirs for r in roll])
    mid = float(np.mean(rb.distance_range_m))
    # roll and tilt count as the arc they sweep at the middle distance
    return Workspace(sc=sc, scale=np.array([1.0, 1.0, 1.0, mid, mid, mid])), grid


def farthest_points(points: np.ndarray, n: int) -> np.ndarray:
    """Indices of ``n`` points spread by farthest-point sampling, deterministic.

    Parameters
    ----------
    points : ndarray, shape (L, d)
        Points in a Euclidean metric.
    n : int
        How many to pick, at most L.

    Returns
    -------
    ndarray, shape (n,), int
        The first is the point farthest from the mean (the lowest index on a tie); each next one the
        point farthest from those picked.
    """
    first = int(np.argmax(np.linalg.norm(points - points.mean(axis=0), axis=1)))
    chosen = [first]
    d = np.linalg.norm(points - points[first], axis=1)
    while len(chosen) < n:
        k = int(np.argmax(d))
        chosen.append(k)
        d = np.minimum(d, np.linalg.norm(points - points[k], axis=1))
    return np.array(chosen, dtype=int)


def _ball(rng: np.random.Generator, n: int, d: int) -> np.ndarray:
    """Points uniform in the unit ball of dimension d, (n, d)."""
    v = rng.normal(size=(n, d))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v * rng.uniform(size=(n, 1)) ** (1.0 / d)


def draw_candidates(
    ws: Workspace, ideal_q: np.ndarray, n_candidates: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Candidate points ``q`` (M, d) near the ideal ones (the ideal ones first, as they are), and the
    index of each one's ideal point."""
    n_ideal = len(ideal_q)
    pos = ideal_q[:, :3]
    if n_ideal > 1:
        gaps = np.linalg.norm(pos[:, None] - pos[None], axis=2) + np.diag(np.full(n_ideal, np.inf))
        spacing = float(np.median(gaps.min(axis=1)))
    else:
        spacing = 0.0
    extra = max(n_candidates - n_ideal, 0)
    owner = np.concatenate([np.arange(n_ideal), np.arange(extra) % n_ideal])
    q = ideal_q[owner].copy()
    q[n_ideal:, :3] += TRANSLATION_JITTER * spacing * _ball(rng, extra, 3)
    if ws.sc.robot.kind == "parallel4":
        q[n_ideal:, 3] += np.radians(YAW_JITTER_DEG) * rng.uniform(-1.0, 1.0, extra)
    else:
        q[n_ideal:, 3:6] += np.radians(TILT_JITTER_DEG) * _ball(rng, extra, 3)
    q[n_ideal:] = ws.clip(q[n_ideal:])
    return q, owner
