"""render_view: detectors find the rendered boards where the camera model projects them."""

from __future__ import annotations

import subprocess
import sys

import cv2
import numpy as np
import pytest

from handeye_cli.core.board import BoardSpec
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.render import render_view, visible_points
from handeye_cli.core.se3 import Rx, Ry, Rz, apply_T, make_T
from handeye_cli.errors import InputError

CAMERA = CameraModel(
    camera_id="cam0",
    width_px=1280,
    height_px=960,
    K=np.array([[1000.0, 0.0, 641.2], [0.0, 1002.0, 478.9], [0.0, 0.0, 1.0]]),
    dist=np.array([-0.25, 0.08, 1e-3, -5e-4, -0.01]),
    distortion_model="plumb_bob",
)
SMALL_CAMERA = CameraModel(
    camera_id="cam1",
    width_px=640,
    height_px=480,
    K=np.array([[520.0, 0.0, 319.5], [0.0, 520.0, 239.5], [0.0, 0.0, 1.0]]),
    dist=np.array([-0.02, 0.01, -0.003, 5e-4]),
    distortion_model="equidistant",
)
CHESSBOARD = BoardSpec(type="chessboard", squares_x=8, squares_y=7, square_mm=30)
CHARUCO = BoardSpec(
    type="charuco", squares_x=7, squares_y=5, square_mm=40, marker_mm=30, dictionary="DICT_5X5_100"
)


def look_at_board(board: BoardSpec, R: np.ndarray, centre_in_cam: list[float]) -> np.ndarray:
    """cam_T_target that puts the middle of the pattern at ``centre_in_cam`` with rotation R."""
    xmin, ymin, xmax, ymax = board.plate_extent_m()
    middle = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2, 0.0])
    return make_T(R, np.asarray(centre_in_cam) - R @ middle)


def corner_errors(detected: np.ndarray, expected: np.ndarray) -> np.ndarray:
    """Per-corner distance, px, after undoing a reversed detection order."""
    detected = detected.reshape(-1, 2)
    if np.linalg.norm(detected[0] - expected[0]) > np.linalg.norm(detected[-1] - expected[0]):
        detected = detected[::-1]
    return np.linalg.norm(detected - expected, axis=1)


def projected(camera: CameraModel, cam_T_target: np.ndarray, board: BoardSpec) -> np.ndarray:
    return camera.project(apply_T(cam_T_target, board.object_points()))


@pytest.fixture(scope="module")
def chess_texture() -> tuple[np.ndarray, np.ndarray]:
    return CHESSBOARD.render_texture(4.0)


@pytest.fixture(scope="module")
def charuco_texture() -> tuple[np.ndarray, np.ndarray]:
    return CHARUCO.render_texture(4.0)


def test_tilted_chessboard_corners_where_projected(chess_texture: tuple[np.ndarray, np.ndarray]) -> None:
    cam_T_target = look_at_board(CHESSBOARD, Rx(0.5) @ Ry(-0.35) @ Rz(0.3), [0.03, -0.02, 0.6])
    image = render_view(CAMERA, cam_T_target, CHESSBOARD, *chess_texture, rng=np.random.default_rng(1))
    assert image.shape == (960, 1280) and image.dtype == np.uint8
    found, corners = cv2.findChessboardCornersSB(image, (7, 6), flags=cv2.CALIB_CB_ACCURACY)
    assert found
    errors = corner_errors(corners, projected(CAMERA, cam_T_target, CHESSBOARD))
    assert np.sqrt(np.mean(errors**2)) < 0.15
    assert errors.max() < 0.5


def test_chessboard_near_the_image_corner_through_strong_distortion(
    chess_texture: tuple[np.ndarray, np.ndarray],
) -> None:
    # Off-centre and yawed, where the distortion bends the board's rows the most.
    cam_T_target = look_at_board(CHESSBOARD, Ry(0.3) @ Rz(-0.4), [-0.22, 0.14, 0.55])
    points = projected(CAMERA, cam_T_target, CHESSBOARD)
    assert points[:, 0].min() < 150 and points[:, 1].max() > 800
    image = render_view(CAMERA, cam_T_target, CHESSBOARD, *chess_texture, rng=np.random.default_rng(2))
    found, corners = cv2.findChessboardCornersSB(image, (7, 6), flags=cv2.CALIB_CB_ACCURACY)
    assert found
    errors = corner_errors(corners, points)
    assert np.sqrt(np.mean(errors**2)) < 0.15
    assert errors.max() < 0.5


