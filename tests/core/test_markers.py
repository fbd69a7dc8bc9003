"""Marker boards (single ArUco/AprilTag markers, ArUco grids, Kalibr AprilGrids) and robust ChArUco.

Ground truth from rendered boards (pose error vs truth, corner error vs projected truth); overlays
burned in as a capture tool does; the Doosan real session (../shared, skipped when absent).
"""

from __future__ import annotations

import glob

import cv2
import numpy as np
import pytest

from handeye_cli.core.board import BoardSpec, aprilgrid_kalibr_T_target
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.detect import detect_board
from handeye_cli.core.markers import DetectorConfig, detector_config_from_dict, fill_colour_overlays
from handeye_cli.core.render import render_view
from handeye_cli.core.se3 import (
    Rx,
    Ry,
    Rz,
    apply_T,
    make_T,
    matrix_from_rotvec,
    rotation_distance,
    translation_distance,
)
from handeye_cli.errors import InputError
from tests import real_data
from tests.cameras import PINHOLE as CAMERA

GRID = BoardSpec(
    type="aruco_grid", squares_x=5, squares_y=4, square_mm=45, marker_mm=36, dictionary="DICT_6X6_250"
)
APRILGRID = BoardSpec.from_dict(
    {"target_type": "aprilgrid", "tagCols": 6, "tagRows": 5, "tagSize": 0.03, "tagSpacing": 0.3}
)
MARKER = BoardSpec.from_dict(
    {"type": "aruco_marker", "marker_mm": 120, "dictionary": "DICT_APRILTAG_36h11", "first_marker_id": 7}
)
CHARUCO = BoardSpec(
    type="charuco", squares_x=7, squares_y=5, square_mm=40, marker_mm=30, dictionary="DICT_5X5_100"
)


def look_at(board: BoardSpec, R: np.ndarray, centre: list[float]) -> np.ndarray:
    x0, y0, x1, y1 = board.plate_extent_m()
    middle = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
    return make_T(R, np.asarray(centre) - R @ middle)


def errors(T: np.ndarray, det, board: BoardSpec) -> tuple[float, float, float]:
    """(translation mm, rotation deg, worst corner px) against the truth."""
    truth_px = CAMERA.project(apply_T(T, board.object_points()[det.point_ids]))
    return (
        1000 * float(translation_distance(T, det.cam_T_target)),
        float(np.degrees(rotation_distance(T[:3, :3], det.cam_T_target[:3, :3]))),
        float(np.linalg.norm(det.corners_px - truth_px, axis=1).max()),
    )


# --- board specs ---------------------------------------------------------------------


def test_kalibr_aprilgrid_keys_and_frame() -> None:
    assert APRILGRID.type == "aprilgrid" and (APRILGRID.squares_x, APRILGRID.squares_y) == (6, 5)
    assert APRILGRID.marker_mm == pytest.approx(30.0) and APRILGRID.square_mm == pytest.approx(39.0)
    assert APRILGRID.dictionary == "DICT_APRILTAG_36h11" and APRILGRID.marker_border_bits == 2
    # Kalibr: tag 0 is the bottom-left one, its bottom-left corner the origin, y up, z out of the print.
    kalibr = apply_T(aprilgrid_kalibr_T_target(APRILGRID), APRILGRID.object_points())
    L = 0.030
    np.testing.assert_allclose(kalibr[3], [0, 0, 0], atol=1e-12)  # tag 0, OpenCV corner 3 (bottom-left)
    np.testing.assert_allclose(kalibr[1], [L, L, 0], atol=1e-12)  # tag 0, top-right
    np.testing.assert_allclose(kalibr[4 * 7 + 3], [0.039, 0.039, 0], atol=1e-12)  # tag 7: column 1, row 1
    R = aprilgrid_kalibr_T_target(APRILGRID)[:3, :3]
    assert np.linalg.det(R) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            {
                "type": "aruco_grid",
                "squares_x": 3,
                "squares_y": 2,
                "square_mm": 40,
                "marker_mm": 40,
                "dictionary": "DICT_4X4_50",
            },
            "smaller than the pitch",
        ),
        (
            {
                "type": "aruco_grid",
                "squares_x": 10,
                "squares_y": 10,
                "square_mm": 40,
                "marker_mm": 30,
                "dictionary": "DICT_4X4_50",
            },
            "do not fit DICT_4X4_50",
        ),
        ({"type": "aruco_marker", "marker_mm": 50}, "dictionary is required"),
        ({"target_type": "aprilgrid", "tagCols": 6, "tagRows": 5, "tagSize": 0.03}, "missing 'tagSpacing'"),
        ({"target_type": "checkerboard", "targetCols": 6}, "is not supported"),
    ],
)
def test_invalid_marker_boards_refused(spec: dict, message: str) -> None:
    with pytest.raises(InputError, match=message):
        BoardSpec.from_dict(spec)


