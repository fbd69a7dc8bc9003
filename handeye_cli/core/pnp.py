"""The board pose from identified points: PnP with its covariance, and the stereo measurement.

``pose_from_corners`` turns points with known ids (``board.object_points()``
rows) into ``cam_T_target`` and its covariance; ``triangulate_board``
measures the same pose from a calibrated stereo pair (the binocular
measurement of the lychee paper). ``Detection`` is what every detector
returns; the Gauss-Newton refinement is ``detect_pnp_refine.py``. Numpy in, numpy out; OpenCV
is imported inside the functions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from handeye_cli.core.board import MARKER_BOARDS, BoardSpec
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.detect_pnp_refine import (  # noqa: F401  (_jacobian, _residuals: re-exported)
    _exp_step,
    _jacobian,
    _linearise,
    _refine_pose,
    _residuals,
)
from handeye_cli.core.se3 import apply_T, check_se3, invert_T, make_T
from handeye_cli.errors import InputError, UnsolvableError

#: Why a detection has no pose (``Detection.reason``).
REASONS = (
    "board_not_found",  # the detector found no board
    "board_size_mismatch",  # the grid continues beyond the spec's size: squares_x / squares_y are wrong
    "ambiguous_orientation",  # the square colours do not tell which corner is the origin
    "too_few_corners",  # fewer than MIN_CORNERS points (partial ChArUco views)
    "collinear_corners",  # the points lie on one line, which leaves the pose unobservable
    "pnp_failed",  # no pose puts the points in front of the camera
    "too_few_markers",  # ChArUco corners interpolated from fewer markers than the minimum: unreliable
    "reprojection_too_large",  # the points do not fit one board pose (misidentified corners)
)
#: Detectors ``detect_board`` records in ``Detection.finder``: the classic chessboard finder, the
#: sector-based one (``findChessboardCornersSB``), the circle-grid finder, the ArUco-based ones.
FINDERS = ("classic", "sb", "circles", "aruco")
#: Fewest points a pose is estimated from (ChArUco views may be partial); a single square
#: marker (4 corners) is the one exception, see ``min_points``.
MIN_CORNERS = 6
# The points must spread at least this far (standard deviation across their main axis, in
# squares) off a line: two adjacent rows of corners spread half a square.
_MIN_SPREAD_SQUARES = 0.25
# See pose_from_corners: IPPE's second solution is refined only if it starts this close to the first.
_ALTERNATIVE_COST_RATIO = 10.0


@dataclass(frozen=True, kw_only=True, eq=False)  # ndarray fields make == ambiguous
class Detection:
    """The board in one image: its points and, if they allow it, its pose.

    ``ok`` is True exactly when ``cam_T_target`` is set. A failed detection
    keeps whatever points were found (for drawing and debugging) and says why
    in ``reason``; after ``"ambiguous_orientation"`` or
    ``"board_size_mismatch"`` its ids are the detector's order, not the
    target frame's.
    """

    ok: bool  # a pose was estimated
    reason: str | None  # one of REASONS when not ok, else None
    corners_px: np.ndarray  # (N, 2) detected points, distorted image, px; rows follow point_ids
    point_ids: np.ndarray  # (N,) int, ascending: row k of corners_px is board.object_points()[point_ids[k]]
    cam_T_target: np.ndarray | None  # (4, 4) target in cam, m
    reproj_rms_px: float | None  # RMS over points of the reprojection distance, px
    # (6, 6) over delta = [rotvec rad, translation m] with truth = cam_T_target @ exp_se3(delta),
    # i.e. a perturbation in the target frame: e = log_se3(invert_T(truth) @ cam_T_target) ~ -delta.
    cov_cam_T_target: np.ndarray | None
    # The board is symmetric under a half turn (board.py) and the image cannot tell which of two
    # corners is the origin: this is one reading, and symmetry.py decides over the session.
    half_turn_ambiguous: bool = False
    detail: str | None = None  # what was found instead, or why, in words (failures only)
    # Which detector found the points (FINDERS), when known: detect_board sets it.
    finder: str | None = None

    def __post_init__(self) -> None:
        if self.ok != (self.cam_T_target is not None) or self.ok != (self.reason is None):
            raise ValueError("Detection: ok must match a pose being set and no reason being given")
        if self.finder is not None and self.finder not in FINDERS:
            raise ValueError(f"Detection: unknown finder {self.finder!r} (known: {', '.join(FINDERS)})")
        if self.reason is not None and self.reason not in REASONS:
            raise ValueError(f"Detection: unknown reason {self.reason!r} (known: {', '.join(REASONS)})")
        corners = np.array(self.corners_px, dtype=float).reshape(-1, 2)
        ids = np.array(self.point_ids, dtype=np.int64).reshape(-1)
        if ids.size != corners.shape[0]:
            raise ValueError(f"Detection: {corners.shape[0]} corners but {ids.size} point ids")
        for name, value in (("corners_px", corners), ("point_ids", ids)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        for name in ("cam_T_target", "cov_cam_T_target"):
            value = getattr(self, name)
            if value is not None:
                value = np.array(value, dtype=float)
                value.setflags(write=False)
                object.__setattr__(self, name, value)


class PointSet(Protocol):
    """What ``triangulate_board`` needs of a detection: points and their ids (a ``Detection`` has them)."""

    @property
    def corners_px(self) -> np.ndarray: ...  # (N, 2), px

    @property
    def point_ids(self) -> np.ndarray: ...  # (N,) int, distinct


def min_points(board: BoardSpec) -> int:
    """Fewest identified points a pose is estimated from: ``MIN_CORNERS``, or one marker's 4 corners."""
    return 4 if board.type in MARKER_BOARDS else MIN_CORNERS


