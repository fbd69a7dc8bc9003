"""Render grey calibration images with known ground truth, for ``handeye simulate``.

Every output pixel is supersampled; each sample's ray goes through the
camera model including distortion (``CameraModel.pixel_rays``), meets the
plate plane ``z = 0`` of the target frame (``board.py``) and reads the
printed texture. Samples are then box-averaged to pixels, lit unevenly,
blurred, and get sensor noise and quantisation. Numpy in, numpy out;
OpenCV is imported inside the functions.
"""

from __future__ import annotations

import numpy as np

from handeye_cli.core.board import BoardSpec
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.se3 import apply_T, check_se3, invert_T
from handeye_cli.errors import InputError

#: Reflectance of the paper and of the ink (a print is never pure white or black).
PAPER_REFLECTANCE = 0.9
INK_REFLECTANCE = 0.06
#: Reflectance of the plate's back, seen when the camera is behind the plate plane.
PLATE_BACK_REFLECTANCE = 0.2
#: Full scale of a 16-bit IR image, grey levels: IR sensors fill ~12 bits of the 16.
IR_FULL_SCALE = 4000.0

# Rays are back-projected exactly on a grid every _RAY_GRID_STEP samples and
# interpolated linearly in between, since Newton's method on every sample of a
# 1920x1080 frame takes seconds. The distortion inverse is smooth, except
# near the edge of a lens model's valid field: grid cells whose estimated
# interpolation error exceeds _RAY_INTERP_TOL_PX are back-projected exactly
# instead. A power-of-two step keeps cv2.resize's interpolation weights exact.
_RAY_GRID_STEP = 4
_RAY_INTERP_TOL_PX = 0.01
# Sample rows per strip in the geometry pass (a multiple of _RAY_GRID_STEP).
_CHUNK_ROWS = 32


def visible_points(
    camera: CameraModel, cam_T_target: np.ndarray, board: BoardSpec, margin_px: float = 3.0
) -> np.ndarray:
    """Which board points the camera sees: printed face towards it, in front, inside the image.

    Parameters
    ----------
    camera : CameraModel
    cam_T_target : ndarray, shape (4, 4)
        Target (board) in the camera frame, metres.
    board : BoardSpec
    margin_px : float
        Required distance from the image border, px.

    Returns
    -------
    ndarray of bool, shape (N,)
        One flag per row of ``board.object_points()``.
    """
    cam_T_target = check_se3(cam_T_target, name="cam_T_target")
    # The printed face looks along -z of the target frame (board.py), so the
    # camera centre must lie at negative target z.
    facing = invert_T(cam_T_target)[2, 3] < 0
    points_in_cam = apply_T(cam_T_target, board.object_points())
    return camera.in_front_and_inside(points_in_cam, margin_px) & facing