def test_grid_points_match_opencv_gridboard() -> None:
    cv_board = cv2.aruco.GridBoard(
        (5, 4), 0.036, 0.009, cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_6X6_250)
    )
    np.testing.assert_allclose(
        np.asarray(cv_board.getObjPoints(), dtype=float).reshape(-1, 3), GRID.object_points(), atol=1e-7
    )
    assert GRID.to_dict()["type"] == "aruco_grid" and "marker_border_bits" not in GRID.to_dict()


@pytest.mark.parametrize("board", [GRID, APRILGRID, MARKER], ids=["grid", "aprilgrid", "marker"])
def test_printed_markers_are_where_the_target_frame_says(board: BoardSpec) -> None:
    # OpenCV, as oracle, reads the texture: every marker with its id at its object points
    texture, texture_T = board.render_texture(6.0)
    params = cv2.aruco.DetectorParameters()
    params.markerBorderBits = board.marker_border_bits
    corners, ids, _ = cv2.aruco.ArucoDetector(board.opencv_dictionary(), params).detectMarkers(texture)
    assert ids is not None and sorted(ids.ravel()) == sorted(board.marker_ids())
    xy1 = np.column_stack([board.object_points()[:, :2], np.ones(len(board.point_ids()))])
    expected = (xy1 @ texture_T.T)[:, :2].reshape(-1, 4, 2)
    for c, i in zip(corners, ids.ravel(), strict=True):
        m = i - board.first_marker_id
        # OpenCV's corners sit on the outer pixel boundary of the black border: within a pixel
        assert np.abs(c.reshape(4, 2) - expected[m]).max() < 2.0


# --- detection on ground truth ------------------------------------------------------------


@pytest.mark.parametrize(
    ("board", "max_mm", "max_deg", "max_px"),
    [
        # measured over these views: 0.23 mm / 0.07 deg / 0.30 px; 0.03 mm / 0.02 deg / 0.12 px;
        # 0.54 mm / 0.11 deg / 0.14 px
        (GRID, 0.5, 0.15, 0.5),
        (APRILGRID, 0.2, 0.1, 0.3),
        (MARKER, 1.0, 0.25, 0.4),
    ],
    ids=["grid", "aprilgrid", "marker"],
)
def test_marker_boards_give_the_true_pose(
    board: BoardSpec, max_mm: float, max_deg: float, max_px: float
) -> None:
    texture = board.render_texture(4.0)
    rng = np.random.default_rng(0)
    for yaw in (0.0, 2.0, 4.0):
        T = look_at(board, Rz(yaw) @ Rx(0.3) @ Ry(0.15), [0.01, -0.01, 0.5])
        det = detect_board(render_view(CAMERA, T, board, *texture, rng=rng), board, CAMERA)
        assert det.ok, det.reason
        assert det.point_ids.size == len(board.point_ids())
        mm, deg, px = errors(T, det, board)
        assert mm < max_mm and deg < max_deg and px < max_px, (yaw, mm, deg, px)


