"""The geometry of ``render.py``: which sample of the image sees which point of the plate.

Every sample's ray goes through the camera model including distortion
(``CameraModel.pixel_rays``) and meets the plate plane ``z = 0`` of the target
frame (``board.py``). The rays depend on the intrinsics alone, so they are
computed once per camera (``camera_rays``) and every pose of a recording reuses
them; ``sample_geometry`` then intersects them with the plate of one pose.
Numpy in, numpy out; OpenCV is imported inside the functions.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from handeye_cli.core.camera import CameraModel
from handeye_cli.core.lru import LRU

# Rays are back-projected exactly on a grid every RAY_GRID_STEP samples and
# interpolated linearly in between, since Newton's method on every sample of a
# 1920x1080 frame takes seconds. The distortion inverse is smooth, except
# near the edge of a lens model's valid field: grid cells whose estimated
# interpolation error exceeds _RAY_INTERP_TOL_PX are back-projected exactly
# instead. A power-of-two step keeps cv2.resize's interpolation weights exact.
RAY_GRID_STEP = 4
_RAY_INTERP_TOL_PX = 0.01
# Sample rows per strip in the geometry pass (a multiple of RAY_GRID_STEP).
_CHUNK_ROWS = 32
# Sample columns per block of the geometry pass's cull (``_blocks_near_plate``).
_BLOCK_COLS = 128
# The cull widens the plate's outline in normalised ray coordinates by this (1e-6 is 1e-3 px at
# f = 1000 px), far beyond the rounding of the plane intersection: no sample it drops could hit.
_CULL_MARGIN = 1e-6


@dataclasses.dataclass(frozen=True)
class CameraRays:
    """Normalised ray coordinates of every sample of one camera at one supersampling (read-only).

    ``grid`` is ``_ray_grid``'s coarse grid (Gy, Gx, 2); ``x`` and ``y`` (hs, ws), float64,
    are the rays of the samples, interpolated on the grid and exact in ``_exact_cells``.
    ``bounds`` (strips, blocks, 4) holds ``min x, max x, min y, max y`` over each block of
    ``_CHUNK_ROWS`` x ``_BLOCK_COLS`` samples, NaN rays left out (+inf, -inf when all are NaN).
    """

    grid: np.ndarray
    x: np.ndarray
    y: np.ndarray
    bounds: np.ndarray


# The rays of a camera depend on its intrinsics only, not on the pose: every frame of a
# recording reuses them (``camera_rays``). 78 MB per 1280x960 camera at supersample 2;
# a few cameras are kept, the least recently used dropped.
_RAY_CACHE_SIZE = 4
_RAY_CACHE: LRU[CameraRays] = LRU(_RAY_CACHE_SIZE)


def _ray_grid(camera: CameraModel, supersample: int) -> np.ndarray:
    """Exact rays on a coarse grid of samples, one grid step beyond each image edge.

    Sample ``j`` of the supersampled image sits at pixel coordinate
    ``(j + 0.5) / supersample - 0.5``. Grid node ``k`` (from -1) sits at
    sample ``(k + 0.5) * step - 0.5``: exactly where ``cv2.resize`` by the
    factor ``step`` expects it, so resizing the padded grid and cropping
    ``step`` samples from the top-left interpolates every sample between grid
    nodes, never beyond them.

    Returns
    -------
    ndarray, shape (Gy, Gx, 2)
        Normalised ray coordinates ``(x, y)`` (z = 1) at the grid nodes; NaN
        for fisheye pixels beyond 90 deg.
    """
    step = RAY_GRID_STEP
    ws, hs = camera.width_px * supersample, camera.height_px * supersample
    # Nodes -1 .. ceil(n / step): one beyond each edge.
    grid_x = (np.arange(-1, -(-ws // step) + 1) + 0.5) * step - 0.5
    grid_y = (np.arange(-1, -(-hs // step) + 1) + 0.5) * step - 0.5
    u, v = np.meshgrid((grid_x + 0.5) / supersample - 0.5, (grid_y + 0.5) / supersample - 0.5)
    rays = camera.pixel_rays(u.ravel(), v.ravel())
    return rays[:, :2].reshape(grid_y.size, grid_x.size, 2)


def _exact_cells(camera: CameraModel, ray_grid: np.ndarray) -> np.ndarray:
    """Grid cells where linear interpolation of the rays is not good enough.

    Linear interpolation errs by at most an eighth of the second difference
    across a cell, per axis; converted to pixels with the focal length.

    Returns
    -------
    ndarray of bool, shape (Gy - 1, Gx - 1)
        True for cells whose bound exceeds ``_RAY_INTERP_TOL_PX`` or that
        touch a node without a ray (NaN), whose neighbours may still have one.
    """
    d2 = np.zeros(ray_grid.shape[:2])
    for axis in (0, 1):
        g = np.moveaxis(ray_grid, axis, 0)
        second = np.zeros(g.shape[:2])
        second[1:-1] = np.max(np.abs(g[2:] - 2 * g[1:-1] + g[:-2]), axis=-1)
        second[0], second[-1] = second[1], second[-2]
        d2 += np.moveaxis(second, 0, axis)
    with np.errstate(invalid="ignore"):
        node_ok = d2 * max(camera.K[0, 0], camera.K[1, 1]) / 8 <= _RAY_INTERP_TOL_PX
    result: np.ndarray = ~(node_ok[:-1, :-1] & node_ok[1:, :-1] & node_ok[:-1, 1:] & node_ok[1:, 1:])
    return result


def camera_rays(camera: CameraModel, supersample: int) -> CameraRays:
    """The rays of every sample of ``camera``, computed once per intrinsics and kept (``_RAY_CACHE``).

    Keyed by the values of the camera's fields but its id (two equal models share their rays),
    so a camera read again from a file finds them too.
    """
    key = (supersample,) + tuple(
        (f.name, v.dtype.str, v.shape, v.tobytes()) if isinstance(v, np.ndarray) else (f.name, v)
        for f in dataclasses.fields(camera)
        if f.name != "camera_id"
        for v in (getattr(camera, f.name),)
    )
    cached = _RAY_CACHE.get(key)
    if cached is not None:
        return cached
    grid = _ray_grid(camera, supersample)
    x, y = _sample_rays(camera, supersample, grid)
    bounds = _block_bounds(x, y)
    for a in (grid, x, y, bounds):
        a.setflags(write=False)
    rays = CameraRays(grid=grid, x=x, y=y, bounds=bounds)
    _RAY_CACHE.put(key, rays)
    return rays


def _sample_rays(
    camera: CameraModel, supersample: int, ray_grid: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Normalised ray coordinates ``x``, ``y`` of every sample, float64 (hs, ws); NaN where no ray.

    Interpolates ``ray_grid`` in strips of ``_CHUNK_ROWS`` sample rows; each strip resizes only
    the grid rows around it, which gives the same values as resizing the whole grid (the strip
    never reads past its first or last grid row, see ``_ray_grid``). Samples in ``_exact_cells``
    get their rays from ``camera.pixel_rays`` directly.
    """
    import cv2

    step = RAY_GRID_STEP
    ws, hs = camera.width_px * supersample, camera.height_px * supersample
    exact = _exact_cells(camera, ray_grid)
    # Array node n sits at sample (n - 0.5) step - 0.5: sample j is in cell floor((j + 0.5) / step + 0.5).
    cell_col = np.floor((np.arange(ws) + 0.5) / step + 0.5).astype(int)
    cell_row = np.floor((np.arange(hs) + 0.5) / step + 0.5).astype(int)
    x = np.empty((hs, ws))
    y = np.empty((hs, ws))
    for r0 in range(0, hs, _CHUNK_ROWS):
        r1 = min(r0 + _CHUNK_ROWS, hs)
        # Padded sample rows r0 + step .. r1 + step - 1 lie between grid rows r0 / step and
        # ceil(r1 / step) + 1.
        k0, k1 = r0 // step, -(-r1 // step) + 1
        strip = cv2.resize(
            ray_grid[k0 : k1 + 1],
            (ray_grid.shape[1] * step, (k1 - k0 + 1) * step),
            interpolation=cv2.INTER_LINEAR,
        )
        rows = slice(r0 + step - k0 * step, r1 + step - k0 * step)
        x[r0:r1] = strip[rows, step : step + ws, 0]
        y[r0:r1] = strip[rows, step : step + ws, 1]
        if exact[cell_row[r0] : cell_row[r1 - 1] + 1].any():
            redo_row, redo_col = np.nonzero(exact[np.ix_(cell_row[r0:r1], cell_col)])
            redo = camera.pixel_rays(
                (redo_col + 0.5) / supersample - 0.5, (redo_row + r0 + 0.5) / supersample - 0.5
            )
            x[redo_row + r0, redo_col] = redo[:, 0]
            y[redo_row + r0, redo_col] = redo[:, 1]
    return x, y


