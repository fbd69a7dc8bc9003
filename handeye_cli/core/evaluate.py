"""Accuracy measures of a calibration (docs/errors.md).

Pure numpy: the chain of a calibration pushed through each pose, the board
corners reprojected through it, the repeat positioning error of one board
point, errors against a known answer (split into horizontal and vertical
parts for 4-DOF robots), and the robust statistics that name a pose whose
held-out error stands out. Poses are as the robot and PnP report them,
metres; the results carry their unit in the name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from handeye_cli.core import chain, se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.names import Configuration
from handeye_cli.errors import InputError

#: A pose whose held-out score exceeds this robust z (median / MAD) is named.
OUTLIER_Z = 3.0
#: Smallest scale of the held-out scores (natural log): ratios within ~10 % never stand out.
LOG_RATIO_FLOOR = 0.1
#: Added to errors before taking ratios, so that noise-free data (errors near 0) stay finite (deg, mm).
ERROR_FLOOR = 1e-9
#: MAD of a normal sample times this is its standard deviation.
MAD_TO_SIGMA = 1.4826
#: Fewest poses a solve is given (the solvers refuse fewer).
MIN_TRAIN_POSES = 3


def chain_cam_T_target(
    X: np.ndarray, Y: np.ndarray, base_T_flange: np.ndarray, configuration: Configuration
) -> np.ndarray:
    """Board pose in the reference camera predicted by the calibrated chain (docs/frames.md).

    Eye-to-hand ``inv(X) P_i Y``; eye-in-hand ``inv(X) inv(P_i) Y``.

    Parameters
    ----------
    X : ndarray, shape (4, 4)
        ``base_T_cam`` (eye-to-hand) or ``flange_T_cam`` (eye-in-hand), metres.
    Y : ndarray, shape (4, 4)
        ``flange_T_target`` (eye-to-hand) or ``base_T_target`` (eye-in-hand), metres.
    base_T_flange : ndarray, shape (N, 4, 4)
        Reported flange in base per pose, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.

    Returns
    -------
    ndarray, shape (N, 4, 4)
        ``cam_T_target`` per pose, metres.
    """
    return chain.cam_T_target(Configuration(configuration), X, Y, np.asarray(base_T_flange, dtype=float))


def reprojection_errors(
    camera: CameraModel, cam_T_target: np.ndarray, points_in_target: np.ndarray, corners_px: np.ndarray
) -> np.ndarray:
    """Distance between detected corners and board points projected from a board pose.

    Parameters
    ----------
    camera : CameraModel
        Intrinsics of the camera that saw the corners.
    cam_T_target : ndarray, shape (4, 4)
        Board in this camera, metres (e.g. from :func:`chain_cam_T_target`).
    points_in_target : ndarray, shape (M, 3)
        The board points of the detected corners, target frame, metres.
    corners_px : ndarray, shape (M, 2)
        Detected corners ``(u, v)``, px.

    Returns
    -------
    ndarray, shape (K,)
        Per-corner distance, px, for the ``K <= M`` points in front of the
        camera (a chain that puts a point behind the camera cannot project it).
    """
    in_cam = se3.apply_T(cam_T_target, np.asarray(points_in_target, dtype=float))
    front = in_cam[:, 2] > 0
    uv = camera.project(in_cam[front])
    result: np.ndarray = np.linalg.norm(uv - np.asarray(corners_px, dtype=float)[front], axis=-1)
    return result


@dataclass(frozen=True, eq=False)
class CornerSet:
    """Every corner one camera saw over the poses, flattened (for reprojection of all poses at once).

    Attributes
    ----------
    camera : CameraModel
    cam_T_cam0 : ndarray, shape (4, 4)
        The reference camera in this one (the rig), metres.
    pose : ndarray of int, shape (M,)
        Position of each corner's pose in the pose arrays.
    points_in_target : ndarray, shape (M, 3)
        Board points, target frame, metres.
    corners_px : ndarray, shape (M, 2)
        Detected corners, px.
    """

    camera: CameraModel
    cam_T_cam0: np.ndarray
    pose: np.ndarray
    points_in_target: np.ndarray
    corners_px: np.ndarray


def corner_sets(views: list[list[tuple[Any, ...]]]) -> list[CornerSet]:
    """Per camera (in order of first appearance), the corners of ``views``.

    Parameters
    ----------
    views : list of list of tuple
        Per pose: ``(camera, cam0_T_cam (4, 4), points_in_target (M, 3), corners_px (M, 2))``
        of each camera that saw the board.
    """
    groups: dict[int, tuple[CameraModel, np.ndarray, list[Any]]] = {}
    for i, row in enumerate(views):
        for camera, cam0_T_cam, pts, uv in row:
            entry = groups.setdefault(id(camera), (camera, se3.invert_T(cam0_T_cam), []))
            entry[2].append((i, np.asarray(pts, dtype=float), np.asarray(uv, dtype=float)))
    return [
        CornerSet(
            camera=camera,
            cam_T_cam0=T,
            pose=np.concatenate([np.full(len(uv), i) for i, _, uv in rows]),
            points_in_target=np.concatenate([p for _, p, _ in rows]).reshape(-1, 3),
            corners_px=np.concatenate([uv for _, _, uv in rows]).reshape(-1, 2),
        )
        for camera, T, rows in groups.values()
    ]


def corners_in_camera(corners: CornerSet, cam0_T_target: np.ndarray) -> np.ndarray:
    """The board points of ``corners`` in their camera, (M, 3) metres, from each pose's ``cam0_T_target`` (N, 4, 4)."""
    C = (corners.cam_T_cam0 @ np.asarray(cam0_T_target, dtype=float))[corners.pose]
    result: np.ndarray = np.einsum("nij,nj->ni", C[:, :3, :3], corners.points_in_target) + C[:, :3, 3]
    return result