def pose_from_corners(
    corners_px: np.ndarray,
    point_ids: np.ndarray,
    board: BoardSpec,
    camera: CameraModel,
    *,
    rays: np.ndarray | None = None,
) -> Detection:
    """Board pose from identified points: ``pnp`` (IPPE, then Gauss-Newton), with its covariance.

    The pose minimises the distorted-pixel residuals of ``camera.project``
    over ``cam_T_target @ exp_se3(delta)`` (``pnp``), and the
    covariance is the Gauss-Newton one, ``sigma^2 (J^T J)^-1`` with
    ``sigma^2 = sum r^2 / (2 N - 6)`` estimated from the residuals.

    Parameters
    ----------
    corners_px : ndarray, shape (N, 2)
        Detected points, distorted image, px.
    point_ids : ndarray of int, shape (N,)
        Their ids into ``board.object_points()``, distinct.
    board : BoardSpec
    camera : CameraModel
    rays : ndarray, shape (N, 3), optional
        ``camera.pixel_rays`` of ``corners_px`` (rows as given), when the caller has them
        already (the re-indexing needs them too); computed here otherwise.

    Returns
    -------
    Detection
        Points as given, sorted by id; not ok with ``"too_few_corners"``,
        ``"collinear_corners"`` or ``"pnp_failed"`` when they give no pose.

    Raises
    ------
    InputError
        On mismatched shapes, unknown or repeated ids.
    """
    corners, ids = _check_points(corners_px, point_ids, board)
    order = np.argsort(ids)
    corners, ids = corners[order], ids[order]
    if rays is not None:
        rays = np.asarray(rays, dtype=float)
        if rays.shape != (ids.size, 3):
            raise InputError(f"corners: expected rays of shape ({ids.size}, 3), got {rays.shape}")
        rays = rays[order]
    obj = board.object_points()[ids]
    n_min = min_points(board)
    if ids.size < n_min:
        return _failed("too_few_corners", corners, ids)
    if _spread_squares(obj, board) < _MIN_SPREAD_SQUARES:
        return _failed("collinear_corners", corners, ids)
    found = _pnp(camera, obj, corners, n_min, rays)
    if found is None:
        return _failed("pnp_failed", corners, ids)
    cam_T_target, cost, J = found
    sigma2 = cost / (2 * ids.size - 6)
    try:
        cov = sigma2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        return _failed("pnp_failed", corners, ids)
    return Detection(
        ok=True,
        reason=None,
        corners_px=corners,
        point_ids=ids,
        cam_T_target=cam_T_target,
        reproj_rms_px=float(np.sqrt(cost / ids.size)),
        cov_cam_T_target=0.5 * (cov + cov.T),
    )