def render_view(
    camera: CameraModel,
    cam_T_target: np.ndarray,
    board: BoardSpec,
    texture: np.ndarray,
    texture_T: np.ndarray,
    *,
    rng: np.random.Generator,
    blur_sigma_px: float = 0.6,
    noise_sigma: float = 2.0,
    lighting: float = 0.3,
    background: float = 0.35,
    bit_depth: int = 8,
    supersample: int = 2,
) -> np.ndarray:
    """Render the board as ``camera`` sees it from ``cam_T_target``.

    Parameters
    ----------
    camera : CameraModel
        Intrinsics and image size; distortion is rendered.
    cam_T_target : ndarray, shape (4, 4)
        Target (board) in the camera frame, metres.
    board : BoardSpec
        Gives the plate extent; outside it the scene background shows.
    texture : ndarray of uint8, shape (Ht, Wt)
        The print, from ``board.render_texture``.
    texture_T : ndarray, shape (3, 3)
        Affine map from target-plane ``(x, y, 1)``, metres, to texture pixels.
    rng : numpy.random.Generator
        Draws the background, the lighting field and the noise, in that order.
    blur_sigma_px : float
        Optical blur, Gaussian sigma in output pixels (0 = none).
    noise_sigma : float
        Sensor noise, Gaussian sigma in 8-bit grey levels (scaled with the
        full scale for 16 bit).
    lighting : float
        Amplitude of the uneven illumination (vignetting plus a random smooth
        field) as a fraction of full brightness, 0 = uniform.
    background : float
        Mean reflectance of the scene behind the plate, 0..1.
    bit_depth : int
        8 (uint8, 0..255) or 16 (uint16 IR-like, paper white near
        ``PAPER_REFLECTANCE * IR_FULL_SCALE``).
    supersample : int
        Samples per pixel along each axis.

    Returns
    -------
    ndarray of uint8 or uint16, shape (height_px, width_px)
        The grey image.

    Raises
    ------
    InputError
        On an invalid parameter, texture or transform.
    """
    import cv2

    _check_render_args(
        texture, texture_T, blur_sigma_px, noise_sigma, lighting, background, bit_depth, supersample
    )
    cam_T_target = check_se3(cam_T_target, name="cam_T_target")
    target_T_cam = invert_T(cam_T_target)
    width, height = camera.width_px, camera.height_px
    ws, hs = width * supersample, height * supersample

    ray_grid = _ray_grid(camera, supersample)
    tex_map, hit = _sample_geometry(
        camera, supersample, ray_grid, target_T_cam, texture_T, board.plate_extent_m()
    )

    radiance = _background(rng, background, ws, hs)
    # The printed face looks along -z of the target frame (board.py).
    if target_T_cam[2, 3] < 0:
        step = _RAY_GRID_STEP
        lod = _texture_lod(ray_grid, target_T_cam, texture_T, board.plate_extent_m())
        plate = _sample_texture(texture, tex_map, lod[step : step + hs, step : step + ws])
    else:
        plate = np.float32(PLATE_BACK_REFLECTANCE)
    radiance = np.where(hit, plate, radiance)
    del tex_map, hit  # ~75 MB at 1920x1080, supersample 2: free them before the next full-size arrays
    image = cv2.resize(radiance, (width, height), interpolation=cv2.INTER_AREA)

    image *= _lighting_gain(rng, camera, lighting)
    if blur_sigma_px > 0:
        image = cv2.GaussianBlur(image, (0, 0), blur_sigma_px, borderType=cv2.BORDER_REFLECT)
    full_scale, dtype = (255.0, np.uint8) if bit_depth == 8 else (IR_FULL_SCALE, np.uint16)
    image *= np.float32(full_scale)
    # Drawn even when noise_sigma is 0, so that the noise does not depend on the other options.
    noise = rng.standard_normal((height, width), dtype=np.float32)
    image += noise * np.float32(noise_sigma * full_scale / 255.0)
    return np.clip(np.rint(image), 0, np.iinfo(dtype).max).astype(dtype)


def _check_render_args(
    texture: np.ndarray,
    texture_T: np.ndarray,
    blur_sigma_px: float,
    noise_sigma: float,
    lighting: float,
    background: float,
    bit_depth: int,
    supersample: int,
) -> None:
    """Raise InputError naming the first invalid argument of ``render_view``."""
    texture = np.asarray(texture)
    if texture.ndim != 2 or texture.dtype != np.uint8 or min(texture.shape) < 1:
        raise InputError(f"render: texture must be a 2-D uint8 image, got {texture.dtype} {texture.shape}")
    texture_T = np.asarray(texture_T, dtype=float)
    if texture_T.shape != (3, 3) or not np.array_equal(texture_T[2], [0.0, 0.0, 1.0]):
        raise InputError("render: texture_T must be a 3x3 affine matrix with last row [0, 0, 1]")
    if bit_depth not in (8, 16):
        raise InputError(f"render: bit_depth must be 8 or 16, got {bit_depth}")
    if isinstance(supersample, bool) or not isinstance(supersample, int | np.integer) or supersample < 1:
        raise InputError(f"render: supersample must be a positive integer, got {supersample!r}")
    for name, value, lo, hi in (
        ("blur_sigma_px", blur_sigma_px, 0.0, np.inf),
        ("noise_sigma", noise_sigma, 0.0, np.inf),
        ("lighting", lighting, 0.0, 1.0),
        ("background", background, 0.0, 1.0),
    ):
        if not lo <= value <= hi:
            raise InputError(f"render: {name} must lie in [{lo:g}, {hi:g}], got {value}")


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
    step = _RAY_GRID_STEP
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
    return ~(node_ok[:-1, :-1] & node_ok[1:, :-1] & node_ok[:-1, 1:] & node_ok[1:, 1:])


