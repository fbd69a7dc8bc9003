"""Calibration-board geometry, and THE target frame (docs/boards.md).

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
* Marker boards (``aruco_marker``, ``aruco_grid``, ``aprilgrid``): the
  origin is the outer top-left corner of the top-left marker as printed
  (upright), x along a row of ``squares_x`` markers, y down the
  ``squares_y`` rows; marker ``m`` at column ``c``, row ``r`` has its
  corners, in OpenCV's order (top-left, top-right, bottom-right,
  bottom-left of the upright marker), at ``(c p, r p) + (0, 0), (L, 0),
  (L, L), (0, L)`` with pitch ``p = square_mm`` and side ``L = marker_mm``;
  corner ``k`` has point id ``4 m + k``. This is ``cv2.aruco.GridBoard``'s
  frame. For ``aruco_grid`` marker ``m`` is at row-major position ``m``
  (dictionary id ``first_marker_id + m``); for ``aprilgrid`` ``m`` is the
  Kalibr tag index, counted row by row from the bottom-left tag (Kalibr's
  layout), so tag ``m`` sits at column ``m mod squares_x`` and row
  ``squares_y - 1 - m // squares_x`` from the top. Kalibr's own target
  frame has its origin at the bottom-left corner of tag 0, y up and z out
  of the print: ``kalibr_T_target`` (``aprilgrid_kalibr_T_target``) is a
  half turn about x.
* ``z = x cross y`` points into the plate, away from the printed face, so a
  camera looking straight at the print (x right, y down, z forward) sees
  ``cam_T_target`` with a rotation close to identity.

Board sizes count squares (markers for marker boards), never inner corners;
the target frame is metres. Chessboards whose two inner-corner counts are
both odd or both even map onto themselves, colours included, under a half
turn about the pattern's centre
(``half_turn_permutation``): the image alone cannot tell their origin
corner from the opposite one, and ``symmetry.py`` decides over the session.
OpenCV is imported inside the functions that need it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, TypeVar

import numpy as np

from handeye_cli.core.board_kalibr import KALIBR_KEYS, from_kalibr
from handeye_cli.core.board_kalibr import aprilgrid_kalibr_T_target as aprilgrid_kalibr_T_target  # its home
from handeye_cli.errors import InputError

BOARD_TYPES = ("chessboard", "charuco", "circles_asymmetric", "aruco_marker", "aruco_grid", "aprilgrid")
#: Boards whose points are ArUco / AprilTag marker corners.
MARKER_BOARDS = ("aruco_marker", "aruco_grid", "aprilgrid")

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

_T = TypeVar("_T")


def _filled(value: _T | None) -> _T:
    """A field ``__post_init__`` has filled or checked: margin, border bits, a marker board's marker and
    dictionary (the dataclass keeps them optional, as a spec may leave them out)."""
    assert value is not None
    return value


#: Sanity limit on ``squares_x * squares_y`` (issue 12): 100 x 100 is already a large print; a spec that
#: means more sets ``max_squares`` (a million squares would take minutes and gigabytes to render).
MAX_SQUARES = 10_000


@dataclass(frozen=True, kw_only=True)
class BoardSpec:
    """A printed calibration plate.

    Parameters
    ----------
    type : str
        ``"chessboard"``, ``"charuco"``, ``"circles_asymmetric"``,
        ``"aruco_marker"`` (one marker), ``"aruco_grid"``
        (``cv2.aruco.GridBoard``) or ``"aprilgrid"`` (Kalibr's).
    squares_x, squares_y : int
        Squares per row and rows of squares (never inner corners). For the
        circle grid: circles per row and number of rows (OpenCV's pattern size).
        Marker boards: markers per row and rows of markers (1 x 1 for one marker).
    square_mm : float
        Square side, or the circle grid's row spacing ``s``, mm. Marker grids:
        the pitch, marker side plus gap (Kalibr: ``tagSize (1 + tagSpacing)``);
        a single marker: its side.
    marker_mm : float or None
        ArUco marker side (ChArUco and marker boards, required; the black
        border included, Kalibr's ``tagSize``), or circle diameter (circle grid,
        default half the spacing), mm. Ignored by chessboards.
    dictionary : str or None
        Any ``cv2.aruco`` predefined dictionary name, e.g. ``"DICT_5X5_100"``
        (ChArUco and marker boards, required; AprilGrid default
        ``"DICT_APRILTAG_36h11"``).
    first_marker_id : int
        Id of the first marker (ChArUco, grids); a single marker's id.
    marker_border_bits : int or None
        Black border of a marker, in bits: 1 (OpenCV's default), 2 for
        Kalibr's AprilGrid (its ``blackTagBorder``).
    legacy_pattern : bool
        ChArUco layout of OpenCV < 4.6 for even row counts.
    margin_mm : float or None
        White border around the pattern on the plate, mm; default one square.
    max_squares : int
        Sanity limit on ``squares_x * squares_y`` (``MAX_SQUARES``, 10000 by
        default): a larger board is refused unless its spec raises this.

    Raises
    ------
    InputError
        On unknown types or dictionaries, non-positive sizes, markers not
        smaller than the squares, more than ``max_squares`` squares, or square
        chessboards (ambiguous under a quarter turn).
    """

    type: str  # one of BOARD_TYPES
    squares_x: int  # squares per row (circle grid: circles per row; marker boards: markers per row)
    squares_y: int  # rows of squares (circle grid: rows of circles; marker boards: rows of markers)
    square_mm: float  # square side (circle grid: row spacing; marker grids: pitch), mm
    marker_mm: float | None = None  # ArUco marker side (circle grid: circle diameter), mm
    dictionary: str | None = None  # ArUco dictionary name (ChArUco, marker boards)
    first_marker_id: int = 0  # id of the first ArUco marker (ChArUco, grids; the single marker's id)
    legacy_pattern: bool = False  # pre-4.6 ChArUco layout for even row counts
    margin_mm: float | None = None  # white border around the pattern, mm; default one square
    marker_border_bits: int | None = None  # marker black border, bits; default 1 (AprilGrid 2)
    max_squares: int = MAX_SQUARES  # sanity limit on squares_x * squares_y (issue 12); raise it to allow more

    def __post_init__(self) -> None:
        if self.type not in BOARD_TYPES:
            raise InputError(f"board: unknown type {self.type!r} (known: {', '.join(BOARD_TYPES)})")
        name = f"board ({self.type})"
        self._coerce_counts(name)
        self._coerce_lengths(name)
        self._check_ranges(name)
        if self.type == "chessboard":
            self._check_chessboard(name)
        elif self.type == "charuco":
            self._check_charuco(name)
        elif self.type in MARKER_BOARDS:
            self._check_markers(name)
        else:
            self._check_circles(name)

    def _coerce_counts(self, name: str) -> None:
        """Defaults of the marker border and AprilGrid dictionary; integers and the legacy flag checked."""
        if self.marker_border_bits is None:
            object.__setattr__(self, "marker_border_bits", 2 if self.type == "aprilgrid" else 1)
        if self.type == "aprilgrid" and self.dictionary is None:
            object.__setattr__(self, "dictionary", "DICT_APRILTAG_36h11")
        for key in ("squares_x", "squares_y", "first_marker_id", "marker_border_bits", "max_squares"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | np.integer):
                raise InputError(f"{name}: {key} must be an integer, got {value!r}")
            object.__setattr__(self, key, int(value))
        if not isinstance(self.legacy_pattern, bool | np.bool_):
            raise InputError(f"{name}: legacy_pattern must be true or false, got {self.legacy_pattern!r}")
        object.__setattr__(self, "legacy_pattern", bool(self.legacy_pattern))

    def _coerce_lengths(self, name: str) -> None:
        """Defaults of the margin (one square) and of the asymmetric circle size; lengths as floats."""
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

    def _check_ranges(self, name: str) -> None:
        if self.square_mm <= 0:
            raise InputError(f"{name}: square_mm must be positive, got {self.square_mm}")
        if _filled(self.margin_mm) < 0:
            raise InputError(f"{name}: margin_mm must not be negative, got {self.margin_mm}")
        if self.max_squares < 1:
            raise InputError(f"{name}: max_squares must be positive, got {self.max_squares}")
        if self.squares_x * self.squares_y > self.max_squares:
            raise InputError(
                f"{name}: {self.squares_x}x{self.squares_y} squares: at most {self.max_squares} squares "
                f"(a sanity limit; max_squares: {self.squares_x * self.squares_y} in the board spec allows it)"
            )
        if not 1 <= _filled(self.marker_border_bits) <= 4:
            raise InputError(f"{name}: marker_border_bits must be 1..4, got {self.marker_border_bits}")

    def _check_chessboard(self, name: str) -> None:
        nx, ny = self.squares_x - 1, self.squares_y - 1
        # OpenCV's chessboard detectors need more than two inner corners each way.
        if nx < 3 or ny < 3:
            raise InputError(
                f"{name}: {self.squares_x}x{self.squares_y} squares is too small; "
                "need at least 4 squares each way (3 inner corners)"
            )
        if nx == ny:
            raise InputError(
                f"{name}: {self.squares_x}x{self.squares_y} squares is square, so even a quarter turn maps "
                "it onto itself and its corner order is ambiguous; use a board with different counts "
                f"(e.g. {self.squares_x}x{self.squares_y + 1} squares) or a charuco board"
            )

    def _check_dictionary(self, name: str) -> None:
        if self.dictionary is None:
            raise InputError(f"{name}: dictionary is required (e.g. DICT_5X5_100)")
        if self.dictionary not in DICTIONARY_SIZES:
            raise InputError(
                f"{name}: unknown dictionary {self.dictionary!r} (known: {', '.join(DICTIONARY_SIZES)})"
            )
        if self.marker_mm is None:
            raise InputError(f"{name}: marker_mm is required")

    def _check_ids_fit(self, name: str, n_markers: int) -> None:
        size = DICTIONARY_SIZES[_filled(self.dictionary)]
        if self.first_marker_id < 0 or self.first_marker_id + n_markers > size:
            raise InputError(
                f"{name}: markers {self.first_marker_id}..{self.first_marker_id + n_markers - 1} "
                f"do not fit {self.dictionary} (ids 0..{size - 1}); lower first_marker_id or use a "
                "larger dictionary"
            )

    def _check_charuco(self, name: str) -> None:
        if self.squares_x < 2 or self.squares_y < 2:
            raise InputError(f"{name}: {self.squares_x}x{self.squares_y} squares; need at least 2 each way")
        self._check_dictionary(name)
        if not 0 < _filled(self.marker_mm) < self.square_mm:
            raise InputError(
                f"{name}: marker_mm {self.marker_mm:g} must be positive and smaller than square_mm "
                f"{self.square_mm:g}"
            )
        self._check_ids_fit(name, self.squares_x * self.squares_y // 2)

    def _check_markers(self, name: str) -> None:
        if self.type == "aruco_marker" and (self.squares_x, self.squares_y) != (1, 1):
            raise InputError(f"{name}: a single marker is 1x1, got {self.squares_x}x{self.squares_y}")
        if self.squares_x < 1 or self.squares_y < 1:
            raise InputError(f"{name}: {self.squares_x}x{self.squares_y} markers; need at least 1 each way")
        self._check_dictionary(name)
        if not 0 < _filled(self.marker_mm) <= self.square_mm or (
            self.type != "aruco_marker" and self.marker_mm == self.square_mm
        ):
            raise InputError(
                f"{name}: marker_mm {self.marker_mm:g} must be positive and smaller than the pitch "
                f"square_mm {self.square_mm:g} (marker side plus gap)"
            )
        self._check_ids_fit(name, self.squares_x * self.squares_y)

    def _check_circles(self, name: str) -> None:
        if self.squares_x < 2 or self.squares_y < 3:
            raise InputError(
                f"{name}: {self.squares_x}x{self.squares_y} circles; need at least 2 per row and 3 rows"
            )
        # Half a turn maps row i to row (rows - 1 - i) and x to (2 squares_x - 1) s - x, which
        # flips the row parity; with an even row count the rows' offsets flip too and the
        # grid maps onto itself. OpenCV's circle-grid finder misreads such grids (measured: 13 mm /
        # 25 deg off at some yaws), so they are refused rather than disambiguated.
        if self.squares_y % 2 == 0:
            raise InputError(
                f"{name}: {self.squares_x}x{self.squares_y} circles with an even number of rows is "
                f"symmetric under a half turn; use an odd number of rows (e.g. {self.squares_x}x"
                f"{self.squares_y + 1})"
            )
        if not 0 < _filled(self.marker_mm) < self.square_mm:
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
        if any(k in d for k in KALIBR_KEYS):
            d = from_kalibr(d)
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(d) - set(known))
        if unknown:
            raise InputError(f"board: unknown key {unknown[0]!r} (known: {', '.join(known)})")
        if d.get("type") == "aruco_marker":
            d = {"squares_x": 1, "squares_y": 1, "square_mm": d.get("marker_mm"), **d}
        missing = [k for k in ("type", "squares_x", "squares_y", "square_mm") if d.get(k) is None]
        if missing:
            raise InputError(f"board: missing key {missing[0]!r}")
        return cls(**{k: v for k, v in d.items() if v is not None})

    def to_dict(self) -> dict[str, Any]:
        """Plain-type mapping in field order, without ``None`` values, a default border width or limit."""
        out = {k: v for k, v in asdict(self).items() if v is not None}
        if out["marker_border_bits"] == (2 if self.type == "aprilgrid" else 1):
            del out["marker_border_bits"]
        if out["max_squares"] == MAX_SQUARES:
            del out["max_squares"]
        return out

    @property
    def square_m(self) -> float:
        """Square side (circle grid: row spacing), metres."""
        return self.square_mm / 1000.0

    @property
    def border_bits(self) -> int:
        """``marker_border_bits`` as ``__post_init__`` filled it in: 1 (OpenCV's), 2 for an AprilGrid."""
        return _filled(self.marker_border_bits)

    @property
    def marker_m(self) -> float:
        """Marker side (circle grid: circle diameter), metres; boards with markers or circles only."""
        if self.marker_mm is None:
            raise InputError(f"board ({self.type}): has no markers or circles")
        return self.marker_mm / 1000.0

    def object_points(self) -> np.ndarray:
        """Board points in the target frame (module docstring), ordered by id.

        Returns
        -------
        ndarray, shape (N, 3)
            Inner chessboard / ChArUco corners, row-major over y then x, or
            circle centres in OpenCV's asymmetric-grid order; metres, z = 0.
        """
        s = self.square_m
        if self.type in MARKER_BOARDS:
            col, row = self.marker_cells()
            corner = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) * self.marker_m
            xy = (np.column_stack([col, row]) * s)[:, None, :] + corner[None]
            return np.column_stack([xy.reshape(-1, 2), np.zeros(4 * col.size)])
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
        if self.type in MARKER_BOARDS:
            return np.arange(4 * self.squares_x * self.squares_y)
        if self.type == "circles_asymmetric":
            return np.arange(self.squares_x * self.squares_y)
        return np.arange((self.squares_x - 1) * (self.squares_y - 1))

    def marker_cells(self) -> tuple[np.ndarray, np.ndarray]:
        """Column and row (from the top-left) of marker ``m`` of a marker board, shapes (M,), (M,).

        ``aruco_grid``: row-major from the top-left, as ``cv2.aruco.GridBoard``;
        ``aprilgrid``: Kalibr's tag order, row by row from the bottom-left.
        """
        m = np.arange(self.squares_x * self.squares_y)
        row, col = np.divmod(m, self.squares_x)
        if self.type == "aprilgrid":
            row = self.squares_y - 1 - row
        return col, row

    def marker_ids(self) -> np.ndarray:
        """Dictionary id of marker ``m`` (marker boards; ChArUco: OpenCV's order), shape (M,)."""
        n = (
            self.squares_x * self.squares_y // 2
            if self.type == "charuco"
            else self.squares_x * self.squares_y
        )
        return self.first_marker_id + np.arange(n)

    @property
    def half_turn_symmetric(self) -> bool:
        """The points map onto themselves under a half turn, so an image cannot fix the origin corner."""
        return self.half_turn_permutation() is not None

    def half_turn_permutation(self) -> np.ndarray | None:
        """``p`` with ``object_points()[p[k]]`` the half turn of point ``k`` about the pattern centre.

        A chessboard with both inner-corner counts odd or both even; None for
        every other board (their colours, markers or layout tell the turn
        apart; circle grids with an even row count are refused).
        """
        if self.type != "chessboard" or (self.squares_x - 1) % 2 != (self.squares_y - 1) % 2:
            return None
        xy = self.object_points()[:, :2]
        centre = (xy.min(axis=0) + xy.max(axis=0)) / 2
        turned = 2 * centre - xy
        d = np.linalg.norm(turned[:, None, :] - xy[None, :, :], axis=-1)
        perm: np.ndarray = np.argmin(d, axis=1)
        assert np.all(d[np.arange(len(xy)), perm] < 1e-9) and np.unique(perm).size == len(xy)
        return perm

    def half_turn_T(self) -> np.ndarray:
        """``F``, the half turn about the pattern centre's normal, (4, 4): ``F @ p_k = p_{perm[k]}``."""
        xy = self.object_points()[:, :2]
        c = (xy.min(axis=0) + xy.max(axis=0)) / 2
        F = np.diag([-1.0, -1.0, 1.0, 1.0])
        F[:2, 3] = 2 * c
        return F

    def _pattern_extent_m(self) -> tuple[float, float, float, float]:
        """Extent of the printed pattern without the margin, target frame, metres."""
        s = self.square_m
        if self.type == "circles_asymmetric":
            r = self.marker_m / 2
            return (-r, -r, (2 * self.squares_x - 1) * s + r, (self.squares_y - 1) * s + r)
        if self.type in MARKER_BOARDS:
            L = self.marker_m
            w, h = (self.squares_x - 1) * s + L, (self.squares_y - 1) * s + L
            g = s - L if self.type == "aprilgrid" else 0.0  # Kalibr's corner squares lie outside
            return (-g, -g, w + g, h + g)
        return (0.0, 0.0, self.squares_x * s, self.squares_y * s)

    def plate_extent_m(self) -> tuple[float, float, float, float]:
        """Printed plate including the margin, ``(xmin, ymin, xmax, ymax)`` in the target frame, metres."""
        m = _filled(self.margin_mm) / 1000.0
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

        dictionary = self.opencv_dictionary()
        ids = self.first_marker_id + np.arange(self.squares_x * self.squares_y // 2, dtype=np.int32)
        board = cv2.aruco.CharucoBoard(
            (self.squares_x, self.squares_y), self.square_m, self.marker_m, dictionary, ids
        )
        board.setLegacyPattern(self.legacy_pattern)
        return board

    def opencv_dictionary(self) -> Any:
        """The ``cv2.aruco.Dictionary`` of the markers (ChArUco, marker boards)."""
        import cv2

        return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, _filled(self.dictionary)))

    def opencv_board(self) -> Any:
        """A ``cv2.aruco.Board`` of the markers in the target frame (marker boards; ChArUco's own)."""
        import cv2

        if self.type == "charuco":
            return self.opencv_charuco_board()
        if self.type not in MARKER_BOARDS:
            raise InputError(f"board ({self.type}): not a marker board")
        obj = self.object_points().reshape(-1, 4, 3).astype(np.float32)
        ids = self.marker_ids().astype(np.int32)
        return cv2.aruco.Board(list(obj), self.opencv_dictionary(), ids)

    def render_texture(self, px_per_mm: float) -> tuple[np.ndarray, np.ndarray]:
        """Rasterise the printed plate (``board_print.render_texture``): white margin, black ink.

        Returns ``(image, texture_T)``: the uint8 print (rows along target y,
        columns along target x, covering ``plate_extent_m()``) and the affine
        map from target-plane ``(x, y, 1)``, metres, to texture pixels
        ``(col, row, 1)``. Raises InputError if ``px_per_mm`` is not positive.
        """
        from handeye_cli.core.board_print import render_texture

        return render_texture(self, px_per_mm)