@dataclass(frozen=True, eq=False)
class RepeatPositioning:
    """Spread of one physical board point predicted from each view (docs/errors.md#repeat-positioning-error).

    Attributes
    ----------
    frame : str
        Frame the point is fixed in and predicted in: ``"base"`` (eye-in-hand,
        board fixed) or ``"flange"`` (eye-to-hand, board on the flange).
    positions_m : ndarray, shape (N, 3)
        The point as predicted from each view, in ``frame``, metres.
    deviation_mm : ndarray, shape (N,)
        Distance of each prediction from their mean, mm.
    rms_mm : float
        RMS of ``deviation_mm``: the repeat positioning error, mm.
    max_mm : float
        Largest deviation, mm.
    """

    frame: str
    positions_m: np.ndarray
    deviation_mm: np.ndarray
    rms_mm: float
    max_mm: float


def repeat_positioning(
    X: np.ndarray,
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    point_in_target: np.ndarray,
) -> RepeatPositioning:
    """Repeat positioning error of a board point ``p`` (docs/errors.md#repeat-positioning-error).

    Eye-in-hand the board is fixed in the base, so each view predicts the
    same base-frame point ``P_i X C_i p``. Eye-to-hand the board rides on
    the flange, so each view predicts the same flange-frame point
    ``inv(P_i) X C_i p`` (the base-frame point ``X C_i p`` that the robot
    side places at ``P_i Y p``, compared at one flange pose: distances are
    those of the base frame). Neither uses ``Y``; the spread is that of the
    predictions about their mean.

    Parameters
    ----------
    X : ndarray, shape (4, 4)
        ``flange_T_cam`` (eye-in-hand) or ``base_T_cam`` (eye-to-hand), metres.
    base_T_flange, cam_T_target : ndarray, shape (N, 4, 4)
        Reported robot poses and PnP board poses, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    point_in_target : ndarray, shape (3,)
        The board point, target frame, metres (e.g. the board centre).

    Returns
    -------
    RepeatPositioning
    """
    P = np.asarray(base_T_flange, dtype=float)
    C = np.asarray(cam_T_target, dtype=float)
    p = np.asarray(point_in_target, dtype=float).reshape(1, 3)
    if Configuration(configuration) is Configuration.eye_in_hand:
        chain, frame = P @ X @ C, "base"
    else:
        chain, frame = se3.invert_T(P) @ X @ C, "flange"
    q = se3.apply_T(chain, p)[:, 0, :]
    dev = 1e3 * np.linalg.norm(q - q.mean(axis=0), axis=-1)
    return RepeatPositioning(
        frame=frame,
        positions_m=q,
        deviation_mm=dev,
        rms_mm=float(np.sqrt(np.mean(dev**2))),
        max_mm=float(dev.max()),
    )