def _burn_in_overlays(grey: np.ndarray, board: BoardSpec, T: np.ndarray) -> np.ndarray:
    """What a capture tool draws before saving: coloured marker outlines, ids, axes and a status line."""
    img = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    quads = CAMERA.project(apply_T(T, _marker_object_corners(board))).reshape(-1, 4, 2)
    for k, q in enumerate(quads):
        cv2.polylines(img, [np.round(q).astype(np.int32)], True, (0, 255, 0), 2)
        cv2.putText(
            img,
            f"id={k}",
            tuple(np.round(q.mean(axis=0)).astype(int)),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.5,
            (0, 0, 255),
            2,
        )
    origin = CAMERA.project(apply_T(T, np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]])))
    o = tuple(np.round(origin[0]).astype(int))
    cv2.line(img, o, tuple(np.round(origin[1]).astype(int)), (0, 0, 255), 3)
    cv2.line(img, o, tuple(np.round(origin[2]).astype(int)), (0, 255, 0), 3)
    cv2.putText(img, "ChArUco Pose OK (24 corners)", (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (255, 0, 0), 2)
    return img


def _marker_object_corners(board: BoardSpec) -> np.ndarray:
    return np.concatenate([np.asarray(c, dtype=float) for c in board.opencv_charuco_board().getObjPoints()])


def test_charuco_with_burned_in_overlays_is_found_and_accurate() -> None:
    T = look_at(CHARUCO, Rz(0.4) @ Rx(0.35) @ Ry(-0.2), [0.0, 0.0, 0.5])
    grey = render_view(CAMERA, T, CHARUCO, *CHARUCO.render_texture(4.0), rng=np.random.default_rng(1))
    img = _burn_in_overlays(grey, CHARUCO, T)
    det = detect_board(img, CHARUCO, CAMERA)
    assert det.ok, (det.reason, det.detail)
    mm, deg, px = errors(T, det, CHARUCO)
    # Measured: 15 of 24 corners, 2.75 mm / 0.74 deg / 2.0 px (text across 4 corners); the clean
    # render gives 0.05 mm. OpenCV's stock CharucoDetector finds 8 corners from 9 markers here.
    assert det.point_ids.size >= 12
    assert mm < 3.5 and deg < 1.0 and px < 2.5, (mm, deg, px)
    stock = cv2.aruco.CharucoDetector(CHARUCO.opencv_charuco_board()).detectBoard(
        cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    )[1]
    assert stock is None or len(stock) < det.point_ids.size
    filled = fill_colour_overlays(img, DetectorConfig())
    assert filled is not None
    # the fill brings the image back near the clean render wherever the overlay was
    mask = np.ptp(img.astype(int), axis=2) > 60
    assert np.median(np.abs(filled[mask].astype(int) - grey[mask])) < np.median(
        np.abs(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)[mask].astype(int) - grey[mask])
    )


