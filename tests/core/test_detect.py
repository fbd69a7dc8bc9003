"""detect: rendered boards give the true pose in the target frame, at any yaw; the covariance is honest."""

from __future__ import annotations

import subprocess
import sys

import cv2
import numpy as np
import pytest

from handeye_cli.core import detect
from handeye_cli.core.board import BoardSpec
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.detect import (
    Detection,
    detect_board,
    normalise_image,
    pose_from_corners,
    triangulate_board,
)
from handeye_cli.core.render import render_view, visible_points
from handeye_cli.core.se3 import (
    Rx,
    Ry,
    Rz,
    apply_T,
    invert_T,
    log_se3,
    make_T,
    matrix_from_rotvec,
    rotation_distance,
    translation_distance,
)
from handeye_cli.errors import InputError, UnsolvableError
from tests.cameras import FISHEYE, PINHOLE

CHESSBOARD = BoardSpec(type="chessboard", squares_x=8, squares_y=7, square_mm=25)
CHARUCO = BoardSpec(
    type="charuco", squares_x=7, squares_y=5, square_mm=40, marker_mm=30, dictionary="DICT_5X5_100"
)
CIRCLES = BoardSpec(type="circles_asymmetric", squares_x=4, squares_y=11, square_mm=20)
BOARDS = {"chessboard": CHESSBOARD, "charuco": CHARUCO, "circles_asymmetric": CIRCLES}

# Clean 640x480 renders at 0.4-0.5 m (a pixel is ~0.8 mm on the board); the worst cases measured
# over these tests are 0.16 mm and 0.04 deg (ChArUco in the yaw sweep).
MAX_TRANS_ERR_MM = 0.5
MAX_ROT_ERR_DEG = 0.1


@pytest.fixture(scope="module")
def textures() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    return {name: board.render_texture(4.0) for name, board in BOARDS.items()}


def look_at_board(board: BoardSpec, R: np.ndarray, centre_in_cam: list[float]) -> np.ndarray:
    """cam_T_target that puts the middle of the plate at ``centre_in_cam`` with rotation R."""
    xmin, ymin, xmax, ymax = board.plate_extent_m()
    middle = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2, 0.0])
    return make_T(R, np.asarray(centre_in_cam) - R @ middle)


def projected(camera: CameraModel, cam_T_target: np.ndarray, board: BoardSpec) -> np.ndarray:
    """True pixels of every board point, (N, 2)."""
    return camera.project(apply_T(cam_T_target, board.object_points()))


def pose_errors(truth: np.ndarray, estimate: np.ndarray) -> tuple[float, float]:
    """(translation error mm, rotation error deg)."""
    return (
        1000.0 * float(translation_distance(truth, estimate)),
        float(np.degrees(rotation_distance(truth[:3, :3], estimate[:3, :3]))),
    )


# --- normalise_image ---------------------------------------------------------------


def test_eight_bit_grey_passes_through_unchanged() -> None:
    image = np.random.default_rng(0).integers(0, 256, (48, 64), dtype=np.uint8)
    np.testing.assert_array_equal(normalise_image(image), image)
    np.testing.assert_array_equal(normalise_image(image[:, :, None]), image)


def test_colour_to_grey_honours_the_channel_order() -> None:
    bgr = np.zeros((4, 6, 3), dtype=np.uint8)
    bgr[..., 0] = 200  # blue only: grey 0.114 * 200
    assert np.all(normalise_image(bgr) == 23)
    assert np.all(normalise_image(bgr, channel_order="rgb") == 60)  # read as red: 0.299 * 200
    bgra = np.concatenate([bgr, np.full((4, 6, 1), 255, np.uint8)], axis=2)
    np.testing.assert_array_equal(normalise_image(bgra), normalise_image(bgr))