def transform_error(
    a_T_b: np.ndarray, a_T_b_true: np.ndarray, *, vertical_split: bool = False
) -> dict[str, Any]:
    """Rotation and translation error of a transform against the true one (docs/errors.md#translation-error).

    The rotation error is the angle of ``R^T R_true`` from its rotation
    vector; the translation error ``|t - t_true|``. With ``vertical_split``
    (4-DOF robots, whose parent frame ``a`` has its z axis along base z:
    ``base``, or ``flange`` of a robot rotating about base z) both are split
    in the parent frame: the error rotation ``R R_true^T`` into a tilt of
    the z axis and a yaw about it (swing-twist), the translation into its
    horizontal length and its signed vertical part.

    Parameters
    ----------
    a_T_b, a_T_b_true : ndarray, shape (4, 4)
        Estimated and true transform, metres.
    vertical_split : bool
        Add the horizontal and vertical parts.

    Returns
    -------
    dict
        ``rot_deg``, ``trans_mm``; with ``vertical_split`` also
        ``rot_tilt_deg``, ``rot_yaw_deg`` (signed, about +z),
        ``trans_horizontal_mm`` and ``trans_vertical_mm`` (signed, estimate
        minus truth).
    """
    T, T0 = np.asarray(a_T_b, dtype=float), np.asarray(a_T_b_true, dtype=float)
    out = {
        "rot_deg": float(np.rad2deg(se3.rotation_distance(T[:3, :3], T0[:3, :3]))),
        "trans_mm": float(1e3 * np.linalg.norm(T[:3, 3] - T0[:3, 3])),
    }
    if vertical_split:
        R_err = T[:3, :3] @ T0[:3, :3].T
        z = R_err[:, 2]
        tilt = np.arctan2(np.hypot(z[0], z[1]), z[2])
        q = se3.quat_xyzw_from_matrix(R_err)
        yaw = 2.0 * np.arctan2(q[2], q[3])
        yaw = (yaw + np.pi) % (2 * np.pi) - np.pi
        d = 1e3 * (T[:3, 3] - T0[:3, 3])
        out.update(
            {
                "rot_tilt_deg": float(np.rad2deg(tilt)),
                "rot_yaw_deg": float(np.rad2deg(yaw)),
                "trans_horizontal_mm": float(np.hypot(d[0], d[1])),
                "trans_vertical_mm": float(d[2]),
            }
        )
    return out


def robust_z(values: np.ndarray, floor: float) -> np.ndarray:
    """Robust z-score ``(v - median) / (1.4826 MAD)`` of each value.

    Parameters
    ----------
    values : ndarray, shape (N,)
        E.g. held-out errors.
    floor : float
        Smallest scale used, in the unit of ``values``: a MAD of zero
        (noise-free data) then gives z near 0 rather than a division by zero.

    Returns
    -------
    ndarray, shape (N,)
        The z-scores; above :data:`OUTLIER_Z` a value stands out.
    """
    v = np.asarray(values, dtype=float)
    med = np.median(v)
    scale = max(MAD_TO_SIGMA * float(np.median(np.abs(v - med))), floor)
    result: np.ndarray = (v - med) / scale
    return result


