"""Board detection and the board pose in one image (recordings.md, "Boards and the target frame").

``detect_board`` finds the board's points with OpenCV, re-indexes them to the
target frame of ``board.py`` (point id ``k`` is always
``board.object_points()[k]``, whatever corner the detector started from),
and estimates ``cam_T_target`` with its covariance. ``triangulate_board``
measures the same pose from a calibrated stereo pair instead (the binocular
measurement of the lychee paper).

Numpy in, numpy out, no file I/O; OpenCV is imported inside the functions so
that the CLI starts fast. Pixel coordinates are in the distorted image with
pixel centres at integers (``camera.py``); metres and radians.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from handeye_cli.core.board import BoardSpec
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.se3 import apply_T, check_se3, exp_se3, invert_T, make_T, matrix_from_rotvec
from handeye_cli.errors import InputError, UnsolvableError

#: Why a detection has no pose (``Detection.reason``).
REASONS = (
    "board_not_found",  # the detector found no board
    "board_size_mismatch",  # the grid continues beyond the spec's size: squares_x / squares_y are wrong
    "ambiguous_orientation",  # the square colours do not tell which corner is the origin
    "too_few_corners",  # fewer than MIN_CORNERS points (partial ChArUco views)
    "collinear_corners",  # the points lie on one line, which leaves the pose unobservable
    "pnp_failed",  # no pose puts the points in front of the camera
)
#: Fewest points a pose is estimated from (ChArUco views may be partial).
MIN_CORNERS = 6
#: Percentiles mapped to black and white when stretching images deeper than 8 bit.
STRETCH_PERCENTILES = (0.5, 99.5)

# The points must spread at least this far (standard deviation across their main axis, in
# squares) off a line: two adjacent rows of corners spread half a square.
_MIN_SPREAD_SQUARES = 0.25
# Printed black and white must differ by this many grey levels (of 255) in the image before
# their layout decides the orientation; a real print in a normalised image gives > 100.
_MIN_CONTRAST = 10.0
# Just outside the chessboard pattern, neighbouring samples may differ by this fraction of the
# black-white contrast before the grid is taken to continue there: a larger board gives ~1,
# white margin ~0 (noise), one occluder edge among the samples of an edge less than 1/2.
_MAX_ALTERNATION_BEYOND = 0.5
# ... counting only samples at least this far from the pattern's edge in the image, px.
_MIN_EDGE_CLEARANCE_PX = 2.5
# Central-difference step of the numerical PnP Jacobian, rad and m: the truncation error is
# ~h^2 relative, the rounding error ~1e-16 / h.
_JACOBIAN_STEP = 1e-6
_GN_MAX_ITER = 30
# cornerSubPix may move an SB chessboard corner at most this far, px.
_MAX_SUBPIX_SHIFT_PX = 1.0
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

    def __post_init__(self) -> None:
        if self.ok != (self.cam_T_target is not None) or self.ok != (self.reason is None):
            raise ValueError("Detection: ok must match a pose being set and no reason being given")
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


def normalise_image(img: np.ndarray, *, channel_order: str = "bgr") -> np.ndarray:
    """Grey 8-bit image for the detectors (recordings.md: IR images need a stretch).

    Parameters
    ----------
    img : ndarray, shape (H, W), (H, W, 1), (H, W, 3) or (H, W, 4)
        Grey, colour (``channel_order``, optionally with alpha last) or deep
        (16-bit IR, float) image.
    channel_order : str
        ``"bgr"`` (OpenCV) or ``"rgb"`` (ROS ``rgb8``) for colour images.

    Returns
    -------
    ndarray of uint8, shape (H, W)
        8-bit grey input unchanged; colour converted to grey; anything deeper
        than 8 bit stretched so that the ``STRETCH_PERCENTILES`` of its grey
        levels map to 0 and 255 (robust to hot pixels and specular spots).

    Raises
    ------
    InputError
        On an unsupported shape, channel order or dtype.
    """
    import cv2

    img = np.asarray(img)
    if channel_order not in ("bgr", "rgb"):
        raise InputError(f"image: channel_order must be 'bgr' or 'rgb', got {channel_order!r}")
    if img.dtype == bool or not np.issubdtype(img.dtype, np.number) or np.iscomplexobj(img):
        raise InputError(f"image: unsupported pixel type {img.dtype}")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 3 and img.shape[2] in (3, 4):
        # cvtColor takes uint8, uint16 and float32; other types go through float32.
        if img.dtype not in (np.uint8, np.uint16, np.float32):
            img = img.astype(np.float32)
        rgb = channel_order == "rgb"
        code = {
            (3, False): cv2.COLOR_BGR2GRAY,
            (3, True): cv2.COLOR_RGB2GRAY,
            (4, False): cv2.COLOR_BGRA2GRAY,
            (4, True): cv2.COLOR_RGBA2GRAY,
        }[(img.shape[2], rgb)]
        img = cv2.cvtColor(np.ascontiguousarray(img), code)
    if img.ndim != 2 or min(img.shape) < 1:
        raise InputError(f"image: expected (H, W) grey or (H, W, 3|4) colour, got shape {img.shape}")
    if img.dtype == np.uint8:
        return np.ascontiguousarray(img)
    values = img.astype(np.float32)
    finite = np.isfinite(values)
    if not finite.any():
        return np.zeros(img.shape, dtype=np.uint8)
    lo, hi = np.percentile(values[finite], STRETCH_PERCENTILES)
    scale = 255.0 / (hi - lo) if hi > lo else 0.0
    stretched = np.clip((np.where(finite, values, lo) - lo) * np.float32(scale), 0, 255)
    return np.rint(stretched).astype(np.uint8)


def detect_board(img: np.ndarray, board: BoardSpec, camera: CameraModel) -> Detection:
    """Find the board, re-index its points to the target frame and estimate ``cam_T_target``.

    Chessboards go through ``cv2.findChessboardCornersSB`` (then its
    exhaustive search, then the classic detector, while a grid fails the
    checks below) and ``cv2.cornerSubPix``; the square colours fix the origin
    corner and the white margin must show around the grid
    (``_reindex_grid``). ChArUco goes through ``cv2.aruco.CharucoDetector``
    (partial views allowed, the markers carry the ids); asymmetric circle
    grids through ``cv2.findCirclesGrid``, where the side the camera sees
    fixes the order. The pose is ``pose_from_corners``.

    Parameters
    ----------
    img : ndarray
        The image, anything ``normalise_image`` takes, shape
        ``(camera.height_px, camera.width_px[, C])``.
    board : BoardSpec
        The printed board; defines the target frame.
    camera : CameraModel
        Intrinsics of the camera that took ``img``.

    Returns
    -------
    Detection
        ``ok`` with the pose, or not ok with a reason from ``REASONS``
        (``"board_not_found"`` with no points when nothing was found).

    Raises
    ------
    InputError
        If the image is unsupported or its size is not the camera's.
    """
    grey = normalise_image(img)
    if grey.shape != (camera.height_px, camera.width_px):
        raise InputError(
            f"image: size {grey.shape[1]}x{grey.shape[0]} px does not match camera {camera.camera_id!r} "
            f"({camera.width_px}x{camera.height_px} px)"
        )
    if board.type == "charuco":
        found = _find_charuco(grey, board)
        if found is None:
            return _failed("board_not_found")
        corners, ids = found
    else:
        # Detectors sometimes return a wrong grid (SB can read the board transposed, with a
        # row of corners invented in the margin); the re-indexing checks catch that, and the
        # next, slower detector gets its turn.
        finder = _find_chessboard if board.type == "chessboard" else _find_circles
        corners, reason = None, "board_not_found"
        for corners in finder(grey, board):
            ids, reason = _reindex_grid(grey, corners, board, camera)
            if reason is None:
                break
        if reason is not None:
            return _failed(reason) if corners is None else _failed(reason, corners, board.point_ids())
    order = np.argsort(ids)
    return pose_from_corners(corners[order], ids[order], board, camera)


def pose_from_corners(
    corners_px: np.ndarray, point_ids: np.ndarray, board: BoardSpec, camera: CameraModel
) -> Detection:
    """Board pose from identified points: IPPE, then Gauss-Newton on the reprojection error.

    The planar start is ``cv2.solvePnPGeneric(SOLVEPNP_IPPE)`` on the
    undistorted rays (``camera.pixel_rays``, which inverts exactly the
    projection refined below, for every distortion model); IPPE's two
    solutions (the planar flip ambiguity) are both refined when they start
    at similar errors, and the one with the lower error is kept. The
    refinement minimises the distorted-pixel residuals of
    ``camera.project`` over ``cam_T_target @ exp_se3(delta)``, and the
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
    obj = board.object_points()[ids]
    if ids.size < MIN_CORNERS:
        return _failed("too_few_corners", corners, ids)
    if _spread_squares(obj, board) < _MIN_SPREAD_SQUARES:
        return _failed("collinear_corners", corners, ids)
    rays = camera.pixel_rays(corners[:, 0], corners[:, 1])
    usable = np.all(np.isfinite(rays), axis=1)
    if np.count_nonzero(usable) < MIN_CORNERS:
        return _failed("pnp_failed", corners, ids)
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
        return _failed("pnp_failed", corners, ids)
    starts = [make_T(matrix_from_rotvec(np.ravel(r)), np.ravel(t)) for r, t in zip(rvecs, tvecs, strict=True)]
    start_costs = [float(np.sum(_residuals(T, obj, corners, camera) ** 2)) for T in starts]
    best: tuple[float, np.ndarray] | None = None
    for k in np.argsort(start_costs):
        # IPPE's second solution matters only when the view is ambiguous (a small or distant,
        # fronto-parallel board), where both start at similar costs; from a much worse start
        # Gauss-Newton does not overtake the better one.
        if best is not None and start_costs[k] > _ALTERNATIVE_COST_RATIO * min(start_costs):
            break
        refined = _refine_pose(starts[k], obj, corners, camera)
        if refined is not None and (best is None or refined[0] < best[0]):
            best = refined
    if best is None:
        return _failed("pnp_failed", corners, ids)
    cost, cam_T_target = best
    J = _jacobian(cam_T_target, obj, corners, camera)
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