def test_sixteen_bit_is_stretched_between_robust_percentiles() -> None:
    rng = np.random.default_rng(1)
    image = rng.integers(800, 3600, (100, 100)).astype(np.uint16)
    image[0, :10] = 65535  # hot pixels must not set the white level
    out = normalise_image(image)
    assert out.dtype == np.uint8
    lo, hi = np.percentile(image, [0.5, 99.5])
    assert hi < 3600  # the hot pixels are beyond the upper percentile
    # Percentile levels map to 0 and 255, clipped beyond; the middle of the range to mid grey.
    assert np.all(out[image <= lo] == 0) and np.all(out[image >= hi] == 255)
    assert np.mean(out == 0) == pytest.approx(0.005, abs=0.003)
    assert np.mean(out == 255) == pytest.approx(0.005, abs=0.003)
    mid = np.flatnonzero(np.abs(image.ravel() - (lo + hi) / 2) < 1)
    assert np.all(np.abs(out.ravel()[mid].astype(int) - 128) <= 1)


@pytest.mark.parametrize(
    ("image", "message"),
    [
        (np.zeros((4, 4, 2), dtype=np.uint8), "expected \\(H, W\\) grey"),
        (np.zeros((4,), dtype=np.uint8), "expected \\(H, W\\) grey"),
        (np.zeros((4, 4), dtype=bool), "unsupported pixel type bool"),
    ],
)
def test_unsupported_images_are_refused(image: np.ndarray, message: str) -> None:
    with pytest.raises(InputError, match=message):
        normalise_image(image)


def test_image_size_must_match_the_camera(textures: dict) -> None:
    with pytest.raises(InputError, match="size 320x240 px does not match camera 'cam0' \\(640x480 px\\)"):
        detect_board(np.zeros((240, 320), np.uint8), CHARUCO, PINHOLE)


# --- detect_board on renders ---------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "camera"),
    [
        ("chessboard", PINHOLE),
        ("charuco", PINHOLE),
        ("circles_asymmetric", PINHOLE),
        ("chessboard", FISHEYE),
        ("charuco", FISHEYE),
    ],
)
def test_tilted_board_pose_matches_truth(name: str, camera: CameraModel, textures: dict) -> None:
    board = BOARDS[name]
    depth = 0.5 if camera is PINHOLE else 0.4
    cam_T_target = look_at_board(board, Rz(0.4) @ Rx(0.45) @ Ry(-0.3), [0.02, -0.01, depth])
    image = render_view(camera, cam_T_target, board, *textures[name], rng=np.random.default_rng(2))
    det = detect_board(image, board, camera)
    assert det.ok and det.reason is None
    np.testing.assert_array_equal(det.point_ids, board.point_ids())
    corner_err = np.linalg.norm(det.corners_px - projected(camera, cam_T_target, board), axis=1)
    # Measured: 0.03-0.04 px rms, 0.09 px worst.
    assert np.sqrt(np.mean(corner_err**2)) < 0.06 and corner_err.max() < 0.25
    assert det.reproj_rms_px < 0.1
    trans_mm, rot_deg = pose_errors(cam_T_target, det.cam_T_target)
    assert trans_mm < MAX_TRANS_ERR_MM and rot_deg < MAX_ROT_ERR_DEG
    assert det.cov_cam_T_target.shape == (6, 6)
    assert np.all(np.linalg.eigvalsh(det.cov_cam_T_target) > 0)


def _yaw_sweep(name: str, textures: dict, yaws_deg: np.ndarray) -> None:
    # A yawing 4-DOF robot turns the board in the image plane; the chessboard's corner order is
    # where detectors flip (docs/boards.md). Every step must give the true pose, never a turned one.
    board = BOARDS[name]
    rng = np.random.default_rng(3)
    errors = []
    for yaw in np.radians(yaws_deg):
        cam_T_target = look_at_board(board, Rz(yaw) @ Rx(0.3) @ Ry(0.15), [0.01, -0.01, 0.5])
        image = render_view(PINHOLE, cam_T_target, board, *textures[name], rng=rng)
        det = detect_board(image, board, PINHOLE)
        assert det.ok, f"yaw {np.degrees(yaw):.0f} deg: {det.reason}"
        np.testing.assert_array_equal(det.point_ids, board.point_ids())
        errors.append(pose_errors(cam_T_target, det.cam_T_target))
    trans_mm, rot_deg = np.max(errors, axis=0)
    assert trans_mm < MAX_TRANS_ERR_MM and rot_deg < MAX_ROT_ERR_DEG


