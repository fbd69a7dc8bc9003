"""ArUco / AprilTag marker detection: ChArUco corners, single markers, ArUco grids, Kalibr AprilGrids.

Markers carry their ids, so the points come out already in the target frame
of ``board.py`` (no half-turn ambiguity). The detector is OpenCV's
``cv2.aruco.ArucoDetector`` with refined parameters (sub-pixel corner
refinement, full error correction), then ``refineDetectedMarkers`` with the
board, which recovers markers the first pass rejected (partly occluded,
broken border) from where the board says they must be. ChArUco corners are
interpolated from the markers by ``cv2.aruco.CharucoDetector`` and kept only
when enough markers support them (``DetectorConfig.min_markers``).

Capture tools often burn coloured overlays (marker outlines, ids, axes,
text) into the images they save. A printed board is black and white, so
pixels whose colour channels spread far apart are not the print: they are
masked and filled from their neighbourhood before detection
(``fill_colour_overlays``).

Numpy in, numpy out; OpenCV is imported inside the functions.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from handeye_cli.core.board import BoardSpec
from handeye_cli.errors import InputError

#: Keys of a ``--detector-config`` file besides ``cv2.aruco.DetectorParameters`` attribute names.
CONFIG_KEYS = (
    "aruco",
    "min_markers",
    "max_reproj_rms_px",
    "refine_markers",
    "overlay_min_spread",
    "overlay_max_fraction",
)


@dataclass(frozen=True, kw_only=True)
class DetectorConfig:
    """Marker detector settings; every field can be set from a ``--detector-config`` YAML file.

    The defaults come from the Doosan ChArUco recording
    (``../shared/real-data/doosan-charuco-eye-in-hand``, PROVENANCE.md):
    there OpenCV interpolates all 24 corners wrongly (11-41 mm, 4-17 deg off)
    from views with 2-3 markers and correctly from views with 4 or more; good
    views reproject at 0.30-1.02 px RMS; overlay pixels have a channel spread
    above 60 grey levels, the black-and-white print below it.
    """

    # cv2.aruco.DetectorParameters attributes to set, e.g. {"adaptiveThreshWinSizeMax": 53}.
    aruco: dict[str, Any] = field(default_factory=dict)
    min_markers: int = 4  # ChArUco: fewest markers its corners may be interpolated from
    max_reproj_rms_px: float = 2.0  # marker boards: a worse fit means misidentified points
    refine_markers: bool = True  # refineDetectedMarkers with the board
    overlay_min_spread: float = 60.0  # colour images: max - min channel above this is overlay, grey levels
    overlay_max_fraction: float = 0.2  # ... unless more of the image than this is (coloured light)


def detector_config_from_dict(d: Any, source: str = "detector config") -> DetectorConfig:
    """A ``DetectorConfig`` from a mapping: our keys, plus any ``DetectorParameters`` attribute.

    ``cv2.aruco.DetectorParameters`` attributes may be given at the top level
    or under ``aruco:``; anything else is an error naming the file and key.

    Raises
    ------
    InputError
        On unknown keys or values of the wrong type.
    """
    if d is None:
        return DetectorConfig()
    if not isinstance(d, dict):
        raise InputError(f"{source}: expected a mapping of detector settings")
    aruco_keys = _aruco_attributes()
    aruco = dict(d.get("aruco") or {})
    ours: dict[str, Any] = {}
    for key, value in d.items():
        if key == "aruco":
            continue
        if key in CONFIG_KEYS:
            ours[key] = value
        elif key in aruco_keys:
            aruco[key] = value
        else:
            raise InputError(
                f"{source}: unknown key {key!r} (known: {', '.join(CONFIG_KEYS[1:])}, or a "
                "cv2.aruco.DetectorParameters attribute such as adaptiveThreshWinSizeMax)"
            )
    for key, value in aruco.items():
        if key not in aruco_keys:
            raise InputError(f"{source}: aruco: {key!r} is not a cv2.aruco.DetectorParameters attribute")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InputError(f"{source}: aruco: {key} must be a number, got {value!r}")
    kinds = {f.name: f.type for f in fields(DetectorConfig)}
    for key, value in ours.items():
        want_bool = kinds[key] == "bool"
        if want_bool != isinstance(value, bool) or not isinstance(value, int | float):
            raise InputError(f"{source}: {key} must be {'true or false' if want_bool else 'a number'}")
    config = DetectorConfig(aruco=aruco, **ours)
    _parameters(config, None)  # OpenCV rejects out-of-range values here, with the file named
    return config


def _aruco_attributes() -> set[str]:
    import cv2

    params = cv2.aruco.DetectorParameters()
    return {k for k in dir(params) if not k.startswith("_") and not callable(getattr(params, k))}


def _parameters(config: DetectorConfig, board: BoardSpec | None) -> Any:
    """``cv2.aruco.DetectorParameters``: sub-pixel corners, full error correction, the board's border."""
    import cv2

    params = cv2.aruco.DetectorParameters()
    # Sub-pixel refinement puts marker corners on the edges' intersection (default: none, ~0.5 px
    # off); error correction at the dictionary's full capacity recovers markers whose bits an
    # overlay or glare damaged (the ids are checked against the board anyway).
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.errorCorrectionRate = 1.0
    if board is not None:
        params.markerBorderBits = board.border_bits
    for key, value in config.aruco.items():
        try:
            setattr(params, key, type(getattr(params, key))(value))
        except (cv2.error, TypeError, ValueError) as err:
            raise InputError(f"detector config: aruco: {key} = {value!r} rejected by OpenCV ({err})") from err
    return params


