"""Re-indexing a full-grid detection (chessboard, circle grid) to the target frame of ``board.py``.

Detectors return a grid in some order that maps the point set onto itself;
the homography's orientation and the printed colours decide which order is
the target frame's (``reindex_grid``). Numpy in, numpy out; OpenCV inside.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from handeye_cli.core.board import BoardSpec
from handeye_cli.core.camera import CameraModel

# Printed black and white must differ by this many grey levels (of 255) in the image before
# their layout decides the orientation; a real print in a normalised image gives > 100.
_MIN_CONTRAST = 10.0
# Just outside the chessboard pattern, neighbouring samples may differ by this fraction of the
# black-white contrast before the grid is taken to continue there: a larger board gives ~1,
# white margin ~0 (noise), one occluder edge among the samples of an edge less than 1/2.
_MAX_ALTERNATION_BEYOND = 0.5
# ... counting only samples at least this far from the pattern's edge in the image, px.
_MIN_EDGE_CLEARANCE_PX = 2.5


def _reindex_grid(
    grey: np.ndarray,
    corners_px: np.ndarray,
    board: BoardSpec,
    camera: CameraModel,
    rays: np.ndarray | None = None,
) -> tuple[np.ndarray, str | None]:
    """Ids in the target frame of a full-grid detection (chessboard, circle grid).

    The detectors return the grid in some order that maps the point set onto
    itself: each candidate is one such symmetry of ``object_points()``
    (``_grid_symmetries``: for an odd x even chessboard the identity, both
    mirrors and the half turn; for the circle grid the identity and the
    mirror about its middle row). A mirrored assignment shows the camera the back of
    the plate, which the homography's orientation rules out. For the
    chessboard a half turn remains, and the colours decide: square ``(i, j)``
    prints black when ``i + j`` is even, and a half turn flips that when
    the inner-corner counts have odd sum. When their sum is even (a
    half-turn-symmetric board) both readings have the same colours and the
    one returned is arbitrary: ``symmetry.py`` decides. A correctly ordered grid can still
    be the wrong grid: a transposed reading cannot hold the right points
    (rows of the two lengths cannot swap), yet SB sometimes returns one with
    a row invented along the pattern's edge, and it happily returns a
    sub-grid of a board larger than the spec. Both leave a grid one square
    off somewhere, so the chessboard's margin must show plain white just
    outside the pattern (``_alternation_beyond_pattern``).

    ``rays``, ``camera.pixel_rays`` of ``corners_px`` (N, 3), may be given when the caller has
    them (the pose needs them too); they are computed otherwise.

    Returns
    -------
    point_ids : ndarray of int, shape (N,)
        Id of each detected point (row of ``corners_px``).
    reason : str or None
        ``"ambiguous_orientation"``, ``"board_size_mismatch"`` or
        ``"pnp_failed"`` (corners without a ray) when the ids cannot be
        trusted, else None.
    """
    obj_xy = board.object_points()[:, :2]
    if rays is None:
        rays = camera.pixel_rays(corners_px[:, 0], corners_px[:, 1])
    rays = rays[:, :2]
    if not np.all(np.isfinite(rays)):
        return board.point_ids(), "pnp_failed"
    if _two_readings(board):
        return _reindex_two_readings(grey, obj_xy, rays, board, camera)
    candidates = []
    for perm in _board_symmetries(board):
        H = _fit_homography(obj_xy[perm], rays)
        if H is not None and _faces_camera(H, obj_xy):
            candidates.append((perm, H))
    if board.type != "chessboard":
        if len(candidates) != 1:
            return board.point_ids(), "ambiguous_orientation"
        return candidates[0][0], None
    if not candidates:
        return board.point_ids(), "ambiguous_orientation"
    contrasts = [_colour_contrast(grey, H, board, camera) for _, H in candidates]
    best = int(np.argmax(contrasts))
    (perm, H), contrast = candidates[best], contrasts[best]
    if contrast < _MIN_CONTRAST:
        return perm, "ambiguous_orientation"
    if _alternation_beyond_pattern(grey, H, board, camera) > _MAX_ALTERNATION_BEYOND * contrast:
        return perm, "board_size_mismatch"
    return perm, None


def _two_readings(board: BoardSpec) -> bool:
    """A chessboard with the identity, two mirrors and the half turn, the half turn swapping colours.

    Then (``_reindex_two_readings``) a mirror faces the camera exactly when the identity does not
    (a mirror reverses the plane's orientation, about the grid's centre), and the half turn's
    colour contrast is the identity's negated: the interior squares and their sample points map
    onto themselves with the colours swapped.
    """
    if board.type != "chessboard" or board.half_turn_symmetric:
        return False
    return len(_board_symmetries(board)) == 4 and sorted(_symmetry_signs(board)) == [-1, -1, 1, 1]


def _reindex_two_readings(
    grey: np.ndarray, obj_xy: np.ndarray, rays: np.ndarray, board: BoardSpec, camera: CameraModel
) -> tuple[np.ndarray, str | None]:
    """``_reindex_grid`` for ``_two_readings`` boards, with one or two homography fits and one contrast.

    The same decisions as fitting all four symmetries and sampling both facing readings
    (measured on 200 simulated views: the same ids), at 40 % less of the per-frame time.
    """
    perms, signs = _board_symmetries(board), _symmetry_signs(board)
    H = _fit_homography(obj_xy, rays)  # the identity comes first
    if H is None:
        return board.point_ids(), "ambiguous_orientation"
    facing = 1 if _faces_camera(H, obj_xy) else -1
    first, second = (k for k in range(4) if signs[k] == facing)
    if first != 0:
        H = _fit_homography(obj_xy[perms[first]], rays)
        if H is None or not _faces_camera(H, obj_xy):
            return board.point_ids(), "ambiguous_orientation"
    contrast = _colour_contrast(grey, H, board, camera)
    perm = perms[first]
    if contrast == -np.inf:  # no square of one colour in view: neither reading has colours
        return perm, "ambiguous_orientation"
    if contrast < 0:  # the other reading's colours, which the same samples give with the sign turned
        perm, contrast = perms[second], -contrast
        H = _fit_homography(obj_xy[perm], rays)
        if H is None or not _faces_camera(H, obj_xy):
            return board.point_ids(), "ambiguous_orientation"
    if contrast < _MIN_CONTRAST:
        return perm, "ambiguous_orientation"
    if _alternation_beyond_pattern(grey, H, board, camera) > _MAX_ALTERNATION_BEYOND * contrast:
        return perm, "board_size_mismatch"
    return perm, None


@lru_cache(maxsize=16)
def _symmetry_signs(board: BoardSpec) -> tuple[int, ...]:
    """Per ``_board_symmetries`` permutation: +1 for a rotation, -1 for a mirror (its determinant)."""
    p = board.object_points()[:, :2]
    p = p - (p.min(axis=0) + p.max(axis=0)) / 2
    return tuple(
        int(np.sign(np.linalg.det(np.linalg.lstsq(p, p[perm], rcond=None)[0])))
        for perm in _board_symmetries(board)
    )


@lru_cache(maxsize=16)
def _board_symmetries(board: BoardSpec) -> tuple[np.ndarray, ...]:
    """``_grid_symmetries`` of the board's points, computed once per board (it cost ~10 ms a frame)."""
    perms = tuple(_grid_symmetries(board.object_points()[:, :2]))
    for perm in perms:
        perm.setflags(write=False)  # shared by every caller
    return perms