def pnp(
    camera: CameraModel,
    obj: np.ndarray,
    corners: np.ndarray,
    *,
    min_rays: int = MIN_CORNERS,
    rays: np.ndarray | None = None,
) -> tuple[np.ndarray, float] | None:
    """``cam_T_target`` of planar board points seen at distorted pixels: IPPE, then Gauss-Newton.

    The one PnP of the package (detection, the simulator's detector model). The planar start is
    ``cv2.solvePnPGeneric(SOLVEPNP_IPPE)`` on the undistorted rays (``camera.pixel_rays``,
    which inverts exactly the projection refined here, for every distortion model); IPPE's two
    solutions (the planar flip ambiguity) are both refined when they start at similar errors,
    and the one with the lower error is kept. The refinement minimises the distorted-pixel
    residuals of ``camera.project`` over ``cam_T_target @ exp_se3(delta)``.

    Parameters
    ----------
    camera : CameraModel
    obj : ndarray, shape (N, 3)
        Board points in the target frame (z = 0), m.
    corners : ndarray, shape (N, 2)
        Their pixels, distorted image, px.
    min_rays : int
        Fewest points with a ray (inside the lens's valid field) to try.
    rays : ndarray, shape (N, 3), optional
        ``camera.pixel_rays`` of ``corners``, if known (the same values: it is computed otherwise).

    Returns
    -------
    (cam_T_target (4, 4), cost px^2) or None
        The pose and its sum of squared residuals; None when no pose puts the points in front
        of the camera (or too few have a ray).
    """
    found = _pnp(camera, obj, corners, min_rays, rays)
    return None if found is None else (found[0], found[1])


def _pnp(
    camera: CameraModel, obj: np.ndarray, corners: np.ndarray, min_rays: int, rays: np.ndarray | None
) -> tuple[np.ndarray, float, np.ndarray] | None:
    """``pnp``, with the residuals' Jacobian (2 N, 6) at the pose (``_linearise``) for the covariance."""
    if rays is None:
        rays = camera.pixel_rays(corners[:, 0], corners[:, 1])
    usable = np.all(np.isfinite(rays), axis=1)
    if np.count_nonzero(usable) < min_rays:
        return None
    import cv2

    try:
        _, rvecs, tvecs, _ = cv2.solvePnPGeneric(
            np.ascontiguousarray(obj[usable]),
            np.ascontiguousarray(rays[usable, :2]),
            np.eye(3),
            None,
            flags=cv2.SOLVEPNP_IPPE,
        )
    except cv2.error:
        return None
    starts = [
        _exp_step(np.concatenate([np.ravel(r), np.ravel(t)])) for r, t in zip(rvecs, tvecs, strict=True)
    ]
    start_rJ = [_linearise(T, obj, corners, camera) for T in starts]
    start_costs = [float(r @ r) for r, _ in start_rJ]
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    for k in np.argsort(start_costs):
        # IPPE's second solution matters only when the view is ambiguous (a small or distant,
        # fronto-parallel board), where both start at similar costs; from a much worse start
        # Gauss-Newton does not overtake the better one.
        if best is not None and start_costs[k] > _ALTERNATIVE_COST_RATIO * min(start_costs):
            break
        refined = _refine_pose(starts[k], obj, corners, camera, start_rJ[k])
        if refined is not None and (best is None or refined[0] < best[0]):
            best = refined
    if best is None:
        return None
    return best[1], best[0], best[2]


def triangulate_board(
    det0: PointSet,
    det1: PointSet,
    cam0: CameraModel,
    cam1: CameraModel,
    cam0_T_cam1: np.ndarray,
    board: BoardSpec,
) -> tuple[np.ndarray, float]:
    """Board pose from a stereo pair: triangulate, then fit rigidly (lychee's binocular measurement).

    Points seen by both cameras are triangulated linearly
    (``cv2.triangulatePoints`` on the undistorted rays of
    ``CameraModel.pixel_rays``) in the ``cam0`` frame, and the board's
    object points are fitted to them by Kabsch's rigid fit. Neither
    detection needs a pose of its own.

    Parameters
    ----------
    det0, det1 : PointSet
        Detections (or their points) of the same board in ``cam0`` and ``cam1`` at the same instant.
    cam0, cam1 : CameraModel
    cam0_T_cam1 : ndarray, shape (4, 4)
        ``cam1`` in the ``cam0`` frame, m.
    board : BoardSpec

    Returns
    -------
    cam0_T_target : ndarray, shape (4, 4)
        Target in ``cam0``, m.
    rms_m : float
        RMS distance between the triangulated points and the fitted board points, m.

    Raises
    ------
    UnsolvableError
        If fewer than ``MIN_CORNERS`` points are seen by both cameras, they lie
        on a line, or they triangulate behind a camera.
    InputError
        On a malformed ``cam0_T_cam1``.
    """
    import cv2

    cam0_T_cam1 = check_se3(cam0_T_cam1, name="cam0_T_cam1")
    common, i0, i1 = np.intersect1d(det0.point_ids, det1.point_ids, assume_unique=True, return_indices=True)
    rays0 = cam0.pixel_rays(*det0.corners_px[i0].T)
    rays1 = cam1.pixel_rays(*det1.corners_px[i1].T)
    usable = np.all(np.isfinite(rays0), axis=1) & np.all(np.isfinite(rays1), axis=1)
    common, rays0, rays1 = common[usable], rays0[usable], rays1[usable]
    where = f"stereo {cam0.camera_id}/{cam1.camera_id}"
    if common.size < MIN_CORNERS:
        raise UnsolvableError(
            f"{where}: {common.size} board points seen by both cameras; need at least {MIN_CORNERS}"
        )
    obj = board.object_points()[common]
    if _spread_squares(obj, board) < _MIN_SPREAD_SQUARES:
        raise UnsolvableError(f"{where}: the board points seen by both cameras lie on one line")
    cam1_T_cam0 = invert_T(cam0_T_cam1)
    X = cv2.triangulatePoints(np.eye(4)[:3], cam1_T_cam0[:3], rays0[:, :2].T.copy(), rays1[:, :2].T.copy())
    points_in_cam0 = (X[:3] / X[3]).T
    if np.any(points_in_cam0[:, 2] <= 0) or np.any(apply_T(cam1_T_cam0, points_in_cam0)[:, 2] <= 0):
        raise UnsolvableError(f"{where}: board points triangulate behind a camera; check cam0_T_cam1")
    cam0_T_target = _fit_rigid(obj, points_in_cam0)
    residual = apply_T(cam0_T_target, obj) - points_in_cam0
    return cam0_T_target, float(np.sqrt(np.mean(np.sum(residual**2, axis=1))))