def _block_bounds(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``min x, max x, min y, max y`` of the finite rays in each block of samples (``CameraRays.bounds``)."""
    hs, ws = x.shape
    n_strips, n_blocks = -(-hs // _CHUNK_ROWS), -(-ws // _BLOCK_COLS)
    bounds = np.empty((n_strips, n_blocks, 4))
    for i, a in enumerate((x, y)):
        padded = np.full((n_strips * _CHUNK_ROWS, n_blocks * _BLOCK_COLS), np.nan)
        padded[:hs, :ws] = a
        blocks = padded.reshape(n_strips, _CHUNK_ROWS, n_blocks, _BLOCK_COLS)
        # fmin and fmax skip NaN; a block of NaN alone stays NaN, then never overlaps anything.
        lo = np.fmin.reduce(np.fmin.reduce(blocks, axis=3), axis=1)
        hi = np.fmax.reduce(np.fmax.reduce(blocks, axis=3), axis=1)
        bounds[..., 2 * i] = np.where(np.isnan(lo), np.inf, lo)
        bounds[..., 2 * i + 1] = np.where(np.isnan(hi), -np.inf, hi)
    return bounds


def _blocks_near_plate(
    bounds: np.ndarray, target_T_cam: np.ndarray, plate_extent: tuple[float, float, float, float]
) -> np.ndarray:
    """Which blocks of samples may hold a ray that meets the plate, bool (strips, blocks).

    With the whole plate in front of the camera, the rays that meet it, as ``(x, y)`` at
    ``z = 1``, fill the convex quadrilateral of its projected corners (a perspective map of a
    rectangle wholly in front keeps it convex); a block whose rays' bounds miss that
    quadrilateral's box, widened by ``_CULL_MARGIN``, holds no hit. A plate reaching to or
    behind the camera's plane ``z = 0`` culls nothing.
    """
    xmin, ymin, xmax, ymax = plate_extent
    corners = np.array([[xmin, ymin, 0.0], [xmax, ymin, 0.0], [xmax, ymax, 0.0], [xmin, ymax, 0.0]])
    M, o = target_T_cam[:3, :3], target_T_cam[:3, 3]
    in_cam = (corners - o) @ M  # M^T (p - o), row-wise
    if not np.all(in_cam[:, 2] > 1e-6):
        return np.ones(bounds.shape[:2], dtype=bool)
    q = in_cam[:, :2] / in_cam[:, 2:]
    margin = _CULL_MARGIN * max(1.0, float(np.abs(q).max()))
    (qx0, qy0), (qx1, qy1) = q.min(axis=0) - margin, q.max(axis=0) + margin
    b = bounds
    near: np.ndarray = (b[..., 0] <= qx1) & (b[..., 1] >= qx0) & (b[..., 2] <= qy1) & (b[..., 3] >= qy0)
    return near


def sample_geometry(
    rays: CameraRays,
    target_T_cam: np.ndarray,
    texture_T: np.ndarray,
    plate_extent: tuple[float, float, float, float],
) -> tuple[np.ndarray, np.ndarray, tuple[slice, slice] | None]:
    """Texture coordinates of the samples on the plate and whether each sample's ray hits it.

    Works in strips of ``_CHUNK_ROWS`` sample rows so that the float64 temporaries stay
    in cache, and within each strip only on the columns of the blocks that
    ``_blocks_near_plate`` keeps (the others hold no hit).

    Returns
    -------
    tex_map : ndarray of float32, shape (hs, ws, 2)
        Texture pixel coordinates ``(col, row)``, for ``cv2.remap``: exact within each
        strip's span of hit columns, zero elsewhere.
    hit : ndarray of bool, shape (hs, ws)
        The sample's ray meets the plate (within ``plate_extent``) ahead of the camera.
    box : (rows, cols) slices or None
        The smallest box of samples holding every hit; None without a hit.
    """
    hs, ws = rays.x.shape
    xmin, ymin, xmax, ymax = plate_extent
    near = _blocks_near_plate(rays.bounds, target_T_cam, plate_extent)
    tex_map = np.zeros((hs, ws, 2), dtype=np.float32)
    hit = np.zeros((hs, ws), dtype=bool)
    row_lo, row_hi, col_lo, col_hi = hs, -1, ws, -1
    for strip in np.flatnonzero(near.any(axis=1)):
        r0 = int(strip) * _CHUNK_ROWS
        r1 = min(r0 + _CHUNK_ROWS, hs)
        blocks = np.flatnonzero(near[strip])
        b0, b1 = int(blocks[0]) * _BLOCK_COLS, min((int(blocks[-1]) + 1) * _BLOCK_COLS, ws)
        px, py, ahead = _plane_points(rays.x[r0:r1, b0:b1], rays.y[r0:r1, b0:b1], target_T_cam)
        strip_hit = ahead & (px >= xmin) & (px <= xmax) & (py >= ymin) & (py <= ymax)
        hit[r0:r1, b0:b1] = strip_hit
        cols = np.flatnonzero(strip_hit.any(axis=0))
        if cols.size:
            c0, c1 = int(cols[0]), int(cols[-1]) + 1
            tex_map[r0:r1, b0 + c0 : b0 + c1] = _texture_coords(px[:, c0:c1], py[:, c0:c1], texture_T)
            hit_rows = np.flatnonzero(strip_hit[:, c0:c1].any(axis=1))
            row_lo, row_hi = min(row_lo, r0 + int(hit_rows[0])), max(row_hi, r0 + int(hit_rows[-1]))
            col_lo, col_hi = min(col_lo, b0 + c0), max(col_hi, b0 + c1 - 1)
    box = (slice(row_lo, row_hi + 1), slice(col_lo, col_hi + 1)) if row_hi >= 0 else None
    return tex_map, hit, box


def _plane_points(
    x: np.ndarray, y: np.ndarray, target_T_cam: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where rays ``(x, y, 1)`` from the camera centre meet the target plane ``z = 0``.

    A ray ``r`` in cam is ``d = M r`` in target (``M = target_R_cam``); from the
    centre ``o`` it meets the plane at ``o + t d`` with ``t = -o_z / d_z``, so the
    homogeneous plane point is ``(o_x d_z - o_z d_x, o_y d_z - o_z d_y, d_z)``.

    Parameters
    ----------
    x, y : ndarray
        Normalised ray coordinates in the cam frame (same shape).
    target_T_cam : ndarray, shape (4, 4)
        Camera in the target frame, metres.

    Returns
    -------
    px, py : ndarray of float64, shape like ``x``
        Target-frame x and y of the intersection, metres (meaningless where
        ``ahead`` is False).
    ahead : ndarray of bool
        ``t > 0``: the plane lies ahead along the ray (False for NaN rays).
    """
    M = target_T_cam[:3, :3]
    o = target_T_cam[:3, 3]
    H = np.stack([o[0] * M[2] - o[2] * M[0], o[1] * M[2] - o[2] * M[1], M[2]])
    w = H[2, 0] * x + H[2, 1] * y + H[2, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_w = 1.0 / w
        px = (H[0, 0] * x + H[0, 1] * y + H[0, 2]) * inv_w
        py = (H[1, 0] * x + H[1, 1] * y + H[1, 2]) * inv_w
        ahead = w * -o[2] > 0
    return px, py, ahead


def _texture_coords(px: np.ndarray, py: np.ndarray, texture_T: np.ndarray) -> np.ndarray:
    """Texture pixel coordinates ``(col, row)`` of target-plane points, float32 (..., 2) for cv2.remap."""
    A = np.asarray(texture_T, dtype=float)
    tex_map = np.empty(px.shape + (2,), dtype=np.float32)
    tex_map[..., 0] = A[0, 0] * px + A[0, 1] * py + A[0, 2]
    tex_map[..., 1] = A[1, 0] * px + A[1, 1] * py + A[1, 2]
    return tex_map


def texture_lod(
    ray_grid: np.ndarray,
    target_T_cam: np.ndarray,
    texture_T: np.ndarray,
    plate_extent: tuple[float, float, float, float],
) -> np.ndarray:
    """Mip level per sample: log2 of the texels one sample spans, 0 when magnified.

    The footprint comes from finite differences of the texture coordinates
    over the coarse ray grid, whose nodes are ``RAY_GRID_STEP`` samples apart,
    and is resized to the sample grid like the rays. Nodes off the plate get
    level 0: their samples show background, and near the plate edge they
    only under-filter the plain white margin.

    Returns
    -------
    ndarray of float32, shape (Gy * step, Gx * step)
        Padded like the resized ray grid; crop it the same way.
    """
    import cv2

    step = RAY_GRID_STEP
    px, py, ahead = _plane_points(ray_grid[..., 0], ray_grid[..., 1], target_T_cam)
    xmin, ymin, xmax, ymax = plate_extent
    on_plate = ahead & (px >= xmin) & (px <= xmax) & (py >= ymin) & (py <= ymax)
    coords = _texture_coords(px, py, texture_T).astype(float)
    with np.errstate(invalid="ignore"):
        footprint = (
            np.maximum(
                np.linalg.norm(np.gradient(coords, axis=1), axis=-1),
                np.linalg.norm(np.gradient(coords, axis=0), axis=-1),
            )
            / step
        )
    # A plate seen edge-on has an unbounded footprint; 2**20 texels is beyond any texture.
    footprint = np.where(on_plate, np.nan_to_num(footprint, nan=2.0**20), 1.0)
    lod = np.log2(np.clip(footprint, 1.0, 2.0**20)).astype(np.float32)
    result: np.ndarray = cv2.resize(
        lod, (lod.shape[1] * step, lod.shape[0] * step), interpolation=cv2.INTER_LINEAR
    )
    return result