@pytest.mark.parametrize("name", list(BOARDS))
def test_yaw_sweep_gives_one_consistent_target_frame(name: str, textures: dict) -> None:
    """Every 30 deg from 15: both sides of each axis and every diagonal, where the order flips."""
    _yaw_sweep(name, textures, np.arange(15, 360, 30))


@pytest.mark.slow
@pytest.mark.parametrize("name", list(BOARDS))
def test_yaw_sweep_every_15_deg_gives_one_consistent_target_frame(name: str, textures: dict) -> None:
    _yaw_sweep(name, textures, np.arange(0, 360, 15))


@pytest.mark.parametrize(("name", "n_orders"), [("chessboard", 4), ("circles_asymmetric", 2)])
def test_every_order_a_detector_can_return_is_reindexed(name: str, n_orders: int, textures: dict) -> None:
    # Detectors return the grid in any order that maps it onto itself: for the odd x even
    # chessboard both mirrors and the half turn, for the circle grid the mirror about its
    # middle row. Whichever comes, point id k must end up at object_points()[k].
    board = BOARDS[name]
    cam_T_target = look_at_board(board, Rz(2.5) @ Rx(0.35), [0.0, 0.01, 0.5])
    image = render_view(PINHOLE, cam_T_target, board, *textures[name], rng=np.random.default_rng(4))
    truth = projected(PINHOLE, cam_T_target, board)
    orders = detect._grid_symmetries(board.object_points()[:, :2])
    assert len(orders) == n_orders
    for order in orders:
        ids, reason = detect._reindex_grid(image, truth[order], board, PINHOLE)
        assert reason is None
        np.testing.assert_array_equal(truth[order], truth[ids])


def test_sixteen_bit_ir_render_detected_after_normalising(textures: dict) -> None:
    cam_T_target = look_at_board(CHESSBOARD, Rz(-2.0) @ Rx(0.3), [0.0, 0.0, 0.5])
    image = render_view(
        PINHOLE, cam_T_target, CHESSBOARD, *textures["chessboard"], rng=np.random.default_rng(5), bit_depth=16
    )
    assert image.dtype == np.uint16 and image.max() < 4096  # an IR sensor's ~12 bits
    assert not cv2.findChessboardCornersSB((image >> 8).astype(np.uint8), (7, 6))[0]  # a plain shift fails
    det = detect_board(image, CHESSBOARD, PINHOLE)
    assert det.ok
    trans_mm, rot_deg = pose_errors(cam_T_target, det.cam_T_target)
    assert trans_mm < MAX_TRANS_ERR_MM and rot_deg < MAX_ROT_ERR_DEG


@pytest.mark.parametrize("name", list(BOARDS))
def test_image_without_a_board_gives_no_pose(name: str, textures: dict) -> None:
    board = BOARDS[name]
    away = make_T(np.eye(3), [3.0, 0.0, 0.5])  # the board is far outside the view
    clutter = render_view(PINHOLE, away, board, *textures[name], rng=np.random.default_rng(6))
    for image in (clutter, np.full((480, 640), 128, np.uint8)):
        det = detect_board(image, board, PINHOLE)
        assert not det.ok and det.reason == "board_not_found"
        assert det.cam_T_target is None and det.cov_cam_T_target is None and det.reproj_rms_px is None
        assert det.corners_px.shape == (0, 2) and det.point_ids.shape == (0,)


def test_board_larger_than_the_spec_is_refused(textures: dict) -> None:
    # findChessboardCornersSB returns a 5x4 sub-grid of the printed 7x6 corners: squares counted
    # wrong would give a pose in a shifted frame. The margin sampling catches it.
    cam_T_target = look_at_board(CHESSBOARD, Rz(2.0) @ Rx(0.3), [0.0, 0.0, 0.5])
    rng = np.random.default_rng(7)
    image = render_view(PINHOLE, cam_T_target, CHESSBOARD, *textures["chessboard"], rng=rng)
    smaller = BoardSpec(type="chessboard", squares_x=6, squares_y=5, square_mm=25)
    assert cv2.findChessboardCornersSB(image, (5, 4))[0]
    det = detect_board(image, smaller, PINHOLE)
    assert not det.ok and det.reason == "board_size_mismatch" and det.cam_T_target is None
    assert det.corners_px.shape == (20, 2)  # kept for drawing