def detect_charuco(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    corners, ids, _, _ = cv2.aruco.CharucoDetector(CHARUCO.opencv_charuco_board()).detectBoard(image)
    assert ids is not None
    return corners.reshape(-1, 2), ids.ravel()


def test_charuco_ids_and_corners_where_projected(charuco_texture: tuple[np.ndarray, np.ndarray]) -> None:
    cam_T_target = look_at_board(CHARUCO, Rx(-0.45) @ Ry(0.3) @ Rz(2.6), [0.02, 0.03, 0.75])
    image = render_view(CAMERA, cam_T_target, CHARUCO, *charuco_texture, rng=np.random.default_rng(3))
    corners, ids = detect_charuco(image)
    np.testing.assert_array_equal(np.sort(ids), CHARUCO.point_ids())
    errors = np.linalg.norm(corners - projected(CAMERA, cam_T_target, CHARUCO)[ids], axis=1)
    assert np.sqrt(np.mean(errors**2)) < 0.2
    assert errors.max() < 0.5


def test_partial_charuco_view_gives_only_visible_ids(charuco_texture: tuple[np.ndarray, np.ndarray]) -> None:
    # The board's middle sits at the right image edge: about a third of its corners leave the image.
    cam_T_target = look_at_board(CHARUCO, Rx(0.2) @ Rz(0.1), [0.6, 0.0, 0.9])
    visible = visible_points(CAMERA, cam_T_target, CHARUCO)
    assert 8 <= visible.sum() <= 18
    image = render_view(CAMERA, cam_T_target, CHARUCO, *charuco_texture, rng=np.random.default_rng(4))
    corners, ids = detect_charuco(image)
    assert set(ids) <= set(CHARUCO.point_ids()[visible])
    # Only the column of corners next to the image border, whose markers the crop cuts, is missed.
    assert len(ids) >= visible.sum() - 5
    errors = np.linalg.norm(corners - projected(CAMERA, cam_T_target, CHARUCO)[ids], axis=1)
    assert np.sqrt(np.mean(errors**2)) < 0.2


def test_visible_points_needs_the_printed_face() -> None:
    front = look_at_board(CHARUCO, np.eye(3), [0.0, 0.0, 0.8])
    assert visible_points(CAMERA, front, CHARUCO).all()
    back = look_at_board(CHARUCO, Ry(np.pi), [0.0, 0.0, 0.8])
    assert not visible_points(CAMERA, back, CHARUCO).any()
    behind = look_at_board(CHARUCO, np.eye(3), [0.0, 0.0, -0.8])
    assert not visible_points(CAMERA, behind, CHARUCO).any()


def test_back_of_plate_shows_no_pattern(charuco_texture: tuple[np.ndarray, np.ndarray]) -> None:
    back = look_at_board(CHARUCO, Ry(np.pi), [0.0, 0.0, 0.8])
    image = render_view(
        SMALL_CAMERA,
        back,
        CHARUCO,
        *charuco_texture,
        rng=np.random.default_rng(5),
        noise_sigma=0.0,
        lighting=0.0,
        blur_sigma_px=0.0,
    )
    # The plate's back fills the middle of the view in one flat grey (reflectance 0.2).
    assert np.all(image[200:280, 280:360] == 51)


def test_sixteen_bit_render_detects_after_stretch(charuco_texture: tuple[np.ndarray, np.ndarray]) -> None:
    cam_T_target = look_at_board(CHARUCO, Rx(0.3) @ Ry(0.2), [0.0, 0.0, 0.55])
    image = render_view(
        SMALL_CAMERA,
        cam_T_target,
        CHARUCO,
        *charuco_texture,
        rng=np.random.default_rng(6),
        bit_depth=16,
        noise_sigma=3.0,
    )
    assert image.dtype == np.uint16
    assert 3000 < np.percentile(image, 99.5) < 4000  # paper white near 0.9 of the 4000 full scale
    lo, hi = np.percentile(image, [0.5, 99.5])
    stretched = np.clip((image.astype(float) - lo) * 255 / (hi - lo), 0, 255).astype(np.uint8)
    corners, ids = detect_charuco(stretched)
    np.testing.assert_array_equal(np.sort(ids), CHARUCO.point_ids())
    errors = np.linalg.norm(corners - projected(SMALL_CAMERA, cam_T_target, CHARUCO)[ids], axis=1)
    assert np.sqrt(np.mean(errors**2)) < 0.2


def test_same_seed_same_image_other_seed_other_noise(charuco_texture: tuple[np.ndarray, np.ndarray]) -> None:
    cam_T_target = look_at_board(CHARUCO, Rx(0.3), [0.0, 0.0, 0.6])

    def render(seed: int) -> np.ndarray:
        return render_view(
            SMALL_CAMERA, cam_T_target, CHARUCO, *charuco_texture, rng=np.random.default_rng(seed)
        )

    first = render(7)
    np.testing.assert_array_equal(first, render(7))
    other = render(8)
    difference = first.astype(int) - other.astype(int)
    assert np.mean(difference != 0) > 0.5
    # Only the background, lighting and noise change: the board stays where it was.
    assert abs(np.mean(difference[180:300, 260:380])) < 30


def test_noise_free_render_has_the_print_reflectances(charuco_texture: tuple[np.ndarray, np.ndarray]) -> None:
    front = look_at_board(CHARUCO, np.eye(3), [0.0, 0.0, 0.5])
    image = render_view(
        SMALL_CAMERA,
        front,
        CHARUCO,
        *charuco_texture,
        rng=np.random.default_rng(9),
        noise_sigma=0.0,
        lighting=0.0,
        blur_sigma_px=0.0,
    )
    values = np.unique(image[100:380, 160:480], return_counts=True)
    dominant = values[0][np.argsort(values[1])[-2:]]
    np.testing.assert_array_equal(np.sort(dominant), [15, 230])  # 0.06 and 0.9 of 255


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"bit_depth": 12}, "bit_depth must be 8 or 16"),
        ({"supersample": 0}, "supersample must be a positive integer"),
        ({"lighting": 1.5}, "lighting must lie in"),
        ({"noise_sigma": -1.0}, "noise_sigma must lie in"),
    ],
)
def test_invalid_render_arguments(
    kwargs: dict, message: str, charuco_texture: tuple[np.ndarray, np.ndarray]
) -> None:
    front = look_at_board(CHARUCO, np.eye(3), [0.0, 0.0, 0.5])
    with pytest.raises(InputError, match=message):
        render_view(SMALL_CAMERA, front, CHARUCO, *charuco_texture, rng=np.random.default_rng(0), **kwargs)