# --- stereo -----------------------------------------------------------------------


def _fit_rigid(points_in_b: np.ndarray, points_in_a: np.ndarray) -> np.ndarray:
    """Kabsch: the ``a_T_b`` minimising ``sum |a_T_b p_b - p_a|^2`` over (N, 3) point pairs, m."""
    mean_b, mean_a = points_in_b.mean(axis=0), points_in_a.mean(axis=0)
    U, _, Vt = np.linalg.svd((points_in_a - mean_a).T @ (points_in_b - mean_b))
    # The sign fix keeps a proper rotation when noise would make the best fit a reflection.
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R = U @ D @ Vt
    return make_T(R, mean_a - R @ mean_b)


# --- helpers ----------------------------------------------------------------------


def _spread_squares(obj: np.ndarray, board: BoardSpec) -> float:
    """Standard deviation of board points (N, 3) across their main axis, in squares."""
    centred = obj[:, :2] - obj[:, :2].mean(axis=0)
    return float(np.linalg.svd(centred, compute_uv=False)[-1] / np.sqrt(len(obj)) / board.square_m)


def _check_points(corners_px: Any, point_ids: Any, board: BoardSpec) -> tuple[np.ndarray, np.ndarray]:
    """Validated copies of corners (N, 2) and ids (N,)."""
    corners = np.asarray(corners_px, dtype=float)
    ids = np.asarray(point_ids)
    n_points = len(board.point_ids())
    if corners.ndim != 2 or corners.shape[1] != 2 or ids.shape != (corners.shape[0],):
        raise InputError(f"corners: expected shapes (N, 2) and (N,), got {corners.shape} and {ids.shape}")
    if ids.size and (not np.issubdtype(ids.dtype, np.integer) or ids.min() < 0 or ids.max() >= n_points):
        raise InputError(f"corners: point ids must be integers in 0..{n_points - 1}")
    if np.unique(ids).size != ids.size:
        raise InputError("corners: repeated point ids")
    if not np.all(np.isfinite(corners)):
        raise InputError("corners: non-finite pixel coordinates")
    return corners.copy(), ids.astype(np.int64)


def _failed(
    reason: str,
    corners_px: np.ndarray | None = None,
    point_ids: np.ndarray | None = None,
    *,
    detail: str | None = None,
) -> Detection:
    """A detection without a pose, keeping the points found (sorted by id when given)."""
    corners = np.zeros((0, 2)) if corners_px is None else np.asarray(corners_px, dtype=float)
    ids = np.zeros(0, dtype=np.int64) if point_ids is None else np.asarray(point_ids, dtype=np.int64)
    order = np.argsort(ids)
    return Detection(
        ok=False,
        reason=reason,
        corners_px=corners[order],
        point_ids=ids[order],
        cam_T_target=None,
        reproj_rms_px=None,
        cov_cam_T_target=None,
        detail=detail,
    )
