"""The printed plate of a ``BoardSpec`` as a texture, for ``render.py`` (and for printing).

Chessboard and ChArUco squares, ArUco / AprilTag markers (any ``cv2.aruco``
dictionary, any border width) with Kalibr's corner squares on an AprilGrid,
and anti-aliased circles, all in the target frame of ``board.py``. OpenCV is
imported inside the functions.
"""

from __future__ import annotations

import math

import numpy as np

from handeye_cli.core.board import MARKER_BOARDS, BoardSpec, _filled
from handeye_cli.errors import InputError


def render_texture(self: BoardSpec, px_per_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """Rasterise the printed plate: white margin, black squares, ArUco markers or black circles.

    The resolution is rounded so that a square is a whole number of
    texture pixels and the target origin falls on a pixel boundary, which
    puts every chessboard edge exactly between two texture pixels.

    Parameters
    ----------
    px_per_mm : float
        Requested texture resolution, texture pixels per mm.

    Returns
    -------
    image : ndarray of uint8, shape (H, W)
        The print: 255 white, 0 black; rows run along target y, columns
        along target x. It covers at least ``plate_extent_m()``.
    texture_T : ndarray, shape (3, 3)
        Affine map from target-plane ``(x, y, 1)``, metres, to texture
        pixel coordinates ``(col, row, 1)`` (pixel centres at integers, as
        ``cv2.remap`` expects).

    Raises
    ------
    InputError
        If ``px_per_mm`` is not positive.
    """
    if not px_per_mm > 0:
        raise InputError(f"board: texture resolution must be positive, got {px_per_mm} px/mm")
    px_per_square = max(1, round(self.square_mm * px_per_mm))
    px_per_m = px_per_square / self.square_m
    xmin, ymin, xmax, ymax = self.plate_extent_m()
    # Texture pixel columns of the plate edges, on the grid whose boundaries include x = 0.
    c0, r0 = math.floor(xmin * px_per_m + 1e-9), math.floor(ymin * px_per_m + 1e-9)
    c1, r1 = math.ceil(xmax * px_per_m - 1e-9), math.ceil(ymax * px_per_m - 1e-9)
    texture_T = np.array([[px_per_m, 0.0, -c0 - 0.5], [0.0, px_per_m, -r0 - 0.5], [0.0, 0.0, 1.0]])
    # Integer pixel index relative to the target origin (pixel k spans [k, k + 1) / px_per_m).
    cols = np.arange(c0, c1)
    rows = np.arange(r0, r1)
    image = np.full((rows.size, cols.size), 255, dtype=np.uint8)
    if self.type == "circles_asymmetric":
        _draw_circles(self, image, (cols + 0.5) / px_per_m, (rows + 0.5) / px_per_m, px_per_m)
        return image, texture_T
    if self.type in MARKER_BOARDS:
        _draw_marker_board(self, image, (cols + 0.5) / px_per_m, (rows + 0.5) / px_per_m)
        return image, texture_T
    i = cols // px_per_square
    j = rows // px_per_square
    black = _black_squares(self)
    in_grid = (j[:, None] >= 0) & (j[:, None] < self.squares_y) & (i >= 0) & (i < self.squares_x)
    jj = np.clip(j, 0, self.squares_y - 1)[:, None]
    ii = np.clip(i, 0, self.squares_x - 1)[None, :]
    image[in_grid & black[jj, ii]] = 0
    if self.type == "charuco":
        _draw_markers(self, image, (cols + 0.5) / px_per_m, (rows + 0.5) / px_per_m)
    return image, texture_T


def _black_squares(self: BoardSpec) -> np.ndarray:
    """Which squares print black, shape (squares_y, squares_x) indexed [row, column]."""
    if self.type == "chessboard":
        j, i = np.indices((self.squares_y, self.squares_x))
        black: np.ndarray = (i + j) % 2 == 0
        return black
    # ChArUco: OpenCV's own layout, so that legacy and current patterns both match its detector.
    black = np.ones((self.squares_y, self.squares_x), dtype=bool)
    for column, row, _ in _marker_squares(self):
        black[row, column] = False
    return black


def _marker_squares(self: BoardSpec) -> list[tuple[int, int, int]]:
    """``(column, row, marker id)`` of every ChArUco marker, from OpenCV's board layout."""
    board = self.opencv_charuco_board()
    inset = (self.square_mm - _filled(self.marker_mm)) / 2000.0
    out = []
    for corners, marker_id in zip(board.getObjPoints(), board.getIds().ravel(), strict=True):
        x0, y0 = corners[0][0], corners[0][1]
        out.append((round((x0 - inset) / self.square_m), round((y0 - inset) / self.square_m), int(marker_id)))
    return out


def _draw_markers(self: BoardSpec, image: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
    """Paint the ChArUco markers (``_marker_squares``), centred in their squares."""
    inset = (self.square_m - self.marker_m) / 2
    placed = [(i * self.square_m + inset, j * self.square_m + inset, m) for i, j, m in _marker_squares(self)]
    _paint_markers(self, image, x, y, placed)


def _paint_markers(
    self: BoardSpec, image: np.ndarray, x: np.ndarray, y: np.ndarray, placed: list[tuple[float, float, int]]
) -> None:
    """Paint markers ``(x0 m, y0 m, dictionary id)`` upright with their top-left corner at (x0, y0).

    Each marker's bit cells (``marker_border_bits`` of black border around
    the data bits) are sampled at the texture pixel centres ``x`` (W,) and
    ``y`` (H,), target frame, metres.
    """
    import cv2

    dictionary = self.opencv_dictionary()
    border = self.border_bits
    cells = dictionary.markerSize + 2 * border
    marker_m = self.marker_m
    for x0, y0, marker_id in placed:
        # One pixel per bit cell, looked up below at each texture pixel's centre.
        bits = cv2.aruco.generateImageMarker(dictionary, int(marker_id), cells, borderBits=border)
        cx = np.floor((x - x0) / marker_m * cells).astype(int)
        cy = np.floor((y - y0) / marker_m * cells).astype(int)
        col = np.flatnonzero((cx >= 0) & (cx < cells))
        row = np.flatnonzero((cy >= 0) & (cy < cells))
        image[np.ix_(row, col)] = bits[np.ix_(cy[row], cx[col])]


def _draw_marker_board(self: BoardSpec, image: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
    """A single marker, a GridBoard, or Kalibr's AprilGrid with a black square at every tag corner."""
    s, L = self.square_m, self.marker_m
    col, row = self.marker_cells()
    ids = self.marker_ids()
    _paint_markers(self, image, x, y, [(c * s, r * s, m) for c, r, m in zip(col, row, ids, strict=True)])
    if self.type != "aprilgrid":
        return
    g = s - L
    for k in range(self.squares_x + 1):
        cols = np.flatnonzero((x >= k * s - g) & (x < k * s))
        for j in range(self.squares_y + 1):
            rows = np.flatnonzero((y >= j * s - g) & (y < j * s))
            image[np.ix_(rows, cols)] = 0


def _draw_circles(self: BoardSpec, image: np.ndarray, x: np.ndarray, y: np.ndarray, px_per_m: float) -> None:
    """Paint anti-aliased black circles (grey level from the signed edge distance, one pixel wide)."""
    r = self.marker_m / 2
    for cx, cy, _ in self.object_points():
        col = np.flatnonzero(np.abs(x - cx) <= r + 1 / px_per_m)
        row = np.flatnonzero(np.abs(y - cy) <= r + 1 / px_per_m)
        d = np.hypot(x[col][None, :] - cx, y[row][:, None] - cy)
        coverage = np.clip((r - d) * px_per_m + 0.5, 0.0, 1.0)
        patch = image[np.ix_(row, col)]
        image[np.ix_(row, col)] = np.minimum(patch, np.round(255 * (1 - coverage))).astype(np.uint8)