def triangulate_board(
    det0: Detection,
    det1: Detection,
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
    det0, det1 : Detection
        Detections of the same board in ``cam0`` and ``cam1`` at the same instant.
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


# --- detectors -----------------------------------------------------------------


def _find_chessboard(grey: np.ndarray, board: BoardSpec) -> Iterator[np.ndarray]:
    """Inner-corner grids in the detector's order, shape (N, 2), px, from ever slower detectors.

    First the sector-based detector (``findChessboardCornersSB``), plain,
    with ACCURACY, then exhaustive; last the classic one, which reads some views SB gets
    wrong. SB corners are biased towards the board centre by a few
    hundredths of a pixel (0.6 mm mean, 1.7 mm worst depth error over twelve
    rendered views at 0.4-0.8 m), so every grid goes through
    ``cv2.cornerSubPix`` (0.05 mm mean, 0.13 mm worst).
    """
    import cv2

    pattern = (board.squares_x - 1, board.squares_y - 1)
    # plain SB first (5x faster than with ACCURACY on 1920x1080; cornerSubPix refines it anyway),
    # then with ACCURACY, which finds boards the plain pass misses, then exhaustive
    for flags in (
        cv2.CALIB_CB_NORMALIZE_IMAGE,
        cv2.CALIB_CB_ACCURACY | cv2.CALIB_CB_NORMALIZE_IMAGE,
        cv2.CALIB_CB_ACCURACY | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE,
    ):
        found, corners = cv2.findChessboardCornersSB(grey, pattern, flags=flags)
        if found:
            yield _refine_corners(grey, corners.reshape(-1, 2), pattern)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
    found, corners = cv2.findChessboardCorners(grey, pattern, flags=flags)
    if found:
        yield _refine_corners(grey, corners.reshape(-1, 2), pattern)


def _refine_corners(grey: np.ndarray, corners: np.ndarray, pattern: tuple[int, int]) -> np.ndarray:
    """``cv2.cornerSubPix`` on a detected grid (N, 2) of ``pattern`` (columns, rows) corners, px."""
    import cv2

    corners = corners.astype(np.float32)
    grid = corners.reshape(pattern[1], pattern[0], 2)
    spacing = min(
        float(np.linalg.norm(np.diff(grid, axis=0), axis=-1).min()),
        float(np.linalg.norm(np.diff(grid, axis=1), axis=-1).min()),
    )
    # The window must hold one corner's cross only, whatever the perspective: a third of the
    # shortest corner spacing.
    half = max(2, min(15, int(spacing / 3)))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 40, 1e-3)
    refined = cv2.cornerSubPix(grey, corners.reshape(-1, 1, 2).copy(), (half, half), (-1, -1), criteria)
    refined = refined.reshape(-1, 2)
    # The detectors are within a fraction of a pixel; a refinement that wandered further
    # (blur, glare) found something else, and the detector's corner stays.
    astray = np.linalg.norm(refined - corners, axis=1) > _MAX_SUBPIX_SHIFT_PX
    refined[astray] = corners[astray]
    return refined.astype(float)


