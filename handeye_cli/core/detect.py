"""Board detection in one image (docs/boards.md).

``detect_board`` finds the board's points with OpenCV, re-indexes them to the
target frame of ``board.py`` (point id ``k`` is always
``board.object_points()[k]``, whatever corner the detector started from;
``reindex.py``), and estimates ``cam_T_target`` with its covariance
(``pnp.py``). Marker boards (ChArUco, ArUco / AprilTag markers and grids,
Kalibr AprilGrids) go through ``markers.py``. For a board symmetric under a
half turn the image cannot tell two corners apart; the detection says so
(``Detection.half_turn_ambiguous``) and ``symmetry.py`` decides over the
session.

Numpy in, numpy out, no file I/O; OpenCV is imported inside the functions so
that the CLI starts fast. Pixel coordinates are in the distorted image with
pixel centres at integers (``camera.py``); metres and radians.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from handeye_cli.core.board import MARKER_BOARDS, BoardSpec
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.markers import (
    DetectorConfig,
    fill_colour_overlays,
    find_charuco,
    find_markers,
    marker_points,
)
from handeye_cli.core.pnp import (  # noqa: F401  (re-exported: the names other modules import from here)
    MIN_CORNERS,
    REASONS,
    Detection,
    _failed,
    pose_from_corners,
    triangulate_board,
)
from handeye_cli.core.reindex import _grid_symmetries, _reindex_grid  # noqa: F401  (re-exported)
from handeye_cli.core.se3 import apply_T
from handeye_cli.core.symmetry import canonical_reading
from handeye_cli.errors import InputError

#: Percentiles mapped to black and white when stretching images deeper than 8 bit.
STRETCH_PERCENTILES = (0.5, 99.5)
# cornerSubPix may move a detector's chessboard corner at most this far, px.
_MAX_SUBPIX_SHIFT_PX = 1.0
# Images whose shorter side has at least this many pixels go to the classic finder at half size
# first: boards there still span enough pixels (a 1280x960 view of a 7x6-corner board from 0.7 m:
# squares of ~20 px at half size) and the finder is 3x faster.
_HALF_RES_MIN_SIDE_PX = 960
# A classic-finder grid one of whose PnP residuals exceeds this many times the RMS is checked
# against SB's (``_classic_is_poor``). Measured largest / RMS residual of correct grids: 1.87-2.46
# on the 8 ViSP images, 1.77-2.38 on 50 simulated 1280x960 views (bench/bench_detect.py's); for
# Gaussian corner noise over ~50 corners the expected largest is ~2.8 x RMS.
_MAX_RESIDUAL_OVER_RMS = 4.0


def normalise_image(img: np.ndarray, *, channel_order: str = "bgr") -> np.ndarray:
    """Grey 8-bit image for the detectors (docs/recordings.md#images: IR needs a stretch).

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
    grey: np.ndarray = np.rint(stretched).astype(np.uint8)
    return grey


def detect_board(
    img: np.ndarray, board: BoardSpec, camera: CameraModel, config: DetectorConfig | None = None
) -> Detection:
    """Find the board, re-index its points to the target frame and estimate ``cam_T_target``.

    Chessboards go through ``cv2.findChessboardCorners`` (then the
    sector-based ``findChessboardCornersSB``, plain, with ACCURACY, then
    exhaustive, while a grid fails the checks below or the classic one
    looks poor: ``_detect_chessboard``) and ``cv2.cornerSubPix``; the square colours fix the origin
    corner and the white margin must show around the grid
    (``reindex.reindex_grid``). Asymmetric circle grids go through
    ``cv2.findCirclesGrid``, where the side the camera sees fixes the order.
    ChArUco and marker boards go through ``markers.py`` (refined marker
    detection, coloured overlays filled first; partial views allowed, the
    markers carry the ids). The pose is ``pose_from_corners``. A
    half-turn-symmetric board gets ``canonical_reading`` and
    ``half_turn_ambiguous`` set: ``symmetry.resolve_half_turn`` decides over
    the session. ``Detection.finder`` says which detector found the points.

    Parameters
    ----------
    img : ndarray
        The image, anything ``normalise_image`` takes, shape
        ``(camera.height_px, camera.width_px[, C])``; colour (BGR) lets the
        marker detectors remove coloured overlays.
    board : BoardSpec
        The printed board; defines the target frame.
    camera : CameraModel
        Intrinsics of the camera that took ``img``.
    config : DetectorConfig or None
        Marker detector settings (``--detector-config``); default ``DetectorConfig()``.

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
    if board.type == "charuco" or board.type in MARKER_BOARDS:
        return _detect_markers(img, grey, board, camera, config or DetectorConfig())
    if board.type == "chessboard":
        return _detect_chessboard(grey, board, camera)
    corners: np.ndarray | None = None
    reason: str | None = "board_not_found"
    for corners in _find_circles(grey, board):
        ids, reason = _reindex_grid(grey, corners, board, camera)
        if reason is None:
            break
    if corners is None:  # no grid found at all
        return _failed("board_not_found")
    if reason is not None:
        return _failed(reason, corners, board.point_ids())
    return _grid_pose(corners, ids, board, camera, "circles")


def _grid_pose(
    corners: np.ndarray,
    ids: np.ndarray,
    board: BoardSpec,
    camera: CameraModel,
    finder: str,
    rays: np.ndarray | None = None,
) -> Detection:
    """The pose of a re-indexed full grid, with the finder recorded (and the half-turn reading marked).

    ``rays``: ``camera.pixel_rays`` of ``corners`` (rows as given), if the caller has them.
    """
    order = np.argsort(ids)
    det = pose_from_corners(
        corners[order], ids[order], board, camera, rays=None if rays is None else rays[order]
    )
    det = replace(det, finder=finder)
    if board.half_turn_symmetric and det.ok:
        det = replace(canonical_reading(det, board), half_turn_ambiguous=True)
    return det


def _detect_chessboard(grey: np.ndarray, board: BoardSpec, camera: CameraModel) -> Detection:
    """Classic finder first; the sector-based one where it fails or its result looks poor.

    Detectors sometimes return a wrong grid (SB can read the board transposed, with a row of
    corners invented in the margin); the re-indexing checks catch that, and the next, slower
    detector gets its turn. A classic grid that passes them but looks poor (``_classic_is_poor``)
    is kept only if no SB grid reprojects better.
    """
    failure: tuple[str, np.ndarray | None] = ("board_not_found", None)
    doubtful: Detection | None = None
    for grid in _find_chessboard(grey, board):
        # the rays once, for the re-indexing and the pose (the lens's inversion is iterative)
        rays = camera.pixel_rays(grid.corners_px[:, 0], grid.corners_px[:, 1])
        ids, reason = _reindex_grid(grey, grid.corners_px, board, camera, rays)
        if reason is not None:
            if failure[1] is None:
                failure = (reason, grid.corners_px)
            continue
        det = _grid_pose(grid.corners_px, ids, board, camera, grid.finder, rays)
        if grid.finder == "classic" and det.ok and _classic_is_poor(det, grid.n_astray, board, camera):
            doubtful = det
            continue
        if doubtful is not None and (not det.ok or _rms(doubtful) <= _rms(det)):
            return doubtful
        return det
    if doubtful is not None:
        return doubtful
    reason, corners = failure
    return _failed(reason) if corners is None else _failed(reason, corners, board.point_ids())


def _rms(det: Detection) -> float:
    """The reprojection RMS, px, of a detection with a pose."""
    assert det.reproj_rms_px is not None, "a detection with a pose has its RMS"
    return det.reproj_rms_px


def _pose(det: Detection) -> np.ndarray:
    """``cam_T_target`` of a detection with a pose."""
    assert det.cam_T_target is not None, "an ok detection has its pose"
    return det.cam_T_target


def _classic_is_poor(det: Detection, n_astray: int, board: BoardSpec, camera: CameraModel) -> bool:
    """Whether a classic-finder grid should be checked against SB's.

    Poor when ``cv2.cornerSubPix`` did not confirm every corner within
    ``_MAX_SUBPIX_SHIFT_PX`` of where the finder put it (``n_astray``: blur,
    glare; SB fits its corners differently), or when one corner's PnP
    residual stands out from the others by more than
    ``_MAX_RESIDUAL_OVER_RMS`` (a corner snapped to the wrong place).
    """
    if n_astray:
        return True
    predicted = camera.project(apply_T(_pose(det), board.object_points()[det.point_ids]))
    worst = float(np.max(np.linalg.norm(predicted - det.corners_px, axis=1)))
    return worst > _MAX_RESIDUAL_OVER_RMS * _rms(det)


def _detect_markers(
    img: np.ndarray, grey: np.ndarray, board: BoardSpec, camera: CameraModel, config: DetectorConfig
) -> Detection:
    """ChArUco or marker-board detection (``markers.py``), with its acceptance checks."""
    filled = fill_colour_overlays(np.asarray(img), config)
    if filled is not None:
        grey = filled
    # OpenCV's marker functions know plumb_bob-style coefficients only; fisheye views go without.
    K, dist = (None, None) if camera.distortion_model == "equidistant" else (camera.K, camera.dist)
    if board.type == "charuco":
        corners, ids, n_markers = find_charuco(grey, board, config, K, dist)
        if ids.size == 0:
            return _failed("board_not_found", detail=f"{n_markers} markers of the board, no corners")
        if n_markers < config.min_markers:
            return _failed(
                "too_few_markers",
                corners,
                ids,
                detail=f"{ids.size} corners interpolated from {n_markers} markers; need {config.min_markers} "
                "(min_markers in --detector-config)",
            )
    else:
        marker_corners, marker_ids = find_markers(grey, board, config, K, dist)
        if marker_ids.size == 0:
            return _failed("board_not_found")
        corners, ids = marker_points(marker_corners, marker_ids, board)
    order = np.argsort(ids)
    det = replace(pose_from_corners(corners[order], ids[order], board, camera), finder="aruco")
    if det.ok and board.type in MARKER_BOARDS:
        det = _refine_marker_corners(grey, det, board, camera)
    if det.ok and _rms(det) > config.max_reproj_rms_px:
        return _failed(
            "reprojection_too_large",
            det.corners_px,
            det.point_ids,
            detail=f"reprojection RMS {_rms(det):.2f} px > {config.max_reproj_rms_px:g} px "
            "(max_reproj_rms_px in --detector-config)",
        )
    return det


def _refine_marker_corners(
    grey: np.ndarray, det: Detection, board: BoardSpec, camera: CameraModel
) -> Detection:
    """Marker corners re-found from the board pose, then the pose again.

    A marker's own quad is cut at its corners wherever black touches it
    (Kalibr's corner squares, which make every AprilGrid corner an
    X-junction; a neighbour's border under blur): its corners sit up to a few
    pixels inside, around its centre. One pose over all markers averages
    that out, so the corners it projects start ``cv2.cornerSubPix`` within a
    fraction of a pixel; the window is an eighth of the shortest projected
    marker side (one corner's edges only). A corner that moves further than
    its window keeps the projected position.
    """
    import cv2

    obj = board.object_points()[det.point_ids]
    predicted = camera.project(apply_T(_pose(det), obj))
    quads = predicted.reshape(-1, 4, 2)
    side = float(np.min(np.linalg.norm(quads - np.roll(quads, 1, axis=1), axis=-1)))
    half = max(2, min(15, int(side / 8)))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 40, 1e-3)
    start = predicted.astype(np.float32).reshape(-1, 1, 2)
    refined = cv2.cornerSubPix(grey, start.copy(), (half, half), (-1, -1), criteria).reshape(-1, 2)
    astray = ~np.all(np.isfinite(refined), axis=1) | (np.linalg.norm(refined - predicted, axis=1) > half)
    refined = np.where(astray[:, None], predicted, refined).astype(float)
    better = replace(pose_from_corners(refined, det.point_ids, board, camera), finder=det.finder)
    return better if better.ok else det


# --- detectors -----------------------------------------------------------------


class Grid(NamedTuple):
    """A chessboard grid from one finder: corners refined by ``cv2.cornerSubPix``."""

    corners_px: np.ndarray  # (N, 2) in the finder's order, px
    finder: str  # "classic" or "sb" (FINDERS)
    n_astray: int  # corners cornerSubPix moved further than _MAX_SUBPIX_SHIFT_PX (left as found)


def _find_chessboard(grey: np.ndarray, board: BoardSpec) -> Iterator[Grid]:
    """Inner-corner grids in the detector's order, from ever slower detectors.

    First the classic detector (``findChessboardCorners``: a tenth of SB's
    CPU on 1280x960), then the sector-based one (``findChessboardCornersSB``),
    plain, with ACCURACY, then exhaustive, which find boards the classic one
    misses (blur) and read some views it gets wrong. SB corners are biased
    towards the board centre by a few hundredths of a pixel (0.6 mm mean,
    1.7 mm worst depth error over twelve rendered views at 0.4-0.8 m), so
    every grid goes through ``cv2.cornerSubPix`` (0.05 mm mean, 0.13 mm
    worst); from the classic finder's start or SB's it converges to the same
    corners (measured on the ViSP images: within 0.002 px).
    """
    import cv2

    pattern = (board.squares_x - 1, board.squares_y - 1)
    # No FAST_CHECK: on an image with a board it triples the classic finder's time (measured,
    # 1280x960: 22 ms instead of 7 ms CPU); on one without, SB runs after it anyway.
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    # Large images: the finder on the half-resolution image (a third of its time at 1280x960),
    # the corners refined at full resolution, where a start within a fraction of a half-size
    # pixel converges to the same corners; at full resolution if that finds nothing.
    scales = (2, 1) if min(grey.shape) >= _HALF_RES_MIN_SIDE_PX else (1,)
    for scale in scales:
        small = grey if scale == 1 else cv2.pyrDown(grey)
        found, corners = cv2.findChessboardCorners(small, pattern, flags=flags)
        if found:
            # pyrDown's pixel k is a Gaussian average centred on full-size pixel 2k
            start = corners.reshape(-1, 2) * scale
            refined, n_astray = _refine_corners(
                grey, start, pattern, max_shift_px=_MAX_SUBPIX_SHIFT_PX * scale
            )
            yield Grid(refined, "classic", n_astray)
            break
    # plain SB first (5x faster than with ACCURACY on 1920x1080; cornerSubPix refines it anyway),
    # then with ACCURACY, which finds boards the plain pass misses, then exhaustive
    for flags in (
        cv2.CALIB_CB_NORMALIZE_IMAGE,
        cv2.CALIB_CB_ACCURACY | cv2.CALIB_CB_NORMALIZE_IMAGE,
        cv2.CALIB_CB_ACCURACY | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE,
    ):
        found, corners = cv2.findChessboardCornersSB(grey, pattern, flags=flags)
        if found:
            refined, n_astray = _refine_corners(grey, corners.reshape(-1, 2), pattern)
            yield Grid(refined, "sb", n_astray)


def _refine_corners(
    grey: np.ndarray,
    corners: np.ndarray,
    pattern: tuple[int, int],
    max_shift_px: float = _MAX_SUBPIX_SHIFT_PX,
) -> tuple[np.ndarray, int]:
    """``cv2.cornerSubPix`` on a detected grid (N, 2) of ``pattern`` (columns, rows) corners, px.

    Returns the refined corners (N, 2), px, and how many stayed where the
    detector put them because the refinement wandered off.
    """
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
    astray = np.linalg.norm(refined - corners, axis=1) > max_shift_px
    refined[astray] = corners[astray]
    return refined.astype(float), int(np.count_nonzero(astray))


def _find_circles(grey: np.ndarray, board: BoardSpec) -> Iterator[np.ndarray]:
    """Asymmetric-grid circle centres in the detector's order, shape (N, 2), px: plain, then clustering."""
    import cv2

    params = cv2.SimpleBlobDetector_Params()  # type: ignore[attr-defined]  # not in the stubs
    # OpenCV's default caps blobs at 5000 px^2, which a close board exceeds; a circle
    # covers ~10% of its grid cell, so one cell of the image bounds it.
    params.maxArea = grey.size / (board.squares_x * board.squares_y)
    params.minArea = 8.0
    params.minDistBetweenBlobs = 3.0
    blobs = cv2.SimpleBlobDetector_create(params)  # type: ignore[attr-defined]
    pattern = (board.squares_x, board.squares_y)
    for flags in (cv2.CALIB_CB_ASYMMETRIC_GRID, cv2.CALIB_CB_ASYMMETRIC_GRID | cv2.CALIB_CB_CLUSTERING):
        found, centres = cv2.findCirclesGrid(grey, pattern, flags=flags, blobDetector=blobs)
        if found:
            yield centres.reshape(-1, 2).astype(float)
