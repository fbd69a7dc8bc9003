"""Render grey calibration images with known ground truth, for ``handeye simulate``.

Every output pixel is supersampled; each sample's ray goes through the
camera model including distortion (``CameraModel.pixel_rays``), meets the
plate plane ``z = 0`` of the target frame (``board.py``) and reads the
printed texture (the geometry in ``render_geometry.py``, the rays computed
once per camera). Samples are then box-averaged to pixels, lit unevenly,
blurred, and get sensor noise and quantisation. Numpy in, numpy out;
OpenCV is imported inside the functions.
"""

from __future__ import annotations

import zlib

import numpy as np

from handeye_cli.core.board import BoardSpec
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.lru import LRU
from handeye_cli.core.render_geometry import RAY_GRID_STEP, camera_rays, sample_geometry, texture_lod
from handeye_cli.core.se3 import apply_T, check_se3, invert_T
from handeye_cli.errors import InputError

#: Reflectance of the paper and of the ink (a print is never pure white or black).
PAPER_REFLECTANCE = 0.9
INK_REFLECTANCE = 0.06
#: Reflectance of the plate's back, seen when the camera is behind the plate plane.
PLATE_BACK_REFLECTANCE = 0.2
#: Full scale of a 16-bit IR image, grey levels: IR sensors fill ~12 bits of the 16.
IR_FULL_SCALE = 4000.0

# The mip levels of the last few prints (``_mip_levels``), 26 MB for a 2560x1920 print.
_LEVEL_CACHE_SIZE = 2
_LEVEL_CACHE: LRU[list[np.ndarray]] = LRU(_LEVEL_CACHE_SIZE)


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
    result: np.ndarray = camera.in_front_and_inside(points_in_cam, margin_px) & facing
    return result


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

    rays = camera_rays(camera, supersample)
    tex_map, hit, box = sample_geometry(rays, target_T_cam, texture_T, board.plate_extent_m())

    radiance = _background(rng, background, ws, hs)
    if box is not None:
        # Only samples on the plate read the print: every step below is per sample, so the
        # box around them gives the same values as the whole image.
        rows, cols = box
        # The printed face looks along -z of the target frame (board.py).
        plate: np.ndarray | np.float32
        if target_T_cam[2, 3] < 0:
            step = RAY_GRID_STEP
            lod = texture_lod(rays.grid, target_T_cam, texture_T, board.plate_extent_m())
            box_lod = lod[step + rows.start : step + rows.stop, step + cols.start : step + cols.stop]
            plate = _sample_texture(texture, np.ascontiguousarray(tex_map[rows, cols]), box_lod)
        else:
            plate = np.float32(PLATE_BACK_REFLECTANCE)
        radiance[rows, cols] = np.where(hit[rows, cols], plate, radiance[rows, cols])
    del tex_map, hit  # ~75 MB at 1920x1080, supersample 2: free them before the next full-size arrays
    image: np.ndarray = cv2.resize(radiance, (width, height), interpolation=cv2.INTER_AREA)

    image *= _lighting_gain(rng, camera, lighting)
    if blur_sigma_px > 0:
        image = cv2.GaussianBlur(image, (0, 0), blur_sigma_px, borderType=cv2.BORDER_REFLECT)
    full_scale, dtype = (255.0, np.uint8) if bit_depth == 8 else (IR_FULL_SCALE, np.uint16)
    image *= np.float32(full_scale)
    # Drawn even when noise_sigma is 0, so that the noise does not depend on the other options.
    noise = rng.standard_normal((height, width), dtype=np.float32)
    image += noise * np.float32(noise_sigma * full_scale / 255.0)
    grey: np.ndarray = np.clip(np.rint(image), 0, np.iinfo(dtype).max).astype(dtype)
    return grey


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

    levels = _mip_levels(texture, float(np.ceil(lod.max())))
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


def _mip_levels(texture: np.ndarray, top: float) -> list[np.ndarray]:
    """The print as reflectance, then ``cv2.pyrDown`` of it, up to level ``top`` (fewer for a tiny print).

    Kept per print (``_LEVEL_CACHE``, keyed by its size and checksums of its pixels):
    every frame of a recording shows the same one. Read-only.
    """
    import cv2

    texture = np.ascontiguousarray(texture)
    # Two checksums of the pixels (a fifth of the cost of a cryptographic hash).
    key = (texture.shape, zlib.crc32(texture.data), zlib.adler32(texture.data))
    levels = _LEVEL_CACHE.pop(key)
    level: np.ndarray
    if levels is None:
        level = texture.astype(np.float32) * np.float32((PAPER_REFLECTANCE - INK_REFLECTANCE) / 255.0)
        level += np.float32(INK_REFLECTANCE)
        level.setflags(write=False)
        levels = [level]
    while len(levels) <= top and min(levels[-1].shape) > 1:
        level = cv2.pyrDown(levels[-1])
        level.setflags(write=False)
        levels.append(level)
    _LEVEL_CACHE.put(key, levels)
    return levels[: int(top) + 1]


def _background(rng: np.random.Generator, mean: float, ws: int, hs: int) -> np.ndarray:
    """Scene behind the plate: ``mean`` reflectance with seeded low-frequency texture, float32 (hs, ws)."""
    import cv2

    # Two octaves of smooth noise: a few large blobs plus finer clutter.
    coarse = cv2.resize(
        rng.standard_normal((3, 4)).astype(np.float32), (16, 12), interpolation=cv2.INTER_CUBIC
    )
    field = coarse + 0.5 * rng.standard_normal((12, 16)).astype(np.float32)
    full: np.ndarray = cv2.resize(field, (ws, hs), interpolation=cv2.INTER_CUBIC)
    # In place, the same operations as np.clip(mean + 0.1 * full, 0, 1) in float32.
    full *= np.float32(0.1)
    full += np.float32(mean)
    result: np.ndarray = np.clip(full, np.float32(0.0), np.float32(1.0), out=full)
    return result


def _lighting_gain(rng: np.random.Generator, camera: CameraModel, amplitude: float) -> np.ndarray:
    """Illumination gain per output pixel, ``1 - amplitude * f`` with ``f`` in [0, 1], float32 (H, W).

    ``f`` averages a radial falloff from the principal point (vignetting)
    and a random smooth field (an uneven light source).
    """
    import cv2

    width, height = camera.width_px, camera.height_px
    blob: np.ndarray = cv2.resize(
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
