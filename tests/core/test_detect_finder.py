"""detect: the classic chessboard finder first, SB where it fails or looks poor; the finder is recorded."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from handeye_cli.core import detect
from handeye_cli.core.board import BoardSpec
from handeye_cli.core.render import render_view
from handeye_cli.core.se3 import Rx, Ry, Rz, apply_T, make_T
from handeye_cli.io.artefact import read_artefact
from tests.cameras import PINHOLE as CAMERA
from tests.cli.conftest import run_cli

BOARD = BoardSpec(type="chessboard", squares_x=8, squares_y=7, square_mm=25)
TILT = Rz(0.4) @ Rx(0.45) @ Ry(-0.3)


@pytest.fixture(scope="module")
def texture() -> tuple[np.ndarray, np.ndarray]:
    return BOARD.render_texture(4.0)


def view(R: np.ndarray, depth_m: float, offset_m: tuple[float, float] = (0.02, -0.01)) -> np.ndarray:
    xmin, ymin, xmax, ymax = BOARD.plate_extent_m()
    middle = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2, 0.0])
    return make_T(R, np.array([*offset_m, depth_m]) - R @ middle)


def truth_px(cam_T_target: np.ndarray) -> np.ndarray:
    return CAMERA.project(apply_T(cam_T_target, BOARD.object_points()))


def rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


def grids_by_finder(image: np.ndarray) -> dict[str, np.ndarray]:
    """The first grid each finder gives, re-indexed to the target frame (point id order)."""
    out: dict[str, np.ndarray] = {}
    for grid in detect._find_chessboard(image, BOARD):
        if grid.finder in out:
            continue
        ids, reason = detect._reindex_grid(image, grid.corners_px, BOARD, CAMERA)
        assert reason is None, f"{grid.finder}: {reason}"
        out[grid.finder] = grid.corners_px[np.argsort(ids)]
    return out


@pytest.mark.parametrize("yaw", [0.4, 1.9, -2.6])
def test_classic_first_gives_sbs_corners_on_clean_images(yaw: float, texture) -> None:
    # Both grids go through the same cornerSubPix, which converges to the same corners from
    # either start: measured 0.0002-0.0004 px apart (largest coordinate difference), 0.024-0.031 px
    # RMS from the truth.
    cam_T_target = view(Rz(yaw) @ Rx(0.45) @ Ry(-0.3), 0.5)
    image = render_view(CAMERA, cam_T_target, BOARD, *texture, rng=np.random.default_rng(11))
    grids = grids_by_finder(image)
    assert set(grids) == {"classic", "sb"}
    assert np.abs(grids["classic"] - grids["sb"]).max() < 0.01
    det = detect.detect_board(image, BOARD, CAMERA)
    assert det.ok and det.finder == "classic"
    np.testing.assert_array_equal(det.corners_px, grids["classic"])
    assert rms(det.corners_px, truth_px(cam_T_target)) < 0.06


def test_board_the_classic_finder_misses_is_found_by_sb(texture) -> None:
    # Tilted 69 deg and blurred 2.5 px: the classic finder finds nothing, SB the whole grid
    # (measured: 0.98 px RMS from the truth, the blur at that slant).
    cam_T_target = view(Rz(0.4) @ Rx(1.2), 0.45, (0.0, 0.0))
    image = render_view(
        CAMERA, cam_T_target, BOARD, *texture, rng=np.random.default_rng(2), blur_sigma_px=2.5
    )
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE  # the classic finder's, detect.py
    assert not cv2.findChessboardCorners(image, (7, 6), flags=flags)[0]
    det = detect.detect_board(image, BOARD, CAMERA)
    assert det.ok and det.finder == "sb"
    np.testing.assert_array_equal(det.point_ids, BOARD.point_ids())
    assert rms(det.corners_px, truth_px(cam_T_target)) < 1.5


def test_poor_classic_grid_under_blur_gives_way_to_sb(texture) -> None:
    # Blur 2 px: the classic finder returns a grid, but cornerSubPix cannot confirm two of its
    # corners within 1 px (measured: 0.39 px RMS from the truth); SB's grid: 0.04 px.
    cam_T_target = view(TILT, 0.5)
    image = render_view(
        CAMERA, cam_T_target, BOARD, *texture, rng=np.random.default_rng(2), blur_sigma_px=2.0
    )
    classic = next(detect._find_chessboard(image, BOARD))
    assert classic.finder == "classic" and classic.n_astray > 0
    det = detect.detect_board(image, BOARD, CAMERA)
    assert det.ok and det.finder == "sb"
    truth = truth_px(cam_T_target)
    ids, _ = detect._reindex_grid(image, classic.corners_px, BOARD, CAMERA)
    assert rms(det.corners_px, truth) < 0.1 < rms(classic.corners_px[np.argsort(ids)], truth)


def test_the_finder_is_recorded_per_frame(tmp_path: Path, texture) -> None:
    # A folder of two images through the CLI: one the classic finder reads, one blurred where its
    # grid is poor and SB's is taken (test_poor_classic_grid_under_blur_gives_way_to_sb).
    folder = tmp_path / "session"
    (folder / "images").mkdir(parents=True)
    sharp = render_view(CAMERA, view(TILT, 0.5), BOARD, *texture, rng=np.random.default_rng(3))
    blurred = render_view(
        CAMERA, view(TILT, 0.5), BOARD, *texture, rng=np.random.default_rng(2), blur_sigma_px=2.0
    )
    for n, img in enumerate((sharp, blurred)):
        cv2.imwrite(str(folder / "images" / f"img{n}.png"), img)
    np.savez(folder / "intrinsics.npz", K=CAMERA.K, D=CAMERA.dist)
    poses = [
        {"base_T_flange": {"translation_m": [0.4 + 0.1 * n, 0.0, 0.5], "quat_xyzw": [1, 0, 0, 0]}}
        for n in range(2)
    ]
    (folder / "poses.yaml").write_text(yaml.safe_dump({"poses": poses}))
    board = tmp_path / "board.yaml"
    board.write_text(yaml.safe_dump({"type": "chessboard", "squares_x": 8, "squares_y": 7, "square_mm": 25}))
    out = tmp_path / "det.yaml"
    args = ["detect", str(folder), "--board", str(board), "--configuration", "eye_in_hand", "-o", str(out)]
    result = run_cli([*args, "-j", "1", "-q"])
    assert result.exit_code == 0, result.stderr
    frames = read_artefact(out, "detections")["frames"]  # schema-valid with the finder field
    assert [(f["status"], f["finder"]) for f in frames] == [("ok", "classic"), ("ok", "sb")]