def _sample_geometry(
    camera: CameraModel,
    supersample: int,
    ray_grid: np.ndarray,
    target_T_cam: np.ndarray,
    texture_T: np.ndarray,
    plate_extent: tuple[float, float, float, float],
) -> tuple[np.ndarray, np.ndarray]:
    """Texture coordinates of every sample and whether its ray hits the plate.

    Works in strips of ``_CHUNK_ROWS`` sample rows so that the float64
    temporaries stay in cache; each strip resizes only the grid rows around
    it, which gives the same values as resizing the whole grid (the strip
    never reads past its first or last grid row, see ``_ray_grid``). Samples
    in ``_exact_cells`` get their rays from ``camera.pixel_rays`` directly.

    Returns
    -------
    tex_map : ndarray of float32, shape (hs, ws, 2)
        Texture pixel coordinates ``(col, row)``, for ``cv2.remap``.
    hit : ndarray of bool, shape (hs, ws)
        The sample's ray meets the plate (within ``plate_extent``) ahead of the camera.
    """
    import cv2

    step = _RAY_GRID_STEP
    ws, hs = camera.width_px * supersample, camera.height_px * supersample
    xmin, ymin, xmax, ymax = plate_extent
    exact = _exact_cells(camera, ray_grid)
    # Array node n sits at sample (n - 0.5) step - 0.5: sample j is in cell floor((j + 0.5) / step + 0.5).
    cell_col = np.floor((np.arange(ws) + 0.5) / step + 0.5).astype(int)
    cell_row = np.floor((np.arange(hs) + 0.5) / step + 0.5).astype(int)
    tex_map = np.empty((hs, ws, 2), dtype=np.float32)
    hit = np.empty((hs, ws), dtype=bool)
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
        x = np.ascontiguousarray(strip[rows, step : step + ws, 0])
        y = np.ascontiguousarray(strip[rows, step : step + ws, 1])
        if exact[cell_row[r0] : cell_row[r1 - 1] + 1].any():
            redo_row, redo_col = np.nonzero(exact[np.ix_(cell_row[r0:r1], cell_col)])
            rays = camera.pixel_rays(
                (redo_col + 0.5) / supersample - 0.5, (redo_row + r0 + 0.5) / supersample - 0.5
            )
            x[redo_row, redo_col] = rays[:, 0]
            y[redo_row, redo_col] = rays[:, 1]
        px, py, ahead = _plane_points(x, y, target_T_cam)
        hit[r0:r1] = ahead & (px >= xmin) & (px <= xmax) & (py >= ymin) & (py <= ymax)
        tex_map[r0:r1] = _texture_coords(px, py, texture_T)
    return tex_map, hit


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


def _texture_lod(
    ray_grid: np.ndarray,
    target_T_cam: np.ndarray,
    texture_T: np.ndarray,
    plate_extent: tuple[float, float, float, float],
) -> np.ndarray:
    """Mip level per sample: log2 of the texels one sample spans, 0 when magnified.

    The footprint comes from finite differences of the texture coordinates
    over the coarse ray grid, whose nodes are ``_RAY_GRID_STEP`` samples apart,
    and is resized to the sample grid like the rays. Nodes off the plate get
    level 0: their samples show background, and near the plate edge they
    only under-filter the plain white margin.

    Returns
    -------
    ndarray of float32, shape (Gy * step, Gx * step)
        Padded like the resized ray grid; crop it the same way.
    """
    import cv2

    step = _RAY_GRID_STEP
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
    return cv2.resize(lod, (lod.shape[1] * step, lod.shape[0] * step), interpolation=cv2.INTER_LINEAR)