def _find_charuco(grey: np.ndarray, board: BoardSpec) -> tuple[np.ndarray, np.ndarray] | None:
    """ChArUco corners (N, 2), px, and their ids (N,), already in the target frame (board.py)."""
    import cv2

    detector = cv2.aruco.CharucoDetector(board.opencv_charuco_board())
    corners, ids, _, _ = detector.detectBoard(grey)
    if ids is None or len(ids) == 0:
        return None
    return corners.reshape(-1, 2).astype(float), ids.reshape(-1).astype(np.int64)


def _find_circles(grey: np.ndarray, board: BoardSpec) -> Iterator[np.ndarray]:
    """Asymmetric-grid circle centres in the detector's order, shape (N, 2), px: plain, then clustering."""
    import cv2

    params = cv2.SimpleBlobDetector_Params()
    # OpenCV's default caps blobs at 5000 px^2, which a close board exceeds; a circle
    # covers ~10% of its grid cell, so one cell of the image bounds it.
    params.maxArea = grey.size / (board.squares_x * board.squares_y)
    params.minArea = 8.0
    params.minDistBetweenBlobs = 3.0
    blobs = cv2.SimpleBlobDetector_create(params)
    pattern = (board.squares_x, board.squares_y)
    for flags in (cv2.CALIB_CB_ASYMMETRIC_GRID, cv2.CALIB_CB_ASYMMETRIC_GRID | cv2.CALIB_CB_CLUSTERING):
        found, centres = cv2.findCirclesGrid(grey, pattern, flags=flags, blobDetector=blobs)
        if found:
            yield centres.reshape(-1, 2).astype(float)