def test_grey_and_uniformly_tinted_images_are_not_filled() -> None:
    grey = np.random.default_rng(0).integers(0, 256, (48, 64), dtype=np.uint8)
    assert fill_colour_overlays(grey, DetectorConfig()) is None
    assert fill_colour_overlays(cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR), DetectorConfig()) is None
    tinted = np.dstack([grey // 4, grey, grey // 4])  # coloured light over everything: not an overlay
    assert fill_colour_overlays(tinted, DetectorConfig()) is None


def test_charuco_corners_from_too_few_markers_are_refused() -> None:
    # Two markers in view: OpenCV still interpolates corners, which the Doosan set shows go 11-41 mm
    # wrong; the detection must say so, not give a pose.
    T = look_at(CHARUCO, Rz(0.3) @ Rx(0.3), [0.0, 0.0, 0.5])
    grey = render_view(CAMERA, T, CHARUCO, *CHARUCO.render_texture(4.0), rng=np.random.default_rng(2))
    quads = CAMERA.project(apply_T(T, _marker_object_corners(CHARUCO))).reshape(-1, 4, 2)
    keep = np.zeros(grey.shape, dtype=bool)
    for q in quads[[7, 8]]:  # two neighbouring markers in the middle row
        lo, hi = np.floor(q.min(axis=0)).astype(int) - 25, np.ceil(q.max(axis=0)).astype(int) + 25
        keep[lo[1] : hi[1], lo[0] : hi[0]] = True
    occluded = np.where(keep, grey, 90).astype(np.uint8)
    det = detect_board(occluded, CHARUCO, CAMERA)
    assert not det.ok and det.reason in ("too_few_markers", "too_few_corners", "board_not_found"), det.reason
    loose = detect_board(occluded, CHARUCO, CAMERA, DetectorConfig(min_markers=1))
    assert det.reason != "too_few_markers" or not loose.ok or loose.point_ids.size > 0


def test_partly_occluded_grid_keeps_the_visible_markers() -> None:
    T = look_at(GRID, Rz(-0.5) @ Rx(0.3), [0.0, 0.0, 0.5])
    grey = render_view(CAMERA, T, GRID, *GRID.render_texture(4.0), rng=np.random.default_rng(3))
    occluded = grey.copy()
    occluded[:, :250] = 60  # a dark arm over the left of the view
    det = detect_board(occluded, GRID, CAMERA)
    assert det.ok
    assert 4 <= det.point_ids.size // 4 < 20  # only some markers
    mm, deg, px = errors(T, det, GRID)
    # measured 0.29 mm / 0.20 deg / 1.7 px (corners at the occluder's edge keep their quad's corner)
    assert mm < 1.0 and deg < 0.3 and px < 2.5, (mm, deg, px)


# --- --detector-config ---------------------------------------------------------------------


def test_detector_config_reads_our_keys_and_opencv_parameters() -> None:
    cfg = detector_config_from_dict(
        {"min_markers": 3, "adaptiveThreshWinSizeMax": 53, "aruco": {"minMarkerPerimeterRate": 0.02}},
        "d.yaml",
    )
    assert cfg.min_markers == 3
    assert cfg.aruco == {"minMarkerPerimeterRate": 0.02, "adaptiveThreshWinSizeMax": 53}
    assert detector_config_from_dict(None) == DetectorConfig()
    with pytest.raises(InputError, match=r"d.yaml: unknown key 'adaptive_window'"):
        detector_config_from_dict({"adaptive_window": 3}, "d.yaml")
    with pytest.raises(InputError, match="d.yaml: refine_markers must be true or false"):
        detector_config_from_dict({"refine_markers": 1}, "d.yaml")
    with pytest.raises(InputError, match="d.yaml: aruco: 'nonsense' is not"):
        detector_config_from_dict({"aruco": {"nonsense": 1}}, "d.yaml")


def test_detector_config_changes_the_detection() -> None:
    # the settings reach OpenCV: a perimeter floor above the markers' size finds none
    T = look_at(GRID, Rz(0.2) @ Rx(0.2), [0.0, 0.0, 0.5])
    grey = render_view(CAMERA, T, GRID, *GRID.render_texture(4.0), rng=np.random.default_rng(4))
    assert detect_board(grey, GRID, CAMERA).ok
    cfg = detector_config_from_dict({"minMarkerPerimeterRate": 2.0})
    assert detect_board(grey, GRID, CAMERA, cfg).reason == "board_not_found"


# --- real data --------------------------------------------------------------------------------


def test_doosan_charuco_with_burned_in_overlays_matches_the_authors_poses() -> None:
    """Doosan A0509 session (MIT, ../shared): 29 colour images with overlays burned in by the capture tool.

    The author's poses (boardpose_NNN.npz) were estimated live from the clean frames. Measured with
    the defaults: 19 of 29 frames found (the default CharucoDetector found 1), median 0.37 mm /
    0.25 deg, worst 2.74 mm (img_007) / 1.42 deg (img_007); PROVENANCE's careful pipeline (inpainting)
    found 18 of these 29, median 0.38 mm / 0.24 deg.
    """
    folder = real_data.require("doosan-charuco-eye-in-hand")
    cal = np.load(folder / "camera_intrinsics.npz")
    camera = CameraModel(
        camera_id="cam0",
        width_px=1280,
        height_px=720,
        K=cal["cameraMatrix"],
        dist=cal["distCoeffs"].ravel(),
        distortion_model="plumb_bob",
    )
    board = BoardSpec(
        type="charuco", squares_x=7, squares_y=5, square_mm=30, marker_mm=22, dictionary="DICT_4X4_50"
    )
    errs = []
    for path in sorted(glob.glob(str(folder / "images" / "img_*.png"))):
        det = detect_board(cv2.imread(path), board, camera)
        if not det.ok:
            assert det.reason in ("board_not_found", "too_few_corners", "too_few_markers"), det.reason
            continue
        ref = np.load(folder / "poses" / f"boardpose_{path[-7:-4]}.npz")
        T = make_T(matrix_from_rotvec(ref["rvec"].ravel()), ref["tvec"].ravel())
        errs.append(
            (
                1000 * translation_distance(T, det.cam_T_target),
                np.degrees(rotation_distance(T[:3, :3], det.cam_T_target[:3, :3])),
            )
        )
    errs = np.array(errs)
    assert len(errs) >= 17, len(errs)
    assert np.all(errs[:, 0] < 3.5) and np.all(errs[:, 1] < 1.8), errs.max(axis=0)
    median = np.median(errs, axis=0)
    assert median[0] < 0.5 and median[1] < 0.35, median
