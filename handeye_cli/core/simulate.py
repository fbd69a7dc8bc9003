"""Simulated calibration sessions with known ground truth (pure maths, no files).

A session is a robot that stops at ``n_poses`` calibration poses, dwells,
and moves on; a camera (or a rig) takes one image per stop; the controller
streams its (noisy, possibly biased) flange pose at ``pose_rate_hz``.
Frames (docs/frames.md#the-two-configurations):

* eye-to-hand: ``X = base_T_cam``, ``Y = flange_T_target``, ``P Y = X C``;
* eye-in-hand: ``X = flange_T_cam``, ``Y = base_T_target``, ``P X C = Y``;

with ``P = base_T_flange`` and ``C = cam0_T_target``. Other cameras of a rig
see ``camK_T_target = inv(cam0_T_camK) @ C``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from handeye_cli.core import chain, se3
from handeye_cli.core.board import BoardSpec
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.names import Configuration
from handeye_cli.errors import InputError, UnsolvableError

OUTLIER_KINDS = ("wrong_pose", "moving", "bad_detection")


@dataclass(frozen=True, kw_only=True, eq=False)
class RobotSpec:
    """How the simulated robot moves.

    ``kind`` is ``"parallel4"`` (x, y, z, yaw in a vertical cylinder) or
    ``"arm6"`` (views around the board, or the explicit ``poses``).
    """

    kind: str
    n_poses: int = 15
    flange_z: str = "down"  # parallel4: reported flange z axis, "up" or "down"
    cylinder_center_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    cylinder_radius_m: float = 0.2
    cylinder_height_m: float = 0.1
    yaw_range_rad: tuple[float, float] = (-np.pi / 3, np.pi / 3)
    distance_range_m: tuple[float, float] = (0.35, 0.6)
    tilt_max_rad: float = np.deg2rad(35.0)
    poses: np.ndarray | None = None  # (N, 4, 4) base_T_flange, arm6 only
    dwell_s: float = 0.6
    move_s: float = 1.0
    pose_rate_hz: float = 50.0


@dataclass(frozen=True, kw_only=True, eq=False)
class ErrorSpec:
    """Errors injected into what the robot reports and what the camera sees."""

    robot_noise_m: float = 0.0  # 1-sigma per axis of each stop's reported position
    robot_noise_rad: float = 0.0  # 1-sigma per axis of each stop's reported rotation
    robot_scale: np.ndarray = field(default_factory=lambda: np.zeros(3))  # t' = (I + diag(S)) t
    robot_yaw_scale: float = 0.0  # parallel4: reported yaw = (1 + s) yaw
    corner_noise_px: float = 0.3  # pose-level emission only: corner noise, 1-sigma per axis
    time_offset_s: float = 0.0  # image stamp minus true capture time
    time_jitter_s: float = 0.0  # 1-sigma of the stamp error on top of the offset
    outliers: tuple[tuple[str, int], ...] = ()  # (kind, count)


@dataclass(frozen=True, kw_only=True, eq=False)
class Scenario:
    """Everything needed to simulate one session (decoded from a scenario YAML)."""

    name: str
    configuration: Configuration
    robot: RobotSpec
    X: np.ndarray  # eye-to-hand base_T_cam0, eye-in-hand flange_T_cam0
    Y: np.ndarray  # eye-to-hand flange_T_target, eye-in-hand base_T_target
    cameras: tuple[CameraModel, ...]
    cam0_T_cams: tuple[np.ndarray, ...]  # one per camera, identity for cam0
    board: BoardSpec
    errors: ErrorSpec = field(default_factory=ErrorSpec)
    n_objects: int = 0
    objects_z_m: float | None = None
    object_noise_m: float = 0.0


@dataclass(frozen=True, kw_only=True, eq=False)
class Frame:
    """One image stop: truth and what is recorded."""

    index: int
    capture_ns: int  # true capture time
    stamp_ns: int  # image stamp as recorded (offset, jitter)
    base_T_flange: np.ndarray  # (4, 4) true flange pose at capture
    cam_T_target: dict[str, np.ndarray]  # camera_id -> true board pose
    outlier: str | None


@dataclass(frozen=True, kw_only=True, eq=False)
class Session:
    """A simulated session: frames, the controller's pose stream and objects."""

    scenario: Scenario
    frames: tuple[Frame, ...]
    robot_stamps_ns: np.ndarray  # (M,) int64
    robot_reported: np.ndarray  # (M, 4, 4) base_T_flange as the controller reports it
    objects_in_base_m: np.ndarray  # (K, 3)
    objects_yaw_rad: np.ndarray  # (K,)