# --- re-indexing to the target frame ------------------------------------------------


def _reindex_grid(
    grey: np.ndarray, corners_px: np.ndarray, board: BoardSpec, camera: CameraModel
) -> tuple[np.ndarray, str | None]:
    """Ids in the target frame of a full-grid detection (chessboard, circle grid).

    The detectors return the grid in some order that maps the point set onto
    itself: each candidate is one such symmetry of ``object_points()``
    (``_grid_symmetries``: for an odd x even chessboard the identity, both
    mirrors and the half turn; for the circle grid the identity and the
    mirror about its middle row). A mirrored assignment shows the camera the back of
    the plate, which the homography's orientation rules out. For the
    chessboard a half turn remains, and the colours decide: square ``(i, j)``
    prints black when ``i + j`` is even, and a half turn flips that because
    the inner-corner counts have odd sum. A correctly ordered grid can still
    be the wrong grid: a transposed reading cannot hold the right points
    (rows of the two lengths cannot swap), yet SB sometimes returns one with
    a row invented along the pattern's edge, and it happily returns a
    sub-grid of a board larger than the spec. Both leave a grid one square
    off somewhere, so the chessboard's margin must show plain white just
    outside the pattern (``_alternation_beyond_pattern``).

    Returns
    -------
    point_ids : ndarray of int, shape (N,)
        Id of each detected point (row of ``corners_px``).
    reason : str or None
        ``"ambiguous_orientation"``, ``"board_size_mismatch"`` or
        ``"pnp_failed"`` (corners without a ray) when the ids cannot be
        trusted, else None.
    """
    obj_xy = board.object_points()[:, :2]
    rays = camera.pixel_rays(corners_px[:, 0], corners_px[:, 1])[:, :2]
    if not np.all(np.isfinite(rays)):
        return board.point_ids(), "pnp_failed"
    candidates = []
    for perm in _grid_symmetries(obj_xy):
        H = _fit_homography(obj_xy[perm], rays)
        if H is not None and _faces_camera(H, obj_xy):
            candidates.append((perm, H))
    if board.type != "chessboard":
        if len(candidates) != 1:
            return board.point_ids(), "ambiguous_orientation"
        return candidates[0][0], None
    if not candidates:
        return board.point_ids(), "ambiguous_orientation"
    contrasts = [_colour_contrast(grey, H, board, camera) for _, H in candidates]
    best = int(np.argmax(contrasts))
    (perm, H), contrast = candidates[best], contrasts[best]
    if contrast < _MIN_CONTRAST:
        return perm, "ambiguous_orientation"
    if _alternation_beyond_pattern(grey, H, board, camera) > _MAX_ALTERNATION_BEYOND * contrast:
        return perm, "board_size_mismatch"
    return perm, None


