"""Calibration-board geometry, and THE target frame (recordings.md, "Boards and the target frame").

The target frame
----------------
* Chessboard and ChArUco: the origin is the outer top-left corner of the
  square grid as printed; x runs along the ``squares_x`` squares of a row,
  y along the ``squares_y`` rows. These are OpenCV ChArUco's
  ``getChessboardCorners()`` coordinates: inner corner ``(i, j)`` (zero-based
  column and row) sits at ``((i + 1) s, (j + 1) s, 0)`` with id
  ``j (squares_x - 1) + i``.
* Asymmetric circle grid: the origin is the first circle's centre and the
  circles are where OpenCV's calibration sample puts them, circle ``j`` of
  row ``i`` at ``((2 j + i mod 2) s, i s, 0)`` with id ``i squares_x + j``.
* ``z = x cross y`` points into the plate, away from the printed face, so a
  camera looking straight at the print (x right, y down, z forward) sees
  ``cam_T_target`` with a rotation close to identity.

Board sizes count squares, never inner corners; the target frame is metres.
OpenCV is imported inside the functions that need it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from handeye_cli.errors import InputError

BOARD_TYPES = ("chessboard", "charuco", "circles_asymmetric")

#: OpenCV's predefined ArUco dictionaries and their marker counts.
DICTIONARY_SIZES = {
    **{f"DICT_{n}X{n}_{count}": count for n in (4, 5, 6, 7) for count in (50, 100, 250, 1000)},
    "DICT_ARUCO_ORIGINAL": 1024,
    "DICT_APRILTAG_16h5": 30,
    "DICT_APRILTAG_25h9": 35,
    "DICT_APRILTAG_36h10": 2320,
    "DICT_APRILTAG_36h11": 587,
    "DICT_ARUCO_MIP_36h12": 250,
}


@dataclass(frozen=True, kw_only=True)
class BoardSpec:
    """A printed calibration plate.

    Parameters
    ----------
    type : str
        ``"chessboard"``, ``"charuco"`` or ``"circles_asymmetric"``.
    squares_x, squares_y : int
        Squares per row and rows of squares (never inner corners). For the
        circle grid: circles per row and number of rows (OpenCV's pattern size).
    square_mm : float
        Square side, or the circle grid's row spacing ``s``, mm.
    marker_mm : float or None
        ArUco marker side (ChArUco, required), or circle diameter (circle grid,
        default half the spacing), mm. Ignored by chessboards.
    dictionary : str or None
        ArUco dictionary name, e.g. ``"DICT_5X5_100"`` (ChArUco, required).
    first_marker_id : int
        Id of the first ArUco marker (ChArUco).
    legacy_pattern : bool
        ChArUco layout of OpenCV < 4.6 for even row counts.
    margin_mm : float or None
        White border around the pattern on the plate, mm; default one square.

    Raises
    ------
    InputError
        On unknown types or dictionaries, non-positive sizes, markers not
        smaller than the squares, or boards symmetric under a half turn.
    """

    type: str  # chessboard | charuco | circles_asymmetric
    squares_x: int  # squares per row (circle grid: circles per row)
    squares_y: int  # rows of squares (circle grid: rows of circles)
    square_mm: float  # square side (circle grid: row spacing), mm
    marker_mm: float | None = None  # ArUco marker side (circle grid: circle diameter), mm
    dictionary: str | None = None  # ArUco dictionary name (ChArUco)
    first_marker_id: int = 0  # id of the first ArUco marker (ChArUco)
    legacy_pattern: bool = False  # pre-4.6 ChArUco layout for even row counts
    margin_mm: float | None = None  # white border around the pattern, mm; default one square

    def __post_init__(self) -> None:
        if self.type not in BOARD_TYPES:
            raise InputError(f"board: unknown type {self.type!r} (known: {', '.join(BOARD_TYPES)})")
        name = f"board ({self.type})"
        for key in ("squares_x", "squares_y", "first_marker_id"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | np.integer):
                raise InputError(f"{name}: {key} must be an integer, got {value!r}")
            object.__setattr__(self, key, int(value))
        if not isinstance(self.legacy_pattern, bool | np.bool_):
            raise InputError(f"{name}: legacy_pattern must be true or false, got {self.legacy_pattern!r}")
        object.__setattr__(self, "legacy_pattern", bool(self.legacy_pattern))
        if self.margin_mm is None:
            object.__setattr__(self, "margin_mm", self.square_mm)
        if self.type == "circles_asymmetric" and self.marker_mm is None:
            object.__setattr__(self, "marker_mm", self.square_mm / 2)
        for key in ("square_mm", "marker_mm", "margin_mm"):
            value = getattr(self, key)
            if value is None:
                continue
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float | np.number)
                or not math.isfinite(value)
            ):
                raise InputError(f"{name}: {key} must be a finite number, got {value!r}")
            object.__setattr__(self, key, float(value))
        if self.square_mm <= 0:
            raise InputError(f"{name}: square_mm must be positive, got {self.square_mm}")
        if self.margin_mm < 0:
            raise InputError(f"{name}: margin_mm must not be negative, got {self.margin_mm}")
        if self.type == "chessboard":
            self._check_chessboard(name)
        elif self.type == "charuco":
            self._check_charuco(name)
        else:
            self._check_circles(name)

    def _check_chessboard(self, name: str) -> None:
        nx, ny = self.squares_x - 1, self.squares_y - 1
        # OpenCV's chessboard detectors need more than two inner corners each way.
        if nx < 3 or ny < 3:
            raise InputError(
                f"{name}: {self.squares_x}x{self.squares_y} squares is too small; "
                "need at least 4 squares each way (3 inner corners)"
            )
        if nx % 2 == ny % 2:
            raise InputError(
                f"{name}: {self.squares_x}x{self.squares_y} squares ({nx}x{ny} inner corners) is symmetric "
                "under a half turn, so its corner order is ambiguous; use one odd and one even "
                f"inner-corner count (e.g. {self.squares_x}x{self.squares_y + 1} squares) or a charuco board"
            )

    def _check_charuco(self, name: str) -> None:
        if self.squares_x < 2 or self.squares_y < 2:
            raise InputError(f"{name}: {self.squares_x}x{self.squares_y} squares; need at least 2 each way")
        if self.dictionary is None:
            raise InputError(f"{name}: dictionary is required (e.g. DICT_5X5_100)")
        if self.dictionary not in DICTIONARY_SIZES:
            raise InputError(
                f"{name}: unknown dictionary {self.dictionary!r} (known: {', '.join(DICTIONARY_SIZES)})"
            )
        if self.marker_mm is None:
            raise InputError(f"{name}: marker_mm is required")
        if not 0 < self.marker_mm < self.square_mm:
            raise InputError(
                f"{name}: marker_mm {self.marker_mm:g} must be positive and smaller than square_mm "
                f"{self.square_mm:g}"
            )
        n_markers = self.squares_x * self.squares_y // 2
        size = DICTIONARY_SIZES[self.dictionary]
        if self.first_marker_id < 0 or self.first_marker_id + n_markers > size:
            raise InputError(
                f"{name}: markers {self.first_marker_id}..{self.first_marker_id + n_markers - 1} "
                f"do not fit {self.dictionary} (ids 0..{size - 1}); lower first_marker_id or use a "
                "larger dictionary"
            )

    def _check_circles(self, name: str) -> None:
        if self.squares_x < 2 or self.squares_y < 3:
            raise InputError(
                f"{name}: {self.squares_x}x{self.squares_y} circles; need at least 2 per row and 3 rows"
            )
        # Half a turn maps row i to row (rows - 1 - i) and x to (2 squares_x - 1) s - x, which
        # flips the row parity; with an even row count the rows' offsets flip too and the
        # grid maps onto itself.
        if self.squares_y % 2 == 0:
            raise InputError(
                f"{name}: {self.squares_x}x{self.squares_y} circles with an even number of rows is "
                f"symmetric under a half turn; use an odd number of rows (e.g. {self.squares_x}x"
                f"{self.squares_y + 1})"
            )
        if not 0 < self.marker_mm < self.square_mm:
            raise InputError(
                f"{name}: circle diameter marker_mm {self.marker_mm:g} must be positive and smaller "
                f"than the spacing square_mm {self.square_mm:g}"
            )

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> BoardSpec:
        """Build from a mapping with the field names as keys (``None`` values mean default).

        Raises
        ------
        InputError
            On unknown or missing keys, or invalid values.
        """
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(d) - set(known))
        if unknown:
            raise InputError(f"board: unknown key {unknown[0]!r} (known: {', '.join(known)})")
        missing = [k for k in ("type", "squares_x", "squares_y", "square_mm") if d.get(k) is None]
        if missing:
            raise InputError(f"board: missing key {missing[0]!r}")
        return cls(**{k: v for k, v in d.items() if v is not None})

    def to_dict(self) -> dict[str, Any]:
        """Plain-type mapping in field order, without ``None`` values."""
        return {k: v for k, v in asdict(self).items() if v is not None}

    @property
    def square_m(self) -> float:
        """Square side (circle grid: row spacing), metres."""
        return self.square_mm / 1000.0

    def object_points(self) -> np.ndarray:
        """Board points in the target frame (module docstring), ordered by id.

        Returns
        -------
        ndarray, shape (N, 3)
            Inner chessboard / ChArUco corners, row-major over y then x, or
            circle centres in OpenCV's asymmetric-grid order; metres, z = 0.
        """
        s = self.square_m
        if self.type == "circles_asymmetric":
            row, col = np.divmod(np.arange(self.squares_x * self.squares_y), self.squares_x)
            x = (2 * col + row % 2) * s
            y = row * s
        else:
            row, col = np.divmod(np.arange((self.squares_x - 1) * (self.squares_y - 1)), self.squares_x - 1)
            x = (col + 1) * s
            y = (row + 1) * s
        return np.column_stack([x, y, np.zeros_like(x, dtype=float)])

    def point_ids(self) -> np.ndarray:
        """Ids of ``object_points()`` rows (ChArUco corner ids; the index for the others), shape (N,)."""
        if self.type == "circles_asymmetric":
            return np.arange(self.squares_x * self.squares_y)
        return np.arange((self.squares_x - 1) * (self.squares_y - 1))

    def _pattern_extent_m(self) -> tuple[float, float, float, float]:
        """Extent of the printed pattern without the margin, target frame, metres."""
        s = self.square_m
        if self.type == "circles_asymmetric":
            r = self.marker_mm / 2000.0
            return (-r, -r, (2 * self.squares_x - 1) * s + r, (self.squares_y - 1) * s + r)
        return (0.0, 0.0, self.squares_x * s, self.squares_y * s)

    def plate_extent_m(self) -> tuple[float, float, float, float]:
        """Printed plate including the margin, ``(xmin, ymin, xmax, ymax)`` in the target frame, metres."""
        m = self.margin_mm / 1000.0
        xmin, ymin, xmax, ymax = self._pattern_extent_m()
        return (xmin - m, ymin - m, xmax + m, ymax + m)

    def opencv_charuco_board(self) -> Any:
        """The matching ``cv2.aruco.CharucoBoard`` (metres, ids from ``first_marker_id``, legacy flag set).

        Raises
        ------
        InputError
            If the board is not a ChArUco board.
        """
        if self.type != "charuco":
            raise InputError(f"board ({self.type}): not a charuco board")
        import cv2

        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        ids = self.first_marker_id + np.arange(self.squares_x * self.squares_y // 2, dtype=np.int32)
        board = cv2.aruco.CharucoBoard(
            (self.squares_x, self.squares_y), self.square_m, self.marker_mm / 1000.0, dictionary, ids
        )
        board.setLegacyPattern(self.legacy_pattern)
        return board

    def render_texture(self, px_per_mm: float) -> tuple[np.ndarray, np.ndarray]:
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
            self._draw_circles(image, (cols + 0.5) / px_per_m, (rows + 0.5) / px_per_m, px_per_m)
            return image, texture_T
        i = cols // px_per_square
        j = rows // px_per_square
        black = self._black_squares()
        in_grid = (j[:, None] >= 0) & (j[:, None] < self.squares_y) & (i >= 0) & (i < self.squares_x)
        jj = np.clip(j, 0, self.squares_y - 1)[:, None]
        ii = np.clip(i, 0, self.squares_x - 1)[None, :]
        image[in_grid & black[jj, ii]] = 0
        if self.type == "charuco":
            self._draw_markers(image, (cols + 0.5) / px_per_m, (rows + 0.5) / px_per_m)
        return image, texture_T

    def _black_squares(self) -> np.ndarray:
        """Which squares print black, shape (squares_y, squares_x) indexed [row, column]."""
        if self.type == "chessboard":
            j, i = np.indices((self.squares_y, self.squares_x))
            return (i + j) % 2 == 0
        # ChArUco: OpenCV's own layout, so that legacy and current patterns both match its detector.
        black = np.ones((self.squares_y, self.squares_x), dtype=bool)
        for i, j, _ in self._marker_squares():
            black[j, i] = False
        return black

    def _marker_squares(self) -> list[tuple[int, int, int]]:
        """``(column, row, marker id)`` of every ChArUco marker, from OpenCV's board layout."""
        board = self.opencv_charuco_board()
        inset = (self.square_mm - self.marker_mm) / 2000.0
        out = []
        for corners, marker_id in zip(board.getObjPoints(), board.getIds().ravel(), strict=True):
            x0, y0 = corners[0][0], corners[0][1]
            out.append(
                (round((x0 - inset) / self.square_m), round((y0 - inset) / self.square_m), int(marker_id))
            )
        return out

    def _draw_markers(self, image: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
        """Paint the ArUco markers, sampling each marker's bit cells at the texture pixel centres.

        ``x`` (W,) and ``y`` (H,) are the pixel-centre coordinates of the
        texture's columns and rows in the target frame, metres.
        """
        import cv2

        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        cells = dictionary.markerSize + 2  # data bits plus a one-cell black border
        marker_m = self.marker_mm / 1000.0
        inset = (self.square_m - marker_m) / 2
        for i, j, marker_id in self._marker_squares():
            # One pixel per bit cell, looked up below at each texture pixel's centre.
            bits = cv2.aruco.generateImageMarker(dictionary, marker_id, cells, borderBits=1)
            cx = np.floor((x - (i * self.square_m + inset)) / marker_m * cells).astype(int)
            cy = np.floor((y - (j * self.square_m + inset)) / marker_m * cells).astype(int)
            col = np.flatnonzero((cx >= 0) & (cx < cells))
            row = np.flatnonzero((cy >= 0) & (cy < cells))
            image[np.ix_(row, col)] = bits[np.ix_(cy[row], cx[col])]

    def _draw_circles(self, image: np.ndarray, x: np.ndarray, y: np.ndarray, px_per_m: float) -> None:
        """Paint anti-aliased black circles (grey level from the signed edge distance, one pixel wide)."""
        r = self.marker_mm / 2000.0
        for cx, cy, _ in self.object_points():
            col = np.flatnonzero(np.abs(x - cx) <= r + 1 / px_per_m)
            row = np.flatnonzero(np.abs(y - cy) <= r + 1 / px_per_m)
            d = np.hypot(x[col][None, :] - cx, y[row][:, None] - cy)
            coverage = np.clip((r - d) * px_per_m + 0.5, 0.0, 1.0)
            patch = image[np.ix_(row, col)]
            image[np.ix_(row, col)] = np.minimum(patch, np.round(255 * (1 - coverage))).astype(np.uint8)