# A view where OpenCV 5.1's findChessboardCornersSB (quick flags) reads the board transposed, with
# a row of corners invented along the pattern's edge, for noise seeds 1 and 5.
MISREAD_VIEW = make_T(matrix_from_rotvec([0.715, -0.624, -2.745]), [0.047, 0.128, 0.53])


@pytest.mark.parametrize("shift", [(1, 0), (0, 1), (-1, 0), (0, -1)])
def test_grid_shifted_by_a_square_is_refused(shift: tuple[int, int], textures: dict) -> None:
    # A grid one square off (what SB returns when it misreads) would give a pose in a shifted
    # frame; the samples beyond its edge fall on the board's squares and give it away.
    image = render_view(
        PINHOLE, MISREAD_VIEW, CHESSBOARD, *textures["chessboard"], rng=np.random.default_rng(0)
    )
    offset = np.array([*shift, 0.0]) * CHESSBOARD.square_m
    shifted = PINHOLE.project(apply_T(MISREAD_VIEW, CHESSBOARD.object_points() + offset))
    assert detect._reindex_grid(image, shifted, CHESSBOARD, PINHOLE)[1] == "board_size_mismatch"


def test_misread_grid_falls_back_to_the_next_detector(textures: dict) -> None:
    image = render_view(
        PINHOLE, MISREAD_VIEW, CHESSBOARD, *textures["chessboard"], rng=np.random.default_rng(1)
    )
    first = next(detect._find_chessboard(image, CHESSBOARD)).corners_px
    truth = projected(PINHOLE, MISREAD_VIEW, CHESSBOARD)
    if np.abs(first - truth[::-1]).max() > 2 and np.abs(first - truth).max() > 2:  # misread, as in 5.1
        assert detect._reindex_grid(image, first, CHESSBOARD, PINHOLE)[1] == "board_size_mismatch"
    det = detect_board(image, CHESSBOARD, PINHOLE)
    assert det.ok
    trans_mm, rot_deg = pose_errors(MISREAD_VIEW, det.cam_T_target)
    assert trans_mm < MAX_TRANS_ERR_MM and rot_deg < MAX_ROT_ERR_DEG


def test_partial_charuco_view_gives_only_visible_ids(textures: dict) -> None:
    cam_T_target = look_at_board(CHARUCO, Rz(0.3) @ Rx(0.2), [0.25, 0.04, 0.5])
    image = render_view(PINHOLE, cam_T_target, CHARUCO, *textures["charuco"], rng=np.random.default_rng(8))
    visible = visible_points(PINHOLE, cam_T_target, CHARUCO, margin_px=0.0)
    assert visible.sum() == 14  # of 24: the board's right part is outside the image
    det = detect_board(image, CHARUCO, PINHOLE)
    assert det.ok
    assert set(det.point_ids) <= set(np.flatnonzero(visible)) and det.point_ids.size >= detect.MIN_CORNERS
    assert np.all(np.diff(det.point_ids) > 0)
    truth = projected(PINHOLE, cam_T_target, CHARUCO)[det.point_ids]
    corner_err = np.linalg.norm(det.corners_px - truth, axis=1)
    assert corner_err.max() < 0.5
    trans_mm, rot_deg = pose_errors(cam_T_target, det.cam_T_target)
    assert trans_mm < 2.0 and rot_deg < 0.5


# --- pose_from_corners ----------------------------------------------------------------