def _grid_symmetries(points_xy: np.ndarray) -> list[np.ndarray]:
    """Permutations ``p`` for which ``points_xy[p]`` is a reflection or rotation of ``points_xy``.

    Tries the eight symmetries of a rectangle about the centre of the
    points' bounding box and keeps those mapping every point onto a point;
    the identity comes first.

    Returns
    -------
    list of ndarray of int, shape (N,)
    """
    centre = (points_xy.min(axis=0) + points_xy.max(axis=0)) / 2
    p = points_xy - centre
    tol = 1e-6 * max(float(np.ptp(points_xy)), 1e-12)
    perms = []
    for swap in (False, True):
        for sx in (1, -1):
            for sy in (1, -1):
                q = p[:, ::-1] if swap else p
                q = q * [sx, sy]
                d = np.linalg.norm(q[:, None, :] - p[None, :, :], axis=-1)
                nearest = np.argmin(d, axis=1)
                if np.all(d[np.arange(len(p)), nearest] < tol) and np.unique(nearest).size == len(p):
                    perms.append(nearest)
    return perms


def _fit_homography(obj_xy: np.ndarray, rays_xy: np.ndarray) -> np.ndarray | None:
    """Least-squares homography from target-plane points (N, 2), m, to normalised rays (N, 2)."""
    import cv2

    H, _ = cv2.findHomography(obj_xy, rays_xy, 0)
    return None if H is None or not np.all(np.isfinite(H)) else H


def _faces_camera(H: np.ndarray, obj_xy: np.ndarray) -> bool:
    """Whether the plane-to-image map keeps orientation, i.e. the camera sees the printed face.

    The Jacobian of ``H`` at a plane point ``p`` has determinant
    ``det(H) / (h_3 . p)^3`` (independent of the scale of ``H``). Seen from the
    printed face (target -z), target x and y appear as image x and y do
    (board.py), so the determinant is positive; from behind, or through a
    mirrored assignment, negative.
    """
    w = H[2] @ np.append(obj_xy.mean(axis=0), 1.0)
    return bool(np.linalg.det(H) / w**3 > 0)


