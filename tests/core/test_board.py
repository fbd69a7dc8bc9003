"""BoardSpec: validation, the target frame against OpenCV, printed textures."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from handeye_cli.core.board import DICTIONARY_SIZES, BoardSpec
from handeye_cli.errors import InputError


def charuco(**overrides) -> BoardSpec:
    kwargs = dict(
        type="charuco", squares_x=7, squares_y=5, square_mm=40.0, marker_mm=30.0, dictionary="DICT_5X5_100"
    )
    kwargs.update(overrides)
    return BoardSpec(**kwargs)


def texture_points(board: BoardSpec, texture_T: np.ndarray) -> np.ndarray:
    """Object points mapped into texture pixels, (N, 2)."""
    xy1 = np.column_stack([board.object_points()[:, :2], np.ones(len(board.point_ids()))])
    return (xy1 @ texture_T.T)[:, :2]


def test_half_turn_symmetric_chessboards_accepted_square_ones_refused() -> None:
    # 9x7 squares = 8x6 inner corners: a half turn maps the print onto itself, colours included;
    # accepted, and the session decides the reading (test_symmetric_board.py)
    for sx, sy in ((9, 7), (8, 6)):
        board = BoardSpec(type="chessboard", squares_x=sx, squares_y=sy, square_mm=25)
        assert board.half_turn_symmetric
        perm = board.half_turn_permutation()
        assert sorted(perm) == list(board.point_ids()) and perm[0] == len(perm) - 1
    assert not BoardSpec(type="chessboard", squares_x=8, squares_y=7, square_mm=25).half_turn_symmetric
    with pytest.raises(InputError, match="quarter turn"):
        BoardSpec(type="chessboard", squares_x=7, squares_y=7, square_mm=25)


def test_asymmetric_chessboard_accepted() -> None:
    board = BoardSpec(type="chessboard", squares_x=8, squares_y=7, square_mm=25)
    assert board.margin_mm == 25.0
    assert board.object_points().shape == (42, 3)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"marker_mm": 40.0}, "marker_mm 40 must be positive and smaller than square_mm 40"),
        ({"marker_mm": 45.0}, "smaller than square_mm"),
        ({"marker_mm": None}, "marker_mm is required"),
        ({"dictionary": "DICT_5X5_64"}, "unknown dictionary 'DICT_5X5_64'"),
        ({"dictionary": None}, "dictionary is required"),
        ({"first_marker_id": 90}, r"markers 90\.\.106 do not fit DICT_5X5_100"),
        ({"square_mm": 0.0, "marker_mm": -1.0}, "square_mm must be positive"),
        ({"squares_x": 7.0}, "squares_x must be an integer"),
        ({"margin_mm": -1.0}, "margin_mm must not be negative"),
        ({"type": "april_grid"}, "unknown type 'april_grid'"),
    ],
)
def test_invalid_charuco_refused(overrides: dict, message: str) -> None:
    with pytest.raises(InputError, match=message):
        charuco(**overrides)


def test_circle_grid_validation() -> None:
    with pytest.raises(InputError, match="even number of rows is symmetric under a half turn"):
        BoardSpec(type="circles_asymmetric", squares_x=4, squares_y=10, square_mm=20)
    with pytest.raises(InputError, match="circle diameter marker_mm 25 must be positive and smaller"):
        BoardSpec(type="circles_asymmetric", squares_x=4, squares_y=11, square_mm=20, marker_mm=25)
    assert BoardSpec(type="circles_asymmetric", squares_x=4, squares_y=11, square_mm=20).marker_mm == 10.0


def test_dictionary_table_matches_opencv() -> None:
    for name, size in DICTIONARY_SIZES.items():
        assert cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name)).bytesList.shape[0] == size


@pytest.mark.parametrize(
    ("squares", "legacy"), [((7, 5), False), ((6, 4), False), ((6, 4), True), ((5, 8), True)]
)
def test_charuco_object_points_match_opencv(squares: tuple[int, int], legacy: bool) -> None:
    board = charuco(squares_x=squares[0], squares_y=squares[1], legacy_pattern=legacy, first_marker_id=3)
    ref = board.opencv_charuco_board()
    np.testing.assert_allclose(board.object_points(), ref.getChessboardCorners(), atol=1e-7)
    # OpenCV's ChArUco corner ids are row indices of getChessboardCorners().
    np.testing.assert_array_equal(board.point_ids(), np.arange(len(ref.getChessboardCorners())))
    np.testing.assert_array_equal(ref.getIds().ravel(), 3 + np.arange(squares[0] * squares[1] // 2))


def test_chessboard_object_points_geometry() -> None:
    board = BoardSpec(type="chessboard", squares_x=8, squares_y=7, square_mm=25)
    points = board.object_points()
    np.testing.assert_allclose(points[0], [0.025, 0.025, 0.0])
    np.testing.assert_allclose(points[1], [0.050, 0.025, 0.0])  # x first: row-major over y then x
    np.testing.assert_allclose(points[7], [0.025, 0.050, 0.0])
    np.testing.assert_allclose(points[-1], [0.175, 0.150, 0.0])
    np.testing.assert_allclose(board.plate_extent_m(), (-0.025, -0.025, 0.225, 0.200))


def test_circle_grid_points_in_opencv_order() -> None:
    board = BoardSpec(type="circles_asymmetric", squares_x=4, squares_y=11, square_mm=20, marker_mm=12)
    points = board.object_points()
    np.testing.assert_allclose(points[:5, :2], [[0, 0], [0.04, 0], [0.08, 0], [0.12, 0], [0.02, 0.02]])
    np.testing.assert_allclose(board.plate_extent_m(), (-0.026, -0.026, 0.166, 0.226))
    image, texture_T = board.render_texture(3.0)
    found, centres = cv2.findCirclesGrid(image, (4, 11), flags=cv2.CALIB_CB_ASYMMETRIC_GRID)
    assert found
    np.testing.assert_allclose(centres.reshape(-1, 2), texture_points(board, texture_T), atol=0.05)


def test_dict_round_trip_omits_none() -> None:
    board = charuco(first_marker_id=4, legacy_pattern=True)
    d = board.to_dict()
    assert list(d) == [
        "type",
        "squares_x",
        "squares_y",
        "square_mm",
        "marker_mm",
        "dictionary",
        "first_marker_id",
        "legacy_pattern",
        "margin_mm",
    ]
    assert BoardSpec.from_dict(d) == board
    chess = BoardSpec.from_dict({"type": "chessboard", "squares_x": 8, "squares_y": 7, "square_mm": 25})
    assert "marker_mm" not in chess.to_dict() and "dictionary" not in chess.to_dict()
    with pytest.raises(InputError, match="unknown key 'square_size'"):
        BoardSpec.from_dict({**d, "square_size": 3})
    with pytest.raises(InputError, match="missing key 'square_mm'"):
        BoardSpec.from_dict({"type": "chessboard", "squares_x": 8, "squares_y": 7})


def test_chessboard_texture_edges_fall_between_pixels() -> None:
    board = BoardSpec(type="chessboard", squares_x=8, squares_y=7, square_mm=25, margin_mm=10)
    image, texture_T = board.render_texture(2.0)
    assert image.shape == (7 * 50 + 40, 8 * 50 + 40)
    # Pixel centres at integers: x = 0 (the grid's left edge) lies half a pixel left of pixel 20.
    np.testing.assert_allclose(texture_T @ [0.0, 0.0, 1.0], [19.5, 19.5, 1.0])
    assert image[20, 20] == 0 and image[19, 20] == 255 and image[20, 19] == 255  # top-left square black
    assert image[20, 70] == 255 and image[70, 70] == 0
    found, corners = cv2.findChessboardCornersSB(image, (7, 6))
    assert found
    corners = corners.reshape(-1, 2)
    expected = texture_points(board, texture_T)
    if np.linalg.norm(corners[0] - expected[0]) > np.linalg.norm(corners[-1] - expected[0]):
        corners = corners[::-1]
    np.testing.assert_allclose(corners, expected, atol=0.1)


@pytest.mark.parametrize(("squares", "legacy"), [((7, 5), False), ((6, 4), False), ((6, 4), True)])
def test_charuco_texture_detected_with_matching_ids(squares: tuple[int, int], legacy: bool) -> None:
    board = charuco(squares_x=squares[0], squares_y=squares[1], legacy_pattern=legacy, first_marker_id=7)
    image, texture_T = board.render_texture(3.0)
    corners, ids, _, marker_ids = cv2.aruco.CharucoDetector(board.opencv_charuco_board()).detectBoard(image)
    n_markers = squares[0] * squares[1] // 2
    np.testing.assert_array_equal(np.sort(marker_ids.ravel()), 7 + np.arange(n_markers))
    np.testing.assert_array_equal(np.sort(ids.ravel()), board.point_ids())
    expected = texture_points(board, texture_T)[ids.ravel()]
    np.testing.assert_allclose(corners.reshape(-1, 2), expected, atol=0.05)


def test_legacy_flag_changes_the_print() -> None:
    current, _ = charuco(squares_x=6, squares_y=4).render_texture(1.0)
    legacy, _ = charuco(squares_x=6, squares_y=4, legacy_pattern=True).render_texture(1.0)
    # Pixel 42 lies in the first square, outside any marker: black now, white before 4.6.
    assert current[42, 42] == 0 and legacy[42, 42] == 255
    # Odd row counts never changed.
    odd, _ = charuco().render_texture(1.0)
    odd_legacy, _ = charuco(legacy_pattern=True).render_texture(1.0)
    np.testing.assert_array_equal(odd, odd_legacy)


def test_texture_resolution_must_be_positive() -> None:
    with pytest.raises(InputError, match="texture resolution must be positive"):
        charuco().render_texture(0.0)