@pytest.mark.parametrize("camera", [PINHOLE, FISHEYE])
def test_noise_free_corners_give_the_exact_pose(camera: CameraModel) -> None:
    cam_T_target = look_at_board(CHARUCO, Rz(-1.2) @ Rx(0.5) @ Ry(0.3), [0.03, 0.02, 0.6])
    det = pose_from_corners(projected(camera, cam_T_target, CHARUCO), CHARUCO.point_ids(), CHARUCO, camera)
    assert det.ok
    np.testing.assert_allclose(det.cam_T_target, cam_T_target, atol=1e-9)
    assert det.reproj_rms_px < 1e-8


def test_corners_are_sorted_by_id() -> None:
    cam_T_target = look_at_board(CHARUCO, Rx(0.3), [0.0, 0.0, 0.5])
    corners = projected(PINHOLE, cam_T_target, CHARUCO)
    order = np.random.default_rng(9).permutation(len(corners))
    det = pose_from_corners(corners[order], order, CHARUCO, PINHOLE)
    np.testing.assert_array_equal(det.point_ids, CHARUCO.point_ids())
    np.testing.assert_allclose(det.corners_px, corners)


def test_too_few_or_collinear_corners_give_no_pose() -> None:
    corners = projected(PINHOLE, look_at_board(CHARUCO, Rx(0.3), [0.0, 0.0, 0.5]), CHARUCO)
    few = pose_from_corners(corners[:5], np.arange(5), CHARUCO, PINHOLE)
    assert not few.ok and few.reason == "too_few_corners" and few.point_ids.size == 5
    row = np.arange(6)  # one row of the 6 x 4 inner corners
    line = pose_from_corners(corners[row], row, CHARUCO, PINHOLE)
    assert not line.ok and line.reason == "collinear_corners"
    two_rows = np.r_[0:6, 6:12]
    assert pose_from_corners(corners[two_rows], two_rows, CHARUCO, PINHOLE).ok


def test_malformed_corners_are_refused() -> None:
    with pytest.raises(InputError, match="point ids must be integers in 0..23"):
        pose_from_corners(np.zeros((6, 2)), np.arange(19, 25), CHARUCO, PINHOLE)
    with pytest.raises(InputError, match="repeated point ids"):
        pose_from_corners(np.zeros((6, 2)), np.zeros(6, int), CHARUCO, PINHOLE)
    with pytest.raises(InputError, match="expected shapes"):
        pose_from_corners(np.zeros((6, 3)), np.arange(6), CHARUCO, PINHOLE)


@pytest.mark.parametrize("camera", [PINHOLE, FISHEYE])
def test_covariance_is_consistent_with_the_errors(camera: CameraModel) -> None:
    # NEES over seeded noisy views: e = log(truth^-1 estimate) as [rotvec, t] (Detection docs),
    # e^T cov^-1 e averages its 6 degrees of freedom when the covariance is honest.
    rng = np.random.default_rng(10)
    obj, ids = CHESSBOARD.object_points(), CHESSBOARD.point_ids()
    nees = []
    for _ in range(300):
        R = Rz(rng.uniform(0, 2 * np.pi)) @ Rx(rng.uniform(-0.5, 0.5)) @ Ry(rng.uniform(-0.5, 0.5))
        truth = look_at_board(CHESSBOARD, R, [*rng.uniform(-0.05, 0.05, 2), rng.uniform(0.4, 0.7)])
        corners = camera.project(apply_T(truth, obj)) + rng.normal(0.0, 0.3, (len(obj), 2))
        det = pose_from_corners(corners, ids, CHESSBOARD, camera)
        e = log_se3(invert_T(truth) @ det.cam_T_target)
        nees.append(e @ np.linalg.solve(det.cov_cam_T_target, e))
    assert 0.7 * 6 < np.mean(nees) < 1.4 * 6
    # Per trial NEES is chi-square(6): about 95 % lie below its 95th percentile, 12.6.
    assert 0.9 < np.mean(np.array(nees) < 12.6) < 0.99


# --- triangulate_board ------------------------------------------------------------------

CAM0_T_CAM1 = make_T(Ry(-0.12) @ Rx(0.02), [0.12, 0.005, -0.01])