def _plane_to_px(H: np.ndarray, xy: np.ndarray, camera: CameraModel) -> np.ndarray:
    """Distorted pixels (N, 2) of target-plane points (N, 2), m, through homography ``H`` and the lens."""
    h = np.column_stack([xy, np.ones(len(xy))]) @ H.T
    rays = np.column_stack([h[:, :2] / h[:, 2:], np.ones(len(xy))])
    return camera.project(rays)


def _sample(grey: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear grey levels at pixels ``uv`` (N, 2); NaN outside the image."""
    h, w = grey.shape
    u, v = uv[:, 0], uv[:, 1]
    inside = (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)
    out = np.full(len(uv), np.nan)
    u, v = u[inside], v[inside]
    u0 = np.minimum(np.floor(u).astype(int), w - 2)
    v0 = np.minimum(np.floor(v).astype(int), h - 2)
    a, b = u - u0, v - v0
    g = grey.astype(float)
    out[inside] = (
        (1 - a) * (1 - b) * g[v0, u0]
        + a * (1 - b) * g[v0, u0 + 1]
        + (1 - a) * b * g[v0 + 1, u0]
        + a * b * g[v0 + 1, u0 + 1]
    )
    return out


def _square_levels(grey: np.ndarray, H: np.ndarray, board: BoardSpec, camera: CameraModel) -> tuple:
    """Mean grey level of each interior square and whether it prints black.

    Interior squares (not on the pattern's border) are bounded by four
    detected corners, so the homography interpolates there; each is sampled
    at nine points within its central half, away from the blurred edges.
    """
    s = board.square_m
    j, i = (a.ravel() for a in np.mgrid[1 : board.squares_y - 1, 1 : board.squares_x - 1])
    offsets = np.array([-0.25, 0.0, 0.25]) * s
    dx, dy = (a.ravel() for a in np.meshgrid(offsets, offsets))
    xy = np.column_stack([(((i + 0.5) * s)[:, None] + dx).ravel(), (((j + 0.5) * s)[:, None] + dy).ravel()])
    levels = _sample(grey, _plane_to_px(H, xy, camera)).reshape(i.size, dx.size)
    # A square with a sample outside the image gives NaN; the caller skips it.
    return levels.mean(axis=1), (i + j) % 2 == 0


def _colour_contrast(grey: np.ndarray, H: np.ndarray, board: BoardSpec, camera: CameraModel) -> float:
    """Mean grey of the squares this assignment says are white minus those it says are black.

    Returns
    -------
    float
        Grey levels; large and positive for the right assignment, as
        negative for its half turn; -inf if no square of a colour is in view.
    """
    level, black = _square_levels(grey, H, board, camera)
    white, dark = level[~black], level[black]
    white, dark = white[np.isfinite(white)], dark[np.isfinite(dark)]
    if white.size == 0 or dark.size == 0:
        return -np.inf
    return float(np.mean(white) - np.mean(dark))


def _alternation_beyond_pattern(
    grey: np.ndarray, H: np.ndarray, board: BoardSpec, camera: CameraModel
) -> float:
    """How strongly the image alternates just outside the pattern, grey levels.

    Along each of the four edges, one sample sits outside every border
    square, half the margin (at most half a square) beyond the pattern.
    Where the pattern truly ends they all show white paper, and neighbours
    differ by noise and a smooth lighting gradient only; where the detected
    grid is part of a larger board they show its next squares, alternately
    black and white. Comparing neighbours rather than a global threshold
    keeps vignetting out of it.

    Returns
    -------
    float
        Largest mean absolute difference between neighbouring samples on one
        edge; 0 without a margin or without two usable neighbours. Samples
        outside the image or within ``_MIN_EDGE_CLEARANCE_PX`` of the pattern
        (the blur of a thin margin seen from afar) do not count.
    """
    s = board.square_m
    d = min(board.margin_mm / 1000.0, s) / 2
    if d <= 0:
        return 0.0
    cx = (np.arange(board.squares_x) + 0.5) * s
    cy = (np.arange(board.squares_y) + 0.5) * s
    w, h = board.squares_x * s, board.squares_y * s
    worst = 0.0
    for outside, edge in (
        (np.column_stack([cx, np.full_like(cx, -d)]), np.column_stack([cx, np.zeros_like(cx)])),
        (np.column_stack([cx, np.full_like(cx, h + d)]), np.column_stack([cx, np.full_like(cx, h)])),
        (np.column_stack([np.full_like(cy, -d), cy]), np.column_stack([np.zeros_like(cy), cy])),
        (np.column_stack([np.full_like(cy, w + d), cy]), np.column_stack([np.full_like(cy, w), cy])),
    ):
        uv = _plane_to_px(H, outside, camera)
        levels = _sample(grey, uv)
        levels[np.linalg.norm(uv - _plane_to_px(H, edge, camera), axis=1) < _MIN_EDGE_CLEARANCE_PX] = np.nan
        steps = np.abs(np.diff(levels))
        steps = steps[np.isfinite(steps)]
        if steps.size >= 2:
            worst = max(worst, float(np.mean(steps)))
    return worst


# --- pose -------------------------------------------------------------------------


def _residuals(
    cam_T_target: np.ndarray, obj: np.ndarray, corners: np.ndarray, camera: CameraModel
) -> np.ndarray:
    """Reprojection residuals, shape (2 N,), px: ``[du_0, dv_0, du_1, ...]``."""
    return (camera.project(apply_T(cam_T_target, obj)) - corners).ravel()


def _jacobian(
    cam_T_target: np.ndarray,
    obj: np.ndarray,
    corners: np.ndarray,
    camera: CameraModel,
    *,
    central: bool = True,
    at: np.ndarray | None = None,
) -> np.ndarray:
    """d residuals / d delta at 0 for ``cam_T_target @ exp_se3(delta)``, shape (2 N, 6).

    Central differences for the covariance; the iterations make do with
    forward differences from the residuals ``at`` the current pose, at half
    the cost.
    """
    J = np.empty((2 * len(obj), 6))
    for k in range(6):
        step = np.zeros(6)
        step[k] = _JACOBIAN_STEP
        plus = _residuals(cam_T_target @ exp_se3(step), obj, corners, camera)
        if central:
            minus = _residuals(cam_T_target @ exp_se3(-step), obj, corners, camera)
            J[:, k] = (plus - minus) / (2 * _JACOBIAN_STEP)
        else:
            J[:, k] = (plus - at) / _JACOBIAN_STEP
    return J


def _refine_pose(
    start: np.ndarray, obj: np.ndarray, corners: np.ndarray, camera: CameraModel
) -> tuple[float, np.ndarray] | None:
    """Gauss-Newton with step halving on the distorted-pixel reprojection error.

    Returns
    -------
    (cost, cam_T_target) or None
        Sum of squared residuals, px^2, and the pose; None if the pose puts a
        point behind the camera or the iteration breaks down.
    """
    T = start
    r = _residuals(T, obj, corners, camera)
    cost = float(r @ r)
    for _ in range(_GN_MAX_ITER):
        J = _jacobian(T, obj, corners, camera, central=False, at=r)
        step, *_ = np.linalg.lstsq(J, -r, rcond=None)
        for _halving in range(20):
            trial = T @ exp_se3(step)
            trial_r = _residuals(trial, obj, corners, camera)
            trial_cost = float(trial_r @ trial_r)
            if trial_cost <= cost:
                break
            step = step / 2
        else:
            break
        T, r, previous, cost = trial, trial_r, cost, trial_cost
        # 1e-10 rad or m moves a point by ~1e-7 px at f = 1000 px and 1 m: far below any noise.
        if np.max(np.abs(step)) < 1e-10 or previous - cost <= 1e-12 * previous:
            break
    if not np.isfinite(cost) or np.any(apply_T(T, obj)[:, 2] <= 0):
        return None
    return cost, T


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
    reason: str, corners_px: np.ndarray | None = None, point_ids: np.ndarray | None = None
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
    )