def test_fine_texture_is_filtered_not_aliased() -> None:
    # 16 px/mm seen at ~1 sample per 2 mm: the mip levels must give what a coarse print gives.
    cam_T_target = look_at_board(CHARUCO, Rx(0.5) @ Ry(0.3), [0.0, 0.0, 0.8])

    def render(px_per_mm: float) -> np.ndarray:
        return render_view(
            SMALL_CAMERA,
            cam_T_target,
            CHARUCO,
            *CHARUCO.render_texture(px_per_mm),
            rng=np.random.default_rng(10),
            noise_sigma=0.0,
        )

    fine, coarse = render(16.0).astype(int), render(2.0).astype(int)
    assert np.mean(np.abs(fine - coarse)) < 1.0
    assert np.max(np.abs(fine - coarse)) < 40


def test_pixels_beyond_the_lens_field_show_background() -> None:
    # r (1 - 0.5 r^2) folds at a distorted radius of 0.544: the image corners (0.77) have no ray.
    camera = CameraModel(
        camera_id="cam0",
        width_px=640,
        height_px=480,
        K=np.array([[400.0, 0.0, 319.5], [0.0, 400.0, 239.5], [0.0, 0.0, 1.0]]),
        dist=np.array([-0.5, 0.0, 0.0, 0.0, 0.0]),
        distortion_model="plumb_bob",
    )
    assert np.isnan(camera.pixel_rays(np.array([0.0]), np.array([0.0]))).any()
    big = BoardSpec(type="chessboard", squares_x=8, squares_y=7, square_mm=200)
    cam_T_target = look_at_board(big, np.eye(3), [0.0, 0.0, 0.5])
    image = render_view(
        camera,
        cam_T_target,
        big,
        *big.render_texture(0.2),
        rng=np.random.default_rng(11),
        noise_sigma=0.0,
        lighting=0.0,
        blur_sigma_px=0.0,
    )
    assert 30 < image[0, 0] < 200  # background, neither paper (230) nor ink (15)
    assert image[240, 360] in (15, 230)  # the plate fills the middle (a square 40 px right of an edge)


def test_importing_the_core_modules_does_not_load_opencv() -> None:
    code = "import sys, handeye_cli.core.render; assert 'cv2' not in sys.modules, 'cv2 imported'"
    subprocess.run([sys.executable, "-c", code], check=True)