def fill_colour_overlays(img: np.ndarray, config: DetectorConfig) -> np.ndarray | None:
    """Grey image with coloured overlay pixels replaced by their neighbourhood's grey, or None.

    Parameters
    ----------
    img : ndarray of uint8, shape (H, W, 3) or (H, W, 4)
        Colour image (any channel order).

    Returns
    -------
    ndarray of uint8, shape (H, W), or None
        None when nothing is coloured, or too much is (``overlay_max_fraction``:
        coloured light, not an overlay), so the plain grey image stands. Else
        the grey image where each pixel of the (1-px dilated) overlay mask
        holds the Gaussian-weighted mean (sigma 2 px) of the unmasked pixels
        around it: thin lines and text vanish, marker bits and edges nearby stay.
    """
    import cv2

    img = np.asarray(img)
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] not in (3, 4):
        return None
    colour = np.ascontiguousarray(img[:, :, :3])
    channels = cv2.split(colour)
    hi = cv2.max(cv2.max(channels[0], channels[1]), channels[2])
    lo = cv2.min(cv2.min(channels[0], channels[1]), channels[2])
    mask: np.ndarray = (cv2.subtract(hi, lo) > config.overlay_min_spread).astype(np.uint8)
    fraction = float(mask.mean())
    if fraction == 0.0 or fraction > config.overlay_max_fraction:
        return None
    mask = cv2.dilate(mask, np.ones((3, 3), np.uint8))
    grey = cv2.cvtColor(colour, cv2.COLOR_BGR2GRAY).astype(np.float32)
    keep = (1 - mask).astype(np.float32)
    num = cv2.GaussianBlur(grey * keep, (0, 0), 2.0)
    den = cv2.GaussianBlur(keep, (0, 0), 2.0)
    filled = np.where(mask > 0, num / np.maximum(den, 1e-6), grey)
    return np.clip(np.rint(filled), 0, 255).astype(np.uint8)


def find_markers(
    grey: np.ndarray, board: BoardSpec, config: DetectorConfig, K: np.ndarray | None, dist: np.ndarray | None
) -> tuple[list[np.ndarray], np.ndarray]:
    """The board's markers in the image: corners (each (4, 2) px, OpenCV order) and dictionary ids (M,).

    Markers whose id is not on the board, or appears more than once (a
    second print in view), are dropped.
    """
    import cv2

    params = _parameters(config, board)
    detector = cv2.aruco.ArucoDetector(board.opencv_dictionary(), params)
    corners, ids, rejected = detector.detectMarkers(grey)
    if config.refine_markers and ids is not None and len(ids) and len(rejected):
        corners, ids, _, _ = detector.refineDetectedMarkers(
            grey, board.opencv_board(), corners, ids, rejected, K, dist
        )
    if ids is None or len(ids) == 0:
        return [], np.zeros(0, dtype=np.int64)
    ids = np.asarray(ids).reshape(-1).astype(np.int64)
    on_board = set(board.marker_ids().tolist())
    values, counts = np.unique(ids, return_counts=True)
    once = set(values[counts == 1].tolist())
    keep = [k for k, i in enumerate(ids) if i in on_board and i in once]
    return [np.asarray(corners[k], dtype=float).reshape(4, 2) for k in keep], ids[keep]


def marker_points(
    corners: list[np.ndarray], ids: np.ndarray, board: BoardSpec
) -> tuple[np.ndarray, np.ndarray]:
    """Marker corners as board points: (4 M, 2) px and point ids ``4 m + k`` (board.py), (4 M,)."""
    if not corners:
        return np.zeros((0, 2)), np.zeros(0, dtype=np.int64)
    m = ids - board.first_marker_id
    point_ids = (4 * m[:, None] + np.arange(4)[None, :]).reshape(-1)
    return np.concatenate(corners, axis=0), point_ids.astype(np.int64)


def find_charuco(
    grey: np.ndarray, board: BoardSpec, config: DetectorConfig, K: np.ndarray | None, dist: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray, int]:
    """ChArUco corners (N, 2) px and ids (N,), target frame, and how many markers they came from.

    The markers come from ``find_markers``; ``cv2.aruco.CharucoDetector``
    interpolates the corners between them (with the intrinsics, when given).
    The caller rejects the result when fewer than ``min_markers`` support it.
    """
    import cv2

    corners, ids = find_markers(grey, board, config, K, dist)
    if not corners:
        return np.zeros((0, 2)), np.zeros(0, dtype=np.int64), 0
    charuco_params = cv2.aruco.CharucoParameters()
    if K is not None:
        charuco_params.cameraMatrix = np.asarray(K, dtype=float)
        charuco_params.distCoeffs = np.asarray(dist, dtype=float)
    detector = cv2.aruco.CharucoDetector(
        board.opencv_charuco_board(), charuco_params, _parameters(config, board)
    )
    marker_corners = [c.reshape(1, 4, 2).astype(np.float32) for c in corners]
    ch_corners, ch_ids, _, _ = detector.detectBoard(
        grey, markerCorners=marker_corners, markerIds=ids.reshape(-1, 1).astype(np.int32)
    )
    if ch_ids is None or len(ch_ids) == 0:
        return np.zeros((0, 2)), np.zeros(0, dtype=np.int64), len(ids)
    return ch_corners.reshape(-1, 2).astype(float), ch_ids.reshape(-1).astype(np.int64), len(ids)