def _grid_symmetries(points_xy: np.ndarray) -> list[np.ndarray]:
    """Permutations ``p`` for which ``points_xy[p]`` is a reflection or rotation of ``points_xy``.

    Tries the eight symmetries of a rectangle about the centre of the
    points' bounding box and keeps those mapping every point onto a point;
    the identity comes first.

    Returns
    -------
    list of ndarray of int, shape (N,)
    """
    centre = (points_xy.min(axis=0) + points_xy.max(axis=0)) / 2
    p = points_xy - centre
    tol = 1e-6 * max(float(np.ptp(points_xy)), 1e-12)
    perms = []
    for swap in (False, True):
        for sx in (1, -1):
            for sy in (1, -1):
                q = p[:, ::-1] if swap else p
                q = q * [sx, sy]
                d = np.linalg.norm(q[:, None, :] - p[None, :, :], axis=-1)
                nearest = np.argmin(d, axis=1)
                if np.all(d[np.arange(len(p)), nearest] < tol) and np.unique(nearest).size == len(p):
                    perms.append(nearest)
    return perms


def _fit_homography(obj_xy: np.ndarray, rays_xy: np.ndarray) -> np.ndarray | None:
    """Least-squares homography from target-plane points (N, 2), m, to normalised rays (N, 2)."""
    import cv2

    H, _ = cv2.findHomography(obj_xy, rays_xy, 0)
    return None if H is None or not np.all(np.isfinite(H)) else H