# --- robot poses -------------------------------------------------------------------


def _parallel4_rotation(yaw: float | np.ndarray, flange_z: str) -> np.ndarray:
    # docs/four-dof.md: R_P = Rz(phi) (flange z up) or Rz(phi) Rx(pi) (down)
    R = se3.Rz(yaw)
    return R if flange_z == "up" else R @ se3.Rx(np.pi)


def _fully_visible(sc: Scenario, cam0_T_target: np.ndarray, margin_px: float) -> bool:
    from handeye_cli.core.render import visible_points

    for cam, cam0_T_cam in zip(sc.cameras, sc.cam0_T_cams, strict=True):
        cam_T_target = se3.invert_T(cam0_T_cam) @ cam0_T_target
        if not np.all(visible_points(cam, cam_T_target, sc.board, margin_px=margin_px)):
            return False
    return True


def board_centre_m(board: BoardSpec) -> np.ndarray:
    """Centre of the board's plate in the target frame (z = 0), metres."""
    x0, y0, x1, y1 = board.plate_extent_m()
    return np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])


def _sample_arm6_view(sc: Scenario, rng: np.random.Generator) -> np.ndarray:
    """cam0_T_target looking at the board centre from within a cone about its normal."""
    rb = sc.robot
    d = rng.uniform(*rb.distance_range_m)
    tilt = rb.tilt_max_rad * np.sqrt(rng.uniform())
    az = rng.uniform(-np.pi, np.pi)
    # camera position in the target frame: in front of the printed face (target -z)
    direction = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), -np.cos(tilt)])
    centre = board_centre_m(sc.board)
    cam_in_target = centre + d * direction
    z = centre - cam_in_target
    z /= np.linalg.norm(z)
    # roll: keep the image x axis near the target x axis, with a random turn
    x_ref = se3.Rz(rng.uniform(-0.5, 0.5)) @ np.array([1.0, 0.0, 0.0])
    x = x_ref - z * (z @ x_ref)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    target_T_cam = se3.make_T(np.stack([x, y, z], axis=1), cam_in_target)
    return se3.invert_T(target_T_cam)


def robot_stops(sc: Scenario, rng: np.random.Generator, margin_px: float = 8.0) -> np.ndarray:
    """True flange poses ``(N, 4, 4)`` at which every camera sees the whole board.

    Raises
    ------
    UnsolvableError
        If the workspace or view cone gives too few fully visible poses.
    """
    rb = sc.robot
    if rb.poses is not None:
        return np.asarray(rb.poses, dtype=float)
    stops: list[np.ndarray] = []
    tries = 0
    while len(stops) < rb.n_poses:
        tries += 1
        if tries > 200 * rb.n_poses:
            raise UnsolvableError(
                f"scenario {sc.name!r}: only {len(stops)} of {rb.n_poses} poses show the whole board; "
                "move the camera or shrink the workspace"
            )
        if rb.kind == "parallel4":
            r = rb.cylinder_radius_m * np.sqrt(rng.uniform())
            a = rng.uniform(-np.pi, np.pi)
            dz = (rng.uniform() - 0.5) * rb.cylinder_height_m
            t = rb.cylinder_center_m + np.array([r * np.cos(a), r * np.sin(a), dz])
            yaw = rng.uniform(*rb.yaw_range_rad)
            P = se3.make_T(_parallel4_rotation(yaw, rb.flange_z), t)
            C = chain.cam_T_target(sc.configuration, sc.X, sc.Y, P)
        else:
            C = _sample_arm6_view(sc, rng)
            P = chain.base_T_flange(sc.configuration, sc.X, sc.Y, C)
        if _fully_visible(sc, C, margin_px):
            stops.append(P)
    return np.stack(stops)


# --- what the controller reports ------------------------------------------------------