def held_out_z(
    held_rot_deg: np.ndarray,
    held_trans_mm: np.ndarray,
    train_rot_rms_deg: np.ndarray,
    train_trans_rms_mm: np.ndarray,
) -> np.ndarray:
    """How much each pose's held-out loop residual stands out (cross-validation).

    The score of a pose is its held-out error divided by the RMS loop
    residual of the poses its fold was solved on, in natural log: a bad pose
    sits in every fold but its own, so the others' folds fit badly and its
    own fits well, which makes its ratio large and theirs near 1 even when
    the bad pose has spoilt most folds. Errors scale multiplicatively from
    pose to pose (PnP depth noise grows with distance), hence the log. The
    robust z of the scores is taken for rotation and translation apart and
    the larger kept.

    Parameters
    ----------
    held_rot_deg, held_trans_mm : ndarray, shape (N,)
        Loop residual of each pose under the solution of the fold that held it out.
    train_rot_rms_deg, train_trans_rms_mm : ndarray, shape (N,)
        RMS loop residual of that fold's solution over its own poses.

    Returns
    -------
    ndarray, shape (N,)
        Robust z per pose; above :data:`OUTLIER_Z` the pose stands out.
    """
    scores = [
        np.log((np.asarray(h, dtype=float) + ERROR_FLOOR) / (np.asarray(t, dtype=float) + ERROR_FLOOR))
        for h, t in ((held_rot_deg, train_rot_rms_deg), (held_trans_mm, train_trans_rms_mm))
    ]
    result: np.ndarray = np.maximum(
        robust_z(scores[0], LOG_RATIO_FLOOR), robust_z(scores[1], LOG_RATIO_FLOOR)
    )
    return result


def parse_cv(spec: str) -> tuple[str, int | None]:
    """Read ``auto``, ``loo``, ``kfold:K`` or ``none`` (the ``--cv`` option).

    ``auto`` is left to the caller: leave-one-out where a refit is cheap, else a bounded K-fold.

    Returns
    -------
    scheme : {"auto", "loo", "kfold", "none"}
    k : int or None
        Number of folds for ``kfold``.

    Raises
    ------
    InputError
        On any other spelling, or K below 2.
    """
    text = spec.strip().lower()
    if text in ("auto", "loo", "none"):
        return text, None
    name, _, k = text.partition(":")
    if name == "kfold" and k.isdigit() and int(k) >= 2:
        return "kfold", int(k)
    raise InputError(f"--cv {spec!r}: expected auto, loo, kfold:K with K >= 2, or none")


def fold_indices(n_poses: int, scheme: str, k: int | None, rng: np.random.Generator) -> list[np.ndarray]:
    """Held-out positions of each fold.

    Parameters
    ----------
    n_poses : int
        Number of poses.
    scheme : {"loo", "kfold"}
        Leave one out, or K folds of a seeded random permutation (sizes
        differing by at most one).
    k : int or None
        Number of folds for ``kfold``.
    rng : numpy.random.Generator
        Seeded; draws the permutation of ``kfold``.

    Returns
    -------
    list of ndarray
        Sorted positions held out by each fold; together every position once.

    Raises
    ------
    InputError
        When a fold would leave fewer than :data:`MIN_TRAIN_POSES` poses to solve on.
    """
    if scheme == "loo":
        folds = [np.array([i]) for i in range(n_poses)]
    else:
        assert k is not None  # parse_cv gives the fold count of kfold:K
        if k > n_poses:
            raise InputError(f"--cv kfold:{k}: only {n_poses} poses; use at most kfold:{n_poses} or loo")
        folds = [np.sort(f) for f in np.array_split(rng.permutation(n_poses), k)]
    largest = max(len(f) for f in folds)
    if n_poses - largest < MIN_TRAIN_POSES:
        raise InputError(
            f"--cv: {n_poses} poses leave {n_poses - largest} to solve on in a fold, at least "
            f"{MIN_TRAIN_POSES} are needed; use fewer folds, or --cv none"
        )
    return folds


def subset_sizes(n_poses: int, max_sizes: int = 12) -> list[int]:
    """Numbers of poses to solve on for an error-against-poses curve.

    Every size from :data:`MIN_TRAIN_POSES` to ``n_poses`` when they are few,
    otherwise ``max_sizes`` sizes spaced geometrically, always ending at
    ``n_poses``.
    """
    if n_poses < MIN_TRAIN_POSES:
        return []
    if n_poses - MIN_TRAIN_POSES < max_sizes:
        return list(range(MIN_TRAIN_POSES, n_poses + 1))
    sizes = np.unique(np.round(np.geomspace(MIN_TRAIN_POSES, n_poses, max_sizes)).astype(int))
    return [int(s) for s in sizes]