def _faces_camera(H: np.ndarray, obj_xy: np.ndarray) -> bool:
    """Whether the plane-to-image map keeps orientation, i.e. the camera sees the printed face.

    The Jacobian of ``H`` at a plane point ``p`` has determinant
    ``det(H) / (h_3 . p)^3`` (independent of the scale of ``H``). Seen from the
    printed face (target -z), target x and y appear as image x and y do
    (board.py), so the determinant is positive; from behind, or through a
    mirrored assignment, negative.
    """
    w = H[2] @ np.append(obj_xy.mean(axis=0), 1.0)
    return bool(np.linalg.det(H) / w**3 > 0)


def _plane_to_px(H: np.ndarray, xy: np.ndarray, camera: CameraModel) -> np.ndarray:
    """Distorted pixels (N, 2) of target-plane points (N, 2), m, through homography ``H`` and the lens."""
    h = np.column_stack([xy, np.ones(len(xy))]) @ H.T
    rays = np.column_stack([h[:, :2] / h[:, 2:], np.ones(len(xy))])
    return camera.project(rays)


def _sample(grey: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear grey levels at pixels ``uv`` (N, 2); NaN outside the image."""
    h, w = grey.shape
    u, v = uv[:, 0], uv[:, 1]
    inside = (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)
    out = np.full(len(uv), np.nan)
    u, v = u[inside], v[inside]
    u0 = np.minimum(np.floor(u).astype(int), w - 2)
    v0 = np.minimum(np.floor(v).astype(int), h - 2)
    a, b = u - u0, v - v0
    # only the samples' neighbours in float: converting the whole image cost more than the rest
    g00, g01 = grey[v0, u0].astype(float), grey[v0, u0 + 1].astype(float)
    g10, g11 = grey[v0 + 1, u0].astype(float), grey[v0 + 1, u0 + 1].astype(float)
    out[inside] = (1 - a) * (1 - b) * g00 + a * (1 - b) * g01 + (1 - a) * b * g10 + a * b * g11
    return out


def _square_levels(
    grey: np.ndarray, H: np.ndarray, board: BoardSpec, camera: CameraModel
) -> tuple[np.ndarray, np.ndarray]:
    """Mean grey level of each interior square and whether it prints black.

    Interior squares (not on the pattern's border) are bounded by four
    detected corners, so the homography interpolates there; each is sampled
    at nine points within its central half, away from the blurred edges.
    """
    xy, black = _square_samples(board)
    levels = _sample(grey, _plane_to_px(H, xy, camera)).reshape(black.size, -1)
    # A square with a sample outside the image gives NaN; the caller skips it.
    return levels.mean(axis=1), black


@lru_cache(maxsize=16)
def _square_samples(board: BoardSpec) -> tuple[np.ndarray, np.ndarray]:
    """``_square_levels``' sample points (nine per interior square, (M * 9, 2), m) and which squares are black."""
    s = board.square_m
    j, i = (a.ravel() for a in np.mgrid[1 : board.squares_y - 1, 1 : board.squares_x - 1])
    offsets = np.array([-0.25, 0.0, 0.25]) * s
    dx, dy = (a.ravel() for a in np.meshgrid(offsets, offsets))
    xy = np.column_stack([(((i + 0.5) * s)[:, None] + dx).ravel(), (((j + 0.5) * s)[:, None] + dy).ravel()])
    black = (i + j) % 2 == 0
    for a in (xy, black):
        a.setflags(write=False)  # shared by every caller
    return xy, black


def _colour_contrast(grey: np.ndarray, H: np.ndarray, board: BoardSpec, camera: CameraModel) -> float:
    """Mean grey of the squares this assignment says are white minus those it says are black.

    Returns
    -------
    float
        Grey levels; large and positive for the right assignment, as
        negative for its half turn; -inf if no square of a colour is in view.
    """
    level, black = _square_levels(grey, H, board, camera)
    white, dark = level[~black], level[black]
    white, dark = white[np.isfinite(white)], dark[np.isfinite(dark)]
    if white.size == 0 or dark.size == 0:
        return -np.inf
    return float(np.mean(white) - np.mean(dark))


def _alternation_beyond_pattern(
    grey: np.ndarray, H: np.ndarray, board: BoardSpec, camera: CameraModel
) -> float:
    """How strongly the image alternates just outside the pattern, grey levels.

    Along each of the four edges, one sample sits outside every border
    square, half the margin (at most half a square) beyond the pattern.
    Where the pattern truly ends they all show white paper, and neighbours
    differ by noise and a smooth lighting gradient only; where the detected
    grid is part of a larger board they show its next squares, alternately
    black and white. Comparing neighbours rather than a global threshold
    keeps vignetting out of it.

    Returns
    -------
    float
        Largest mean absolute difference between neighbouring samples on one
        edge; 0 without a margin or without two usable neighbours. Samples
        outside the image or within ``_MIN_EDGE_CLEARANCE_PX`` of the pattern
        (the blur of a thin margin seen from afar) do not count.
    """
    samples = _margin_samples(board)
    if samples is None:
        return 0.0
    points, splits = samples
    # all four edges in one projection and one sampling (per edge, it cost more than the arithmetic)
    uv = _plane_to_px(H, points, camera)
    n_outside = len(points) // 2
    uv, uv_edge = uv[:n_outside], uv[n_outside:]
    levels = _sample(grey, uv)
    levels[np.linalg.norm(uv - uv_edge, axis=1) < _MIN_EDGE_CLEARANCE_PX] = np.nan
    worst = 0.0
    for part in np.split(levels, splits):
        steps = np.abs(np.diff(part))
        steps = steps[np.isfinite(steps)]
        if steps.size >= 2:
            worst = max(worst, float(np.mean(steps)))
    return worst


@lru_cache(maxsize=16)
def _margin_samples(board: BoardSpec) -> tuple[np.ndarray, tuple[int, ...]] | None:
    """``_alternation_beyond_pattern``'s target-plane points, m, or None without a margin.

    The samples outside the pattern, edge after edge, then the same number of points on the
    pattern's edge beside them, (2 M, 2); and where the edges' runs of outside samples split.
    """
    s = board.square_m
    d = min((board.margin_mm or 0.0) / 1000.0, s) / 2  # None only before BoardSpec sets its default
    if d <= 0:
        return None
    cx = (np.arange(board.squares_x) + 0.5) * s
    cy = (np.arange(board.squares_y) + 0.5) * s
    w, h = board.squares_x * s, board.squares_y * s
    edges = [  # (outside, on the edge) per edge of the pattern
        (np.column_stack([cx, np.full_like(cx, -d)]), np.column_stack([cx, np.zeros_like(cx)])),
        (np.column_stack([cx, np.full_like(cx, h + d)]), np.column_stack([cx, np.full_like(cx, h)])),
        (np.column_stack([np.full_like(cy, -d), cy]), np.column_stack([np.zeros_like(cy), cy])),
        (np.column_stack([np.full_like(cy, w + d), cy]), np.column_stack([np.full_like(cy, w), cy])),
    ]
    outside = np.concatenate([o for o, _ in edges])
    points = np.concatenate([outside, np.concatenate([e for _, e in edges])])
    points.setflags(write=False)  # shared by every caller
    return points, tuple(int(k) for k in np.cumsum([len(o) for o, _ in edges])[:-1])