def stereo_truth() -> tuple[np.ndarray, np.ndarray]:
    """cam0_T_target and cam1_T_target for a board both cameras see whole."""
    cam0_T_target = look_at_board(CHARUCO, Rz(0.5) @ Rx(0.35) @ Ry(-0.2), [0.06, 0.0, 0.55])
    return cam0_T_target, invert_T(CAM0_T_CAM1) @ cam0_T_target


def as_detection(corners_px: np.ndarray, point_ids: np.ndarray) -> Detection:
    return Detection(
        ok=False,
        reason="pnp_failed",
        corners_px=corners_px,
        point_ids=point_ids,
        cam_T_target=None,
        reproj_rms_px=None,
        cov_cam_T_target=None,
    )


def test_stereo_noise_free_points_give_the_exact_pose() -> None:
    cam0_T_target, cam1_T_target = stereo_truth()
    ids = CHARUCO.point_ids()
    # Different subsets and orders per camera: only the common ids count.
    det0 = as_detection(projected(PINHOLE, cam0_T_target, CHARUCO)[2:], ids[2:])
    det1 = as_detection(projected(FISHEYE, cam1_T_target, CHARUCO)[:-3][::-1], ids[:-3][::-1])
    pose, rms_m = triangulate_board(det0, det1, PINHOLE, FISHEYE, CAM0_T_CAM1, CHARUCO)
    np.testing.assert_allclose(pose, cam0_T_target, atol=1e-9)
    assert rms_m < 1e-9


def test_stereo_rendered_views_give_the_true_pose(textures: dict) -> None:
    cam0_T_target, cam1_T_target = stereo_truth()
    rng = np.random.default_rng(11)
    image0 = render_view(PINHOLE, cam0_T_target, CHARUCO, *textures["charuco"], rng=rng)
    image1 = render_view(FISHEYE, cam1_T_target, CHARUCO, *textures["charuco"], rng=rng)
    det0, det1 = detect_board(image0, CHARUCO, PINHOLE), detect_board(image1, CHARUCO, FISHEYE)
    assert det0.ok and det1.ok
    pose, rms_m = triangulate_board(det0, det1, PINHOLE, FISHEYE, CAM0_T_CAM1, CHARUCO)
    trans_mm, rot_deg = pose_errors(cam0_T_target, pose)
    assert trans_mm < 1.0 and rot_deg < 0.2
    assert rms_m < 0.5e-3


def test_stereo_needs_common_points() -> None:
    cam0_T_target, cam1_T_target = stereo_truth()
    ids = CHARUCO.point_ids()
    det0 = as_detection(projected(PINHOLE, cam0_T_target, CHARUCO)[:8], ids[:8])
    det1 = as_detection(projected(FISHEYE, cam1_T_target, CHARUCO)[4:], ids[4:])
    with pytest.raises(UnsolvableError, match="stereo cam0/cam1: 4 board points seen by both cameras"):
        triangulate_board(det0, det1, PINHOLE, FISHEYE, CAM0_T_CAM1, CHARUCO)


def test_importing_detect_does_not_load_opencv() -> None:
    code = "import sys, handeye_cli.core.detect; assert 'cv2' not in sys.modules, 'cv2 imported'"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_board_not_found_says_what_was_found_instead(textures: dict) -> None:
    # issue 10, item 7: a wrong board size names the board that is there
    from handeye_cli.core.board_search import describe_found

    cam_T_target = look_at_board(CHESSBOARD, Rz(0.3) @ Rx(0.3), [0.0, 0.0, 0.5])
    image = render_view(
        PINHOLE, cam_T_target, CHESSBOARD, *textures["chessboard"], rng=np.random.default_rng(9)
    )
    wrong = BoardSpec(type="chessboard", squares_x=9, squares_y=7, square_mm=25)
    assert detect_board(image, wrong, PINHOLE).reason == "board_not_found"
    message = describe_found([image], wrong)
    assert (
        message
        == "a 7x6-corner chessboard (8x7 squares) in 1 of 1 images tried; the spec says 8x6 corners (9x7 squares)"
    )
    assert describe_found([np.full((480, 640), 128, np.uint8)], wrong) is None