def _sample_texture(texture: np.ndarray, tex_map: np.ndarray, lod: np.ndarray) -> np.ndarray:
    """Trilinear mip-mapped texture lookup, as reflectance.

    Level ``L`` is the print low-passed and halved ``L`` times by
    ``cv2.pyrDown``, whose pixel ``i`` is centred on pixel ``2 i`` of the level
    below, so texture coordinates scale by ``2**-L``. Each sample blends the two
    levels around its ``lod``, so that a minified print neither aliases nor
    blurs more than its footprint.

    Parameters
    ----------
    texture : ndarray of uint8, shape (Ht, Wt)
    tex_map : ndarray of float32, shape (H, W, 2)
        Texture pixel coordinates ``(col, row)`` per sample at level 0.
    lod : ndarray of float32, shape (H, W)
        Mip level per sample, >= 0.

    Returns
    -------
    ndarray of float32, shape (H, W)
        Reflectance, ``INK_REFLECTANCE`` .. ``PAPER_REFLECTANCE``.
    """
    import cv2

    level = texture.astype(np.float32) * np.float32((PAPER_REFLECTANCE - INK_REFLECTANCE) / 255.0)
    level += np.float32(INK_REFLECTANCE)
    levels = [level]
    top = float(np.ceil(lod.max()))
    while len(levels) <= top and min(levels[-1].shape) > 1:
        levels.append(cv2.pyrDown(levels[-1]))
    lod = np.minimum(lod, np.float32(len(levels) - 1))
    if len(levels) == 1:
        return cv2.remap(levels[0], tex_map, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    out = np.zeros(lod.shape, dtype=np.float32)
    for index, image in enumerate(levels):
        weight = np.maximum(np.float32(1) - np.abs(lod - np.float32(index)), np.float32(0))
        if not weight.any():
            continue
        coords = tex_map if index == 0 else tex_map * np.float32(2.0**-index)
        out += weight * cv2.remap(image, coords, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return out


def _background(rng: np.random.Generator, mean: float, ws: int, hs: int) -> np.ndarray:
    """Scene behind the plate: ``mean`` reflectance with seeded low-frequency texture, float32 (hs, ws)."""
    import cv2

    # Two octaves of smooth noise: a few large blobs plus finer clutter.
    coarse = cv2.resize(
        rng.standard_normal((3, 4)).astype(np.float32), (16, 12), interpolation=cv2.INTER_CUBIC
    )
    field = coarse + 0.5 * rng.standard_normal((12, 16)).astype(np.float32)
    field = cv2.resize(field, (ws, hs), interpolation=cv2.INTER_CUBIC)
    return np.clip(np.float32(mean) + np.float32(0.1) * field, 0.0, 1.0)


def _lighting_gain(rng: np.random.Generator, camera: CameraModel, amplitude: float) -> np.ndarray:
    """Illumination gain per output pixel, ``1 - amplitude * f`` with ``f`` in [0, 1], float32 (H, W).

    ``f`` averages a radial falloff from the principal point (vignetting)
    and a random smooth field (an uneven light source).
    """
    import cv2

    width, height = camera.width_px, camera.height_px
    blob = cv2.resize(
        rng.uniform(size=(3, 4)).astype(np.float32), (width, height), interpolation=cv2.INTER_CUBIC
    )
    blob -= blob.min()
    blob /= max(float(blob.max()), 1e-6)
    cx, cy = camera.K[0, 2], camera.K[1, 2]
    u = (np.arange(width, dtype=np.float32) - np.float32(cx)) / np.float32(max(cx, width - cx))
    v = (np.arange(height, dtype=np.float32) - np.float32(cy)) / np.float32(max(cy, height - cy))
    radial = (u[None, :] ** 2 + v[:, None] ** 2) / np.float32(2)
    return np.float32(1) - np.float32(amplitude) * (
        np.float32(0.5) * np.minimum(radial, 1) + np.float32(0.5) * blob
    )
