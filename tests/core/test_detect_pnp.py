"""The PnP refinement's analytic Jacobian, its scalar exponential, and the rays handed over by the caller."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import detect_pnp_refine as refine
from handeye_cli.core import pnp
from handeye_cli.core.board import BoardSpec
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.se3 import Rx, Ry, Rz, apply_T, exp_se3, make_T
from tests.cameras import FISHEYE, PINHOLE

CHESSBOARD = BoardSpec(type="chessboard", squares_x=8, squares_y=7, square_mm=25)
K = np.array([[900.0, 0.0, 641.5], [0.0, 905.0, 479.2], [0.0, 0.0, 1.0]])
# every term of the pinhole models switched on, at strengths a real lens shows
CAMERAS = {
    "plumb_bob": PINHOLE,
    "none": CameraModel(
        camera_id="cam0", width_px=1280, height_px=960, K=K, dist=np.zeros(0), distortion_model="none"
    ),
    "rational_polynomial": CameraModel(
        camera_id="cam0",
        width_px=1280,
        height_px=960,
        K=K,
        dist=np.array([-0.3, 0.12, 3e-4, -5e-4, -0.02, 0.05, 0.01, -0.004]),
        distortion_model="rational_polynomial",
    ),
    "thin_prism": CameraModel(
        camera_id="cam0",
        width_px=1280,
        height_px=960,
        K=K,
        dist=np.array([-0.3, 0.12, 3e-4, -5e-4, -0.02, 0.05, 0.01, -0.004, 2e-3, -1e-3, 1.5e-3, 8e-4]),
        distortion_model="thin_prism",
    ),
    "equidistant": FISHEYE,
}


def _view() -> tuple[np.ndarray, np.ndarray]:
    """An oblique view of the chessboard, cam_T_target, and its points in the target frame."""
    R = Rz(0.7) @ Rx(0.45) @ Ry(-0.3)
    return make_T(R, np.array([-0.08, -0.06, 0.55])), CHESSBOARD.object_points()


@pytest.mark.parametrize("model", sorted(CAMERAS))
def test_analytic_jacobian_matches_central_differences(model: str) -> None:
    camera = CAMERAS[model]
    T, obj = _view()
    corners = camera.project(apply_T(T, obj)) + np.random.default_rng(3).normal(0, 0.3, (len(obj), 2))
    r, J = refine._linearise(T, obj, corners, camera)
    np.testing.assert_allclose(r, refine._residuals(T, obj, corners, camera), rtol=0, atol=1e-9)
    J_fd = refine._jacobian(T, obj, corners, camera)  # central differences, step 1e-6
    # truncation ~h^2 and rounding ~1e-13 px / h relative: well under 1e-6 of the largest entry
    np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-6 * np.abs(J_fd).max())
    assert np.abs(J[:, :3]).max() > 10 and np.abs(J[:, 3:]).max() > 100  # px/rad, px/m: not empty


def test_scalar_exponential_is_exp_se3() -> None:
    rng = np.random.default_rng(4)
    steps = [rng.normal(0, s, 6) for s in (1.0, 1e-2, 1e-5, 1e-7, 1e-9)] + [np.zeros(6)]
    for xi in steps:
        np.testing.assert_allclose(refine._exp_step(xi), exp_se3(xi), rtol=0, atol=1e-15)


@pytest.mark.parametrize("model", ["plumb_bob", "thin_prism", "equidistant"])
def test_refined_pose_is_the_least_squares_minimum(model: str) -> None:
    # Gauss-Newton stops at the minimum: no step lowers the cost
    camera = CAMERAS[model]
    truth, obj = _view()
    corners = camera.project(apply_T(truth, obj)) + np.random.default_rng(5).normal(0, 0.3, (len(obj), 2))
    found = pnp.pnp(camera, obj, corners)
    assert found is not None
    T, cost = found
    r, J = refine._linearise(T, obj, corners, camera)
    assert cost == pytest.approx(float(r @ r), rel=1e-12)
    # the Gauss-Newton step left from there: far below a nanometre or a nanoradian
    assert np.abs(refine._gn_step(J, r)).max() < 1e-9
    for d in np.eye(6) * 1e-7:
        for sign in (1, -1):
            r_off = refine._residuals(T @ exp_se3(sign * d), obj, corners, camera)
            assert float(r_off @ r_off) >= cost * (1 - 1e-12)


def test_rays_handed_over_give_the_same_detection() -> None:
    camera = CAMERAS["rational_polynomial"]
    T, obj = _view()
    corners = camera.project(apply_T(T, obj)) + np.random.default_rng(6).normal(0, 0.2, (len(obj), 2))
    order = np.random.default_rng(7).permutation(len(obj))  # any row order: the rays follow the rows
    given, ids = corners[order], CHESSBOARD.point_ids()[order]
    rays = camera.pixel_rays(given[:, 0], given[:, 1])
    a = pnp.pose_from_corners(given, ids, CHESSBOARD, camera)
    b = pnp.pose_from_corners(given, ids, CHESSBOARD, camera, rays=rays)
    assert a.ok and b.ok
    for name in ("corners_px", "point_ids", "cam_T_target", "cov_cam_T_target"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    with pytest.raises(Exception, match="rays of shape"):
        pnp.pose_from_corners(given, ids, CHESSBOARD, camera, rays=rays[:-1])
