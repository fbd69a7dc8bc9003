"""Where the corners fell in the image, the spread of board tilts, and choosing views (docs/intrinsics.md).

The image is cut into a 3 x 3 grid named like a keypad (``top-left`` ... ``bottom-right``,
``centre``); a cell with no corner is uncovered: the distortion there is extrapolated. ``select``
picks N views greedily: each step takes the view that adds the most new cells of a finer
8 x 6 grid and new tilt bins (10 deg of tilt times the side the board leans to), so that a long
recording's N views cover the image and the angles.
"""

from __future__ import annotations

import numpy as np

from handeye_cli.core.intrinsics import View

GRID = (3, 3)  # columns, rows of the named coverage cells
_NAMES_ROWS = ("top", "middle", "bottom")
_NAMES_COLS = ("left", "centre", "right")
SELECT_GRID = (8, 6)
TILT_BIN_DEG = 10.0


def cell_name(i: int, j: int) -> str:
    """Keypad name of cell column ``i``, row ``j`` of the 3 x 3 grid."""
    if (i, j) == (1, 1):
        return "centre"
    if j == 1:
        return f"middle-{_NAMES_COLS[i]}"
    if i == 1:
        return _NAMES_ROWS[j]
    return f"{_NAMES_ROWS[j]}-{_NAMES_COLS[i]}"


def _cells(uv: np.ndarray, width: int, height: int, grid: tuple[int, int]) -> np.ndarray:
    cols, rows = grid
    i = np.clip((uv[:, 0] + 0.5) * cols // width, 0, cols - 1).astype(int)
    j = np.clip((uv[:, 1] + 0.5) * rows // height, 0, rows - 1).astype(int)
    out: np.ndarray = j * cols + i
    return out


def empty_cells(
    views: list[View], width: int, height: int, grid: tuple[int, int] = GRID
) -> list[tuple[int, int]]:
    """Cells ``(column, row)`` with no corner of any view."""
    uv = np.concatenate([v.image_px for v in views]) if views else np.zeros((0, 2))
    hit = np.zeros(grid[0] * grid[1], bool)
    hit[_cells(uv, width, height, grid)] = True
    return [(int(k % grid[0]), int(k // grid[0])) for k in np.flatnonzero(~hit)]


def tilts_deg(rvecs: np.ndarray) -> np.ndarray:
    """Angle between each board's normal and the optical axis, deg."""
    from handeye_cli.core import se3

    out = []
    for r in np.asarray(rvecs, float).reshape(-1, 3):
        R = se3.matrix_from_rotvec(r)
        out.append(np.degrees(np.arccos(min(1.0, abs(R[2, 2])))))
    return np.array(out)


def _lean(rvec: np.ndarray) -> int:
    """Which way the board leans: the quadrant of its normal's image-plane direction (0..3)."""
    from handeye_cli.core import se3

    n = se3.matrix_from_rotvec(np.asarray(rvec, float))[:, 2]
    return int((np.arctan2(n[1], n[0]) + np.pi) // (np.pi / 2)) % 4


def select_views(views: list[View], rvecs: np.ndarray, width: int, height: int, n: int) -> list[int]:
    """Indices of ``n`` views covering the image cells and tilt bins best (greedy, module docstring)."""
    if n >= len(views):
        return list(range(len(views)))
    tilts = tilts_deg(rvecs)
    cells = [set(_cells(v.image_px, width, height, SELECT_GRID).tolist()) for v in views]
    bins = [
        (int(t // TILT_BIN_DEG), _lean(r) if t >= TILT_BIN_DEG else 0)
        for t, r in zip(tilts, rvecs, strict=True)
    ]
    covered: set[int] = set()
    seen_bins: dict[tuple[int, int], int] = {}
    chosen: list[int] = []
    left = set(range(len(views)))
    while len(chosen) < n:

        def gain(k: int, covered: set[int] = covered) -> tuple[float, int, int]:
            new_cells = len(cells[k] - covered)
            new_bin = 1.0 / (1 + seen_bins.get(bins[k], 0))
            return (new_cells + 4 * new_bin, len(views[k].image_px), -k)

        best = max(left, key=gain)
        chosen.append(best)
        left.discard(best)
        covered |= cells[best]
        seen_bins[bins[best]] = seen_bins.get(bins[best], 0) + 1
    return sorted(chosen)