# A camera of its own (no other test renders with these intrinsics), small so that renders are cheap.
CULL_CAMERA = CameraModel(
    camera_id="cam0",
    width_px=320,
    height_px=240,
    K=np.array([[251.3, 0.0, 160.4], [0.0, 250.9, 119.8], [0.0, 0.0, 1.0]]),
    dist=np.array([-0.2, 0.05, 5e-4, -3e-4, -0.01]),
    distortion_model="plumb_bob",
)
CULL_POSES = {
    "tilted": look_at_board(CHARUCO, Rx(0.5) @ Ry(-0.35) @ Rz(0.3), [0.02, -0.01, 0.7]),
    "at_the_edge": look_at_board(CHARUCO, Rx(0.2) @ Rz(0.1), [0.45, 0.0, 0.9]),
    "overfilling": look_at_board(CHARUCO, Ry(0.2), [0.0, 0.0, 0.15]),
    "grazing": look_at_board(CHARUCO, Rx(1.4), [0.0, 0.0, 0.5]),
    "back": look_at_board(CHARUCO, Ry(np.pi), [0.0, 0.0, 0.8]),
    "reaching_behind": look_at_board(CHARUCO, Rx(1.3), [0.0, 0.05, 0.08]),
}


def test_the_culled_geometry_gives_the_pixels_of_the_full_pass(
    monkeypatch: pytest.MonkeyPatch, charuco_texture: tuple[np.ndarray, np.ndarray]
) -> None:
    """Only blocks of samples near the plate are intersected and only the box around the hits reads
    the print; with every block intersected and the whole image read, the pixels are the same."""
    from handeye_cli.core import render, render_geometry

    def images() -> dict[str, np.ndarray]:
        return {
            name: render_view(CULL_CAMERA, T, CHARUCO, *charuco_texture, rng=np.random.default_rng(7))
            for name, T in CULL_POSES.items()
        }

    fast = images()
    whole = render_geometry.sample_geometry

    def full_pass(*args: object) -> tuple[np.ndarray, np.ndarray, tuple[slice, slice] | None]:
        tex_map, hit, box = whole(*args)  # type: ignore[arg-type]
        return tex_map, hit, None if box is None else (slice(0, hit.shape[0]), slice(0, hit.shape[1]))

    monkeypatch.setattr(
        render_geometry, "_blocks_near_plate", lambda bounds, *_: np.ones(bounds.shape[:2], dtype=bool)
    )
    monkeypatch.setattr(render, "sample_geometry", full_pass)
    slow = images()
    for name in CULL_POSES:
        np.testing.assert_array_equal(fast[name], slow[name], err_msg=name)
    # not trivially equal: the print shows (paper and ink) where the board faces the camera
    assert np.ptp(fast["tilted"]) > 150 and np.ptp(fast["overfilling"]) > 150
    assert not np.array_equal(fast["back"], fast["tilted"])


def test_the_rays_of_a_camera_are_computed_once(
    monkeypatch: pytest.MonkeyPatch, charuco_texture: tuple[np.ndarray, np.ndarray]
) -> None:
    calls: list[int] = []
    original = CameraModel.pixel_rays

    def counted(self: CameraModel, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        calls.append(np.size(u))
        return original(self, u, v)

    monkeypatch.setattr(CameraModel, "pixel_rays", counted)

    def camera(k1: float) -> CameraModel:  # a new object each time
        return CameraModel(
            camera_id="cam1", width_px=160, height_px=120, K=np.array([[130.7, 0, 80.2], [0, 130.1, 59.6], [0, 0, 1]]),
            dist=np.array([k1, 0.01, 0.0, 0.0]), distortion_model="plumb_bob",
        )  # fmt: skip

    T = CULL_POSES["tilted"]
    first = render_view(camera(-0.1), T, CHARUCO, *charuco_texture, rng=np.random.default_rng(5))
    assert calls, "the first render back-projects the grid"
    n = len(calls)
    again = render_view(camera(-0.1), T, CHARUCO, *charuco_texture, rng=np.random.default_rng(5))
    assert len(calls) == n and np.array_equal(first, again)  # an equal camera: its rays are kept
    other = render_view(camera(-0.12), T, CHARUCO, *charuco_texture, rng=np.random.default_rng(5))
    assert len(calls) > n and not np.array_equal(first, other)  # other intrinsics, other rays
