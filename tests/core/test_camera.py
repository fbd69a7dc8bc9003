"""CameraModel: projection against OpenCV, back-projection round trips, validation."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from handeye_cli.core.camera import CameraModel
from handeye_cli.errors import InputError

K = np.array([[900.0, 0.0, 640.3], [0.0, 905.0, 480.7], [0.0, 0.0, 1.0]])
DISTORTIONS = {
    "plumb_bob": [-0.28, 0.09, 1e-3, -5e-4, -0.015],
    "rational_polynomial": [0.4, -0.1, 1e-3, -5e-4, 0.02, 0.7, -0.05, 0.03],
    # OpenCV's 12-coefficient form: the rational model then s1 s2 s3 s4
    "thin_prism": [0.4, -0.1, 1e-3, -5e-4, 0.02, 0.7, -0.05, 0.03, 2e-3, -1e-3, 1.5e-3, 5e-4],
    "equidistant": [-0.02, 0.01, -0.003, 5e-4],
    "none": [],
}


def make_camera(model: str, dist: list[float] | None = None, **overrides) -> CameraModel:
    kwargs = dict(
        camera_id="cam0",
        width_px=1280,
        height_px=960,
        K=K,
        dist=np.array(DISTORTIONS[model] if dist is None else dist),
        distortion_model=model,
    )
    kwargs.update(overrides)
    return CameraModel(**kwargs)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240611)


def points_in_view(rng: np.random.Generator, n: int = 500) -> np.ndarray:
    """Points within about +-35 deg of the axis, 0.3 to 3 m away."""
    z = rng.uniform(0.3, 3.0, n)
    return np.column_stack([rng.uniform(-0.7, 0.7, n) * z, rng.uniform(-0.5, 0.5, n) * z, z])


@pytest.mark.parametrize("model", ["plumb_bob", "rational_polynomial", "thin_prism", "none"])
def test_project_matches_cv2_project_points(model: str, rng: np.random.Generator) -> None:
    cam = make_camera(model)
    points = points_in_view(rng)
    expected, _ = cv2.projectPoints(points, np.zeros(3), np.zeros(3), K, cam.dist)
    np.testing.assert_allclose(cam.project(points), expected.reshape(-1, 2), rtol=0, atol=1e-9)


def test_project_matches_cv2_fisheye(rng: np.random.Generator) -> None:
    cam = make_camera("equidistant")
    points = points_in_view(rng)
    expected, _ = cv2.fisheye.projectPoints(points.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, cam.dist)
    np.testing.assert_allclose(cam.project(points), expected.reshape(-1, 2), rtol=0, atol=1e-9)


def test_fisheye_point_on_axis_projects_to_principal_point() -> None:
    uv = make_camera("equidistant").project(np.array([[0.0, 0.0, 2.0]]))
    np.testing.assert_allclose(uv, [[640.3, 480.7]], atol=1e-12)


def test_plumb_bob_four_coefficients_mean_k3_zero(rng: np.random.Generator) -> None:
    points = points_in_view(rng, 50)
    four = make_camera("plumb_bob", [-0.2, 0.05, 1e-3, 2e-4])
    five = make_camera("plumb_bob", [-0.2, 0.05, 1e-3, 2e-4, 0.0])
    np.testing.assert_array_equal(four.project(points), five.project(points))


@pytest.mark.parametrize("model", list(DISTORTIONS))
def test_pixel_rays_round_trip_over_whole_image(model: str) -> None:
    cam = make_camera(model)
    u, v = np.meshgrid(np.linspace(-0.5, 1279.5, 81), np.linspace(-0.5, 959.5, 61))
    rays = cam.pixel_rays(u.ravel(), v.ravel())
    np.testing.assert_array_equal(rays[:, 2], 1.0)
    back = cam.project(rays)
    assert np.max(np.abs(back - np.column_stack([u.ravel(), v.ravel()]))) < 1e-6


@pytest.mark.parametrize("model", ["rational_polynomial", "thin_prism"])
def test_pixel_rays_match_the_projected_points(model: str, rng: np.random.Generator) -> None:
    cam = make_camera(model)
    points = points_in_view(rng, 200)
    rays = cam.pixel_rays(*cam.project(points).T)
    np.testing.assert_allclose(rays[:, :2], points[:, :2] / points[:, 2:], atol=1e-10)


def test_thin_prism_terms_shift_as_opencv_says(rng: np.random.Generator) -> None:
    # s1 r2 + s2 r2^2 moves x only and s3 r2 + s4 r2^2 moves y only: the difference to the same
    # camera without them is exactly that (a check independent of OpenCV)
    points = points_in_view(rng, 100)
    with_prism = make_camera("thin_prism")
    without = make_camera("thin_prism", DISTORTIONS["rational_polynomial"] + [0.0] * 4)
    x, y = points[:, 0] / points[:, 2], points[:, 1] / points[:, 2]
    r2 = x * x + y * y
    s1, s2, s3, s4 = DISTORTIONS["thin_prism"][8:]
    shift = np.column_stack([K[0, 0] * (s1 * r2 + s2 * r2**2), K[1, 1] * (s3 * r2 + s4 * r2**2)])
    np.testing.assert_allclose(with_prism.project(points) - without.project(points), shift, atol=1e-9)
    np.testing.assert_allclose(
        without.project(points), make_camera("rational_polynomial").project(points), rtol=0, atol=1e-12
    )


def test_thin_prism_rays_agree_with_cv2_undistort_points(rng: np.random.Generator) -> None:
    cam = make_camera("thin_prism")
    uv = cam.project(points_in_view(rng, 200))
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-15)
    theirs = cv2.undistortPoints(uv.reshape(-1, 1, 2), K, cam.dist, criteria=criteria).reshape(-1, 2)
    # OpenCV's fixed-point iteration stops at its own tolerance; ours is Newton to 1e-14
    np.testing.assert_allclose(cam.pixel_rays(*uv.T)[:, :2], theirs, atol=1e-9)


def test_pixel_rays_are_nan_where_the_distortion_folds_back() -> None:
    # r (1 - 0.5 r^2) peaks at r = 0.816 with a distorted radius of 0.544; beyond it no ray exists.
    cam = make_camera("plumb_bob", [-0.5, 0.0, 0.0, 0.0, 0.0])
    rays = cam.pixel_rays(np.array([640.3 + 900 * 0.5, 640.3 + 900 * 0.6]), np.array([480.7, 480.7]))
    assert np.isfinite(rays[0]).all()
    assert np.isnan(rays[1, :2]).all()


def test_in_front_and_inside() -> None:
    cam = make_camera("plumb_bob")
    near_edge = cam.pixel_rays(np.array([1277.0]), np.array([480.7]))[0]  # 2.5 px inside the right edge
    points = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [2.0, 0.0, 1.0], near_edge * 2.0])
    np.testing.assert_array_equal(cam.in_front_and_inside(points), [True, False, False, True])
    np.testing.assert_array_equal(cam.in_front_and_inside(points, margin_px=2.4), [True, False, False, True])
    np.testing.assert_array_equal(cam.in_front_and_inside(points, margin_px=2.6), [True, False, False, False])


def test_in_front_and_inside_rejects_points_folded_into_the_image() -> None:
    # r (1 - 0.3 r^2) peaks at r = 1.05 (u = 1273 px); r = 1.5 (56 deg off axis) folds back to u = 1079 px.
    cam = make_camera("plumb_bob", [-0.3, 0.0, 0.0, 0.0, 0.0])
    far = np.array([[1.5, 0.0, 1.0]])
    assert 1000 < cam.project(far)[0, 0] < 1100
    assert not cam.in_front_and_inside(far)[0]


def test_arrays_are_frozen_copies() -> None:
    K_in = K.copy()
    cam = make_camera("plumb_bob", K=K_in)
    K_in[0, 0] = 1.0
    assert cam.K[0, 0] == 900.0
    with pytest.raises(ValueError):
        cam.K[0, 0] = 1.0
    with pytest.raises(ValueError):
        cam.dist[0] = 1.0


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"distortion_model": "kannala_brandt"}, "unknown distortion model 'kannala_brandt'"),
        ({"dist": np.zeros(6)}, "'plumb_bob' takes 4 or 5 coefficients, got 6"),
        ({"distortion_model": "equidistant", "dist": np.zeros(5)}, "takes 4 coefficients, got 5"),
        ({"distortion_model": "rational_polynomial"}, "takes 8 coefficients, got 5"),
        ({"distortion_model": "thin_prism", "dist": np.zeros(8)}, "takes 12 coefficients, got 8"),
        ({"K": np.array([[900.0, 1.0, 640.0], [0.0, 900.0, 480.0], [0.0, 0.0, 1.0]])}, "no skew"),
        ({"K": np.eye(4)}, "expected a finite 3x3 matrix"),
        ({"K": np.diag([-900.0, 900.0, 1.0])}, "focal lengths must be positive"),
        ({"camera_id": "left"}, "expected an id like 'cam0'"),
        ({"width_px": 0}, "width_px must be a positive integer"),
        ({"dist": np.array([np.nan, 0, 0, 0, 0])}, "must be finite"),
    ],
)
def test_invalid_camera_refused(overrides: dict, message: str) -> None:
    with pytest.raises(InputError, match=message):
        make_camera("plumb_bob", **overrides)