def _reported_stops(sc: Scenario, stops: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Systematic error (scale, yaw scale) then random error per stop."""
    er = sc.errors
    out = stops.copy()
    out[:, :3, 3] = stops[:, :3, 3] * (1.0 + np.asarray(er.robot_scale))
    if sc.robot.kind == "parallel4" and er.robot_yaw_scale:
        # R_P = Rz(yaw) R0: scale the yaw, keep R0
        R0 = _parallel4_rotation(np.zeros(1), sc.robot.flange_z)[0]
        yaw = np.arctan2(stops[:, 1, 0], stops[:, 0, 0])  # first column is Rz(yaw) e_x either way
        out[:, :3, :3] = se3.Rz(yaw * (1.0 + er.robot_yaw_scale)) @ R0
    n = len(stops)
    if sc.robot.kind == "parallel4":
        # a 4-DOF controller errs in x, y, z and yaw only
        dyaw = rng.normal(0.0, er.robot_noise_rad, n)
        out[:, :3, :3] = se3.Rz(dyaw) @ out[:, :3, :3]
    else:
        dR = se3.matrix_from_rotvec(rng.normal(0.0, er.robot_noise_rad, (n, 3)))
        out[:, :3, :3] = out[:, :3, :3] @ dR
    out[:, :3, 3] += rng.normal(0.0, er.robot_noise_m, (n, 3))
    return out


def _smoothstep(s: np.ndarray) -> np.ndarray:
    result: np.ndarray = s * s * (3.0 - 2.0 * s)
    return result


def trajectory(stops: np.ndarray, times_s: np.ndarray, dwell_s: float, move_s: float) -> np.ndarray:
    """Flange poses at ``times_s``: dwell at each stop, then a smooth move to the next."""
    period = dwell_s + move_s
    k = np.clip(np.floor(times_s / period).astype(int), 0, len(stops) - 1)
    phase = times_s - k * period
    s = np.clip((phase - dwell_s) / move_s, 0.0, 1.0)
    s = np.where(k >= len(stops) - 1, 0.0, s)
    nxt = np.minimum(k + 1, len(stops) - 1)
    return se3.interpolate_T(stops[k], stops[nxt], _smoothstep(s))


# --- the session -----------------------------------------------------------------------


def simulate_session(sc: Scenario, rng: np.random.Generator) -> Session:
    """Simulate one session: stops, image stamps, pose stream, outliers, objects."""
    stops = robot_stops(sc, rng)
    n = len(stops)
    rb, er = sc.robot, sc.errors
    period = rb.dwell_s + rb.move_s
    capture_s = np.arange(n) * period + rb.dwell_s / 2
    outlier: list[str | None] = [None] * n
    eligible = list(range(1, n - 1))  # the first and last stops stay clean
    for kind, count in er.outliers:
        if kind not in OUTLIER_KINDS:
            raise InputError(f"scenario {sc.name!r}: unknown outlier kind {kind!r} (known: {OUTLIER_KINDS})")
        for _ in range(count):
            if not eligible:
                raise InputError(f"scenario {sc.name!r}: more outliers than poses")
            i = eligible.pop(int(rng.integers(len(eligible))))
            outlier[i] = kind
    capture_s = capture_s + np.array(
        [0.5 * rb.dwell_s + 0.4 * rb.move_s if o == "moving" else 0.0 for o in outlier]
    )
    true_at_capture = trajectory(stops, capture_s, rb.dwell_s, rb.move_s)
    # wrong_pose: the image shows where the robot was one stop earlier
    seen = true_at_capture.copy()
    for i, o in enumerate(outlier):
        if o == "wrong_pose":
            seen[i] = stops[i - 1]
    stamp_s = capture_s + er.time_offset_s + rng.normal(0.0, er.time_jitter_s, n)

    frames = []
    for i in range(n):
        C0 = chain.cam_T_target(sc.configuration, sc.X, sc.Y, seen[i])
        cams = {
            cam.camera_id: se3.invert_T(c0_T_c) @ C0
            for cam, c0_T_c in zip(sc.cameras, sc.cam0_T_cams, strict=True)
        }
        frames.append(
            Frame(
                index=i,
                capture_ns=int(round(capture_s[i] * 1e9)),
                stamp_ns=int(round(stamp_s[i] * 1e9)),
                base_T_flange=true_at_capture[i],
                cam_T_target=cams,
                outlier=outlier[i],
            )
        )

    reported_stops = _reported_stops(sc, stops, rng)
    end_s = n * period
    robot_t = np.arange(0.0, end_s, 1.0 / rb.pose_rate_hz)
    robot_reported = trajectory(reported_stops, robot_t, rb.dwell_s, rb.move_s)
    obj_pos, obj_yaw = _objects(sc, stops, rng)
    return Session(
        scenario=sc,
        frames=tuple(frames),
        robot_stamps_ns=np.round(robot_t * 1e9).astype(np.int64),
        robot_reported=robot_reported,
        objects_in_base_m=obj_pos,
        objects_yaw_rad=obj_yaw,
    )


def _objects(sc: Scenario, stops: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Objects where the robot can reach them: inside the convex hull of the stops' xy."""
    k = sc.n_objects
    if k == 0:
        return np.zeros((0, 3)), np.zeros(0)
    xy_c = stops[:, :2, 3].mean(axis=0)
    spread = stops[:, :2, 3].std(axis=0)
    xy = xy_c + rng.uniform(-1.0, 1.0, (k, 2)) * spread
    z = np.full(k, stops[:, 2, 3].mean() if sc.objects_z_m is None else sc.objects_z_m)
    yaw = rng.uniform(-np.pi / 2, np.pi / 2, k)
    return np.column_stack([xy, z]), yaw


def base_T_cam0(session: Session, frame: Frame) -> np.ndarray:
    """True camera pose in the base frame at a frame (constant for eye-to-hand)."""
    sc = session.scenario
    if sc.configuration is Configuration.eye_to_hand:
        return sc.X
    result: np.ndarray = frame.base_T_flange @ sc.X
    return result


def observe_objects(session: Session, frame_index: int, rng: np.random.Generator) -> list[dict[str, Any]]:
    """Objects seen by cam0 at one frame: position and principal axis in cam0, with noise.

    Returns plain values: ``object_id``, ``position_in_cam_m`` (3,), ``axis_in_cam`` (3,).
    """
    sc = session.scenario
    frame = session.frames[frame_index]
    cam_T_base = se3.invert_T(base_T_cam0(session, frame))
    out = []
    for j, (p, yaw) in enumerate(zip(session.objects_in_base_m, session.objects_yaw_rad, strict=True)):
        p_cam = se3.apply_T(cam_T_base, p[None])[0] + rng.normal(0.0, sc.object_noise_m, 3)
        axis = cam_T_base[:3, :3] @ np.array([np.cos(yaw), np.sin(yaw), 0.0])
        out.append({"object_id": f"obj{j:02d}", "position_in_cam_m": p_cam, "axis_in_cam": axis})
    return out


# --- pose-level emission (no images) ----------------------------------------------------


def reported_pose_at(session: Session, stamp_ns: int) -> np.ndarray:
    """The controller's pose at a stamp, interpolated (SLERP) between its samples."""
    t = session.robot_stamps_ns
    j = int(np.clip(np.searchsorted(t, stamp_ns), 1, len(t) - 1))
    s = float(np.clip((stamp_ns - t[j - 1]) / (t[j] - t[j - 1]), 0.0, 1.0))
    return se3.interpolate_T(session.robot_reported[j - 1], session.robot_reported[j], s)


def observe_corners(
    session: Session, frame: Frame, camera: CameraModel, rng: np.random.Generator
) -> dict[str, Any]:
    """Board corners as a detector would report them, and the PnP board pose.

    Corners are the true projections plus ``corner_noise_px`` noise (8x as much
    on a ``bad_detection`` outlier); the pose comes from ``pnp.pnp``, the
    detector's own (IPPE, then Gauss-Newton on the distorted pixels).

    Returns
    -------
    dict
        ``corners_px`` (N, 2), ``point_ids`` (N,), ``cam_T_target`` (4, 4),
        ``reproj_rms_px``.
    """
    from handeye_cli.core.pnp import pnp

    board = session.scenario.board
    obj = board.object_points()
    pts = camera.project(se3.apply_T(frame.cam_T_target[camera.camera_id], obj))
    sigma = session.scenario.errors.corner_noise_px * (8.0 if frame.outlier == "bad_detection" else 1.0)
    pts = pts + rng.normal(0.0, sigma, pts.shape)
    found = pnp(camera, obj, pts)  # the detector's own PnP (core/pnp.py), for every lens model
    if found is None:
        raise UnsolvableError(f"frame {frame.index}: PnP failed")
    cam_T_target = found[0]
    reproj = camera.project(se3.apply_T(cam_T_target, obj))
    rms = float(np.sqrt(np.mean(np.sum((reproj - pts) ** 2, axis=1))))
    return {
        "corners_px": pts,
        "point_ids": board.point_ids(),
        "cam_T_target": cam_T_target,
        "reproj_rms_px": rms,
    }
