"""Input side of the corner bundle: checked views, PnP starts, the rig start, the 4-DOF height row.

Split from :mod:`handeye_cli.core.solve.bundle` (docs/solvers.md#corner-bundle).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.chain import cam_T_target
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve.vertical import VerticalConstraint, unobservable_direction
from handeye_cli.errors import InputError, UnsolvableError

#: Fewest corners in one view: what PnP needs for the start and the corner sigma.
MIN_CORNERS = 4
#: Smallest corner sigma taken from the data, px (a thousandth of a pixel: far below any detector).
MIN_CORNER_SIGMA_PX = 1e-3

HEIGHT_FOR = {
    Configuration.eye_to_hand: ("target_height_m",),
    Configuration.eye_in_hand: ("target_z_in_base_m", "camera_z_on_flange_m"),
}


@dataclass(frozen=True, eq=False)
class Views:
    """The corners of one camera, flattened over frames."""

    frame: np.ndarray  # (Nk,) int, frame index of each corner
    points: np.ndarray  # (Nk, 3) board points in the target frame, m
    uv: np.ndarray  # (Nk, 2) detected corners, px


def board_pose(camera: CameraModel, points: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """PnP ``camK_T_target`` (4, 4) on the undistorted rays (any distortion model), metres."""
    import cv2

    rays = camera.pixel_rays(uv[:, 0], uv[:, 1])[:, :2]
    good = np.all(np.isfinite(rays), axis=1)
    planar = np.allclose(points[:, 2], 0.0)
    K, dist = np.eye(3), np.zeros(5)
    obj, img = points[good].astype(np.float64), rays[good].astype(np.float64)
    ok, rvec, tvec = cv2.solvePnP(
        obj, img, K, dist, flags=cv2.SOLVEPNP_IPPE if planar else cv2.SOLVEPNP_ITERATIVE
    )
    if not ok:
        raise UnsolvableError("solvePnP failed on a view")
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, dist, rvec, tvec)
    return se3.make_T(se3.matrix_from_rotvec(rvec.ravel()), tvec.ravel())


def chain(X: np.ndarray, Y: np.ndarray, P: np.ndarray, configuration: Configuration) -> np.ndarray:
    """``cam0_T_target`` per pose from the chain (:func:`handeye_cli.core.chain.cam_T_target`)."""
    return cam_T_target(configuration, X, Y, P)


def read_views(
    observations: Sequence[Sequence[Mapping[str, np.ndarray] | None]],
    n_frames: int,
    cameras: Sequence[CameraModel],
    object_points: np.ndarray,
) -> list[list[tuple[np.ndarray, np.ndarray] | None]]:
    """Checked ``(points (n, 3) m, uv (n, 2) px)`` per frame and camera, or None."""
    if len(observations) != n_frames:
        raise InputError(
            f"observations: expected one entry per robot pose ({n_frames}), got {len(observations)}"
        )
    out = []
    for i, per_camera in enumerate(observations):
        if len(per_camera) != len(cameras):
            raise InputError(
                f"observations[{i}]: expected one entry per camera ({len(cameras)}), got {len(per_camera)}"
            )
        row: list[tuple[np.ndarray, np.ndarray] | None] = []
        for k, obs in enumerate(per_camera):
            where = f"observations[{i}][{k}] ({cameras[k].camera_id})"
            if obs is None:
                row.append(None)
                continue
            uv = np.asarray(obs["corners_px"], dtype=float)
            ids = np.asarray(obs["point_ids"])
            if uv.ndim != 2 or uv.shape[1] != 2 or ids.shape != (uv.shape[0],):
                raise InputError(
                    f"{where}: expected corners_px (n, 2) and point_ids (n,), got {uv.shape} and {ids.shape}"
                )
            if not np.issubdtype(ids.dtype, np.integer) or ids.min(initial=0) < 0:
                raise InputError(f"{where}: point_ids must be non-negative integers")
            if ids.max(initial=-1) >= len(object_points):
                raise InputError(
                    f"{where}: point id {int(ids.max())} beyond the board's {len(object_points)} points"
                )
            if not np.all(np.isfinite(uv)):
                raise InputError(f"{where}: corners_px has non-finite values")
            if uv.shape[0] < MIN_CORNERS:
                raise InputError(
                    f"{where}: {uv.shape[0]} corners, need at least {MIN_CORNERS}; drop the view"
                )
            row.append((object_points[ids], uv))
        out.append(row)
    return out


def start_rig(poses: list[list[np.ndarray | None]], n_cameras: int) -> tuple[np.ndarray, ...]:
    """``cam0_T_camK`` averaged over the frames where cam0 and camK both see the board."""
    rig = [np.eye(4)]
    for k in range(1, n_cameras):
        both = []
        for p in poses:
            p0, pk = p[0], p[k]
            if p0 is not None and pk is not None:
                both.append(p0 @ se3.invert_T(pk))
        if not both:
            raise InputError(f"estimate_rig: cam0 and cam{k} never see the board together; give cam0_T_cams")
        T = np.stack(both)
        rig.append(se3.make_T(se3.average_rotations(T[:, :3, :3]), T[:, :3, 3].mean(axis=0)))
    return tuple(rig)


def height_residual(X: np.ndarray, Y: np.ndarray, R_P0: np.ndarray, constraint: VerticalConstraint) -> float:
    """Predicted minus given height, metres (docs/four-dof.md#in-the-refinement)."""
    if constraint.target_height_m is not None:
        return float(R_P0[2] @ Y[:3, 3] - constraint.target_height_m)  # (R_P Y.t)_z, any pose
    if constraint.target_z_in_base_m is not None:
        return float(Y[2, 3] - constraint.target_z_in_base_m)
    return float(X[2, 3] - constraint.camera_z_on_flange_m)


def unobservable_words(P: np.ndarray, configuration: Configuration, constraint: VerticalConstraint) -> str:
    u = unobservable_direction(P, configuration)
    source = constraint.given()[0]
    value_mm = 1e3 * float(getattr(constraint, source))
    fix = f"fixed by {source} = {value_mm:.2f} mm +/- {1e3 * (constraint.sigma_m or 0.0):.2f} mm"
    if configuration is Configuration.eye_to_hand:
        return (
            "the height of base_T_cam (t along base z) together with the board's height above the TCP: "
            f"unobservable from motion on a 4-DOF robot (docs/four-dof.md); {fix}"
        )
    return (
        f"t of flange_T_cam along base z seen from the flange ({u[0]:+.3f}, {u[1]:+.3f}, {u[2]:+.3f}) "
        "together with the board's z in base: unobservable from motion on a 4-DOF robot "
        f"(docs/four-dof.md); {fix}"
    )


def rig_start(
    pnp: list[list[np.ndarray | None]],
    n_cam: int,
    cam0_T_cams: Sequence[np.ndarray] | None,
    estimate_rig: bool,
) -> tuple[np.ndarray, ...]:
    """``cam0_T_camK`` per camera to start from: the given ones (checked), else from the PnP poses."""
    if cam0_T_cams is None:
        if n_cam > 1 and not estimate_rig:
            raise InputError("cam0_T_cams: a rig needs each camera's pose in cam0, or estimate_rig=True")
        return start_rig(pnp, n_cam) if n_cam > 1 else (np.eye(4),)
    if len(cam0_T_cams) != n_cam:
        raise InputError(f"cam0_T_cams: expected one per camera ({n_cam}), got {len(cam0_T_cams)}")
    rig0 = tuple(se3.check_se3(T, f"cam0_T_cams[{k}]") for k, T in enumerate(cam0_T_cams))
    if not np.allclose(rig0[0], np.eye(4), atol=1e-12):
        raise InputError("cam0_T_cams[0]: cam0 in cam0 must be the identity")
    return rig0


def flatten_views(views: list[list[tuple[np.ndarray, np.ndarray] | None]], n: int, n_cam: int) -> list[Views]:
    """Per camera, every corner of every frame it saw, concatenated (the bundle's data layout)."""
    data = []
    for k in range(n_cam):
        rows = [(i, v) for i in range(n) if (v := views[i][k]) is not None]
        data.append(
            Views(
                frame=np.concatenate([np.full(len(v[1]), i) for i, v in rows]) if rows else np.zeros(0, int),
                points=np.concatenate([v[0] for _, v in rows]) if rows else np.zeros((0, 3)),
                uv=np.concatenate([v[1] for _, v in rows]) if rows else np.zeros((0, 2)),
            )
        )
    return data
