"""Camera intrinsics (core/intrinsics.py): OpenCV as oracle, NEES of the reported sigma, rig, coverage.

Views are board corners projected in pure numpy through ``CameraModel`` (thin prism through
``cv2.projectPoints``, independent of our code) with Gaussian corner noise; the
board poses cover the image with tilts up to 50 deg.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.intrinsics import IntrinsicsOptions, View, calibrate, nees, opencv_calibrate
from handeye_cli.errors import InputError

W, H = 960, 720
K_TRUE = np.array([[800.0, 0.0, 482.5], [0.0, 795.0, 357.0], [0.0, 0.0, 1.0]])
DIST_TRUE = {
    "plumb_bob": np.array([-0.12, 0.08, 0.0006, -0.0004, -0.02]),
    "rational_polynomial": np.array([-0.12, 0.08, 0.0006, -0.0004, -0.02, 0.01, 0.005, -0.002]),
    "thin_prism": np.array(
        [-0.12, 0.08, 0.0006, -0.0004, -0.02, 0.01, 0.005, -0.002, 0.002, -0.001, 0.0015, 0.0005]
    ),
    "equidistant": np.array([0.05, -0.02, 0.01, -0.003]),
}
K_FISHEYE = np.array([[420.0, 0.0, 481.0], [0.0, 420.0, 361.0], [0.0, 0.0, 1.0]])


def board_points(nx: int = 10, ny: int = 7, square_m: float = 0.03) -> np.ndarray:
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny))
    return np.stack([ii.ravel() * square_m, jj.ravel() * square_m, np.zeros(ii.size)], axis=1)


def project_truth(model: str, K, dist, pts_cam: np.ndarray) -> np.ndarray:
    if model == "thin_prism":
        import cv2

        uv, _ = cv2.projectPoints(pts_cam.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, dist)
        return uv.reshape(-1, 2)
    cam = CameraModel(camera_id="cam0", width_px=W, height_px=H, K=K, dist=dist, distortion_model=model)
    return cam.project(pts_cam)


def random_cam_T_target(rng, K, obj, model) -> np.ndarray:
    """A board pose whose centre lands at a random image point, tilted up to 50 deg, 0.35-0.7 m away."""
    centre = obj.mean(axis=0)
    while True:
        u, v = rng.uniform(0.15, 0.85) * W, rng.uniform(0.15, 0.85) * H
        ray = np.array([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], 1.0])
        depth = rng.uniform(0.35, 0.7)
        axis = rng.normal(size=3)
        axis[2] = 0.0
        axis /= np.linalg.norm(axis)
        tilt = np.deg2rad(rng.uniform(5.0, 50.0))
        R = se3.matrix_from_rotvec(axis * tilt) @ se3.Rz(rng.uniform(-np.pi, np.pi))
        T = se3.make_T(R, ray * depth - R @ centre)
        p = se3.apply_T(T, obj)
        uv = project_truth(model, K, DIST_TRUE[model], p)
        if np.all(p[:, 2] > 0.1) and np.all((uv > 0) & (uv < [W - 1, H - 1])):
            return T


def synth_views(model: str, seed: int, n_views: int = 20, noise_px: float = 0.3):
    """Noisy views and the truth (fx fy cx cy dist)."""
    rng = np.random.default_rng(seed)
    K = K_FISHEYE if model == "equidistant" else K_TRUE
    obj = board_points()
    views = []
    for k in range(n_views):
        T = random_cam_T_target(rng, K, obj, model)
        uv = project_truth(model, K, DIST_TRUE[model], se3.apply_T(T, obj))
        views.append(View(name=f"v{k:03d}", object_m=obj, image_px=uv + rng.normal(0, noise_px, uv.shape)))
    truth = np.concatenate([[K[0, 0], K[1, 1], K[0, 2], K[1, 2]], DIST_TRUE[model]])
    return views, truth


@functools.cache
def default_calibration(model: str, seed: int):
    """``calibrate`` with the default options on ``synth_views(model, seed)``, once a session (thin_prism:
    parametric-bootstrap sigma, about 6 s CPU; shared with tests/cli/test_intrinsics.py)."""
    views, _ = synth_views(model, seed)
    return calibrate(views, W, H, IntrinsicsOptions(model=model))


def test_plumb_bob_is_opencv_on_the_same_corners():
    import cv2

    views, _ = synth_views("plumb_bob", seed=1)
    res = calibrate(views, W, H, IntrinsicsOptions(drop_outliers=False))
    obj = [v.object_m.astype(np.float32) for v in views]
    img = [v.image_px.astype(np.float32) for v in views]
    rms, K, D, _, _ = cv2.calibrateCamera(obj, img, (W, H), None, None)
    ours = np.concatenate([res.K.ravel(), res.dist])
    theirs = np.concatenate([K.ravel(), D.ravel()])
    nz = theirs != 0
    assert np.max(np.abs(ours[nz] - theirs[nz]) / np.abs(theirs[nz])) < 1e-6
    assert res.rms_px == pytest.approx(rms, rel=1e-6)


def test_sigma_matches_opencv_std_deviations():
    import cv2

    views, _ = synth_views("plumb_bob", seed=2)
    res = calibrate(views, W, H, IntrinsicsOptions(drop_outliers=False))
    obj = [v.object_m.astype(np.float32) for v in views]
    img = [v.image_px.astype(np.float32) for v in views]
    out = cv2.calibrateCameraExtended(obj, img, (W, H), None, None)
    std = out[5].ravel()[:9]
    ours = np.array([res.sigma[n] for n in res.param_names])
    # OpenCV scales by SSE / (2N - p) too, with its own Jacobian: agree within a few per cent
    np.testing.assert_allclose(ours, std, rtol=0.05)


def test_rms_matches_the_corner_noise():
    views, _ = synth_views("plumb_bob", seed=3, noise_px=0.5)
    res = calibrate(views, W, H)
    # RMS point distance is sqrt(2) sigma per coordinate, less the fitted parameters' share
    assert res.corner_sigma_px == pytest.approx(0.5, rel=0.05)
    assert res.rms_px == pytest.approx(0.5 * np.sqrt(2), rel=0.05)


def _mean_nees(model: str, seeds, opts: IntrinsicsOptions | None = None, **kw) -> float:
    values = []
    for seed in seeds:
        views, truth = synth_views(model, seed, **kw)
        res = calibrate(views, W, H, opts or IntrinsicsOptions(model=model, drop_outliers=False))
        e, dof = nees(res, truth)
        values.append(e / dof)
    return float(np.mean(values))


def test_nees_plumb_bob_fast():
    assert 0.5 <= _mean_nees("plumb_bob", range(100, 106)) <= 2.0


@pytest.mark.slow
@pytest.mark.parametrize("model", ["plumb_bob", "equidistant"])
def test_nees_20_seeds(model):
    assert 0.5 <= _mean_nees(model, range(200, 220)) <= 2.0


def central_rays(model: str) -> np.ndarray:
    """Rays of the central field (|x| <= 0.4, |y| <= 0.3 at z = 1; twice that for the fisheye)."""
    g = np.stack(np.meshgrid(np.linspace(-0.4, 0.4, 9), np.linspace(-0.3, 0.3, 7)), -1).reshape(-1, 2)
    return np.hstack([g * (2.0 if model == "equidistant" else 1.0), np.ones((len(g), 1))])


def _projection_nees(model: str, seeds) -> np.ndarray:
    from handeye_cli.core.intrinsics import projection_nees

    out = []
    for seed in seeds:
        views, truth = synth_views(model, seed)
        res = calibrate(views, W, H, IntrinsicsOptions(model=model, drop_outliers=False))
        e, dof = projection_nees(res, truth, central_rays(model))
        out.append(e / dof)
    return np.array(out)


def test_projection_nees_plumb_bob_agrees_with_parameter_nees():
    # for a well-posed model the projection NEES is the parameter NEES (same Gaussian, mapped)
    from handeye_cli.core.intrinsics import projection_nees

    views, truth = synth_views("plumb_bob", 100)
    res = calibrate(views, W, H, IntrinsicsOptions(drop_outliers=False))
    e_p, dof_p = nees(res, truth)
    e_r, dof_r = projection_nees(res, truth, central_rays("plumb_bob"))
    assert dof_r == dof_p and e_r == pytest.approx(e_p, rel=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("model", ["rational_polynomial"])
def test_projection_nees_over_parametrised_models_20_seeds(model):
    # k1..k6 sit on a near-flat ridge (numerator and denominator trade off: sigma(k1) 0.08, errors of 4
    # over seeds), so the parameter NEES is meaningless; the projection's is what must hold. Its
    # distribution is heavy-tailed (the Gaussian approximation bends along the ridge): the median is
    # asserted, the mean is reported (docs/intrinsics.md).
    values = _projection_nees(model, range(200, 220))
    assert 0.5 <= float(np.median(values)) <= 2.0


def test_thin_prism_error_is_mostly_a_tilt_of_the_camera_frame():
    # Why thin_prism's sigma is optimistic (docs/intrinsics.md): rotating the camera frame by a about y
    # moves x by a + a x^2 and y by a x y to second order, which cx, p2 = a / 2 and s1 = -a / 2 absorb
    # exactly; only third-order terms hold the frame. The estimate's frame wanders by degrees: the
    # central field lands tens of px off, and a rotation of the rays takes all but a fraction of a px.
    from scipy.optimize import least_squares

    from handeye_cli.core.intrinsics import project

    views, truth = synth_views("thin_prism", 204)
    opts = IntrinsicsOptions(model="thin_prism", drop_outliers=False, sigma_method="linearised")
    res = calibrate(views, W, H, opts)
    rays, zero = central_rays("thin_prism"), np.zeros(3)
    K_t = np.array([[truth[0], 0, truth[2]], [0, truth[1], truth[3]], [0, 0, 1.0]])
    uv_true = project("thin_prism", K_t, truth[4:], zero, zero, rays)[0]

    def error(w):
        return (project("thin_prism", res.K, res.dist, w, zero, rays)[0] - uv_true).ravel()

    fit = least_squares(error, zero, method="lm")
    before, after = np.abs(error(zero)).max(), np.abs(fit.fun).max()
    assert before > 40.0 and after < 1.0, (before, after)  # measured 61.9 px, 0.65 px
    assert np.rad2deg(np.linalg.norm(fit.x)) > 2.0  # measured 4.0 deg
    # and the principal point is off by far more than its linearised sigma
    assert abs(res.K[0, 2] - truth[2]) > 5 * res.sigma["cx"]  # measured 55.8 px, sigma 3.4 px


def test_larger_covariance_is_the_larger_in_every_direction():
    from handeye_cli.core.intrinsics_resample import larger_covariance

    rng = np.random.default_rng(0)
    scale = np.array([100.0, 1.0, 1e-3, 1e-5, 0.0])  # parameters of very different units, one fixed
    A0, C0 = rng.normal(size=(4, 4)), rng.normal(size=(4, 12))
    A, C = np.zeros((5, 5)), np.zeros((5, 5))
    A[:4, :4] = A0 @ A0.T
    C[:4, :4] = C0 @ C0.T / 12
    A, C = A * np.outer(scale, scale), C * np.outer(scale, scale)
    R = larger_covariance(A, C)
    s = np.where(scale > 0, scale, 1.0)
    for other in (A, C):  # R - A and R - C are positive semi-definite, in scaled units
        assert np.linalg.eigvalsh((R - other)[:4, :4] / np.outer(s, s)[:4, :4]).min() > -1e-9
    assert np.all(R[4] == 0) and np.all(R[:, 4] == 0)
    # where A is the larger in every direction, R is A; and R is neither A nor C here
    np.testing.assert_allclose(larger_covariance(A, 0.5 * A), A, rtol=1e-9, atol=0)
    assert not np.allclose(R, A) and not np.allclose(R, C)


def test_jackknife_covariance_of_a_mean_is_its_standard_error():
    # leave-one-out means: the jackknife covariance is exactly the sample covariance / n
    from handeye_cli.core.intrinsics_resample import resampled_covariance

    x = np.random.default_rng(1).normal(size=(20, 3)) * [1.0, 5.0, 0.01]
    reps = (x.sum(axis=0) - x) / (len(x) - 1)
    np.testing.assert_allclose(resampled_covariance(reps, "jackknife"), np.cov(x.T) / len(x), rtol=1e-12)


def test_warm_started_refit_returns_the_full_solution():
    # the resampled fits start at the full solution: on the same views they must stay there
    from handeye_cli.core.intrinsics import _free_map
    from handeye_cli.core.intrinsics_resample import refit

    views, _ = synth_views("plumb_bob", 12)
    opts = IntrinsicsOptions(drop_outliers=False)
    res = calibrate(views, W, H, opts)
    theta = refit(views, (W, H), opts, res.K, res.dist, _free_map(opts, res.K))
    np.testing.assert_allclose(theta, res.params, rtol=1e-6, atol=1e-9)


def test_plumb_bob_keeps_the_linearised_sigma():
    views, _ = synth_views("plumb_bob", 13)
    auto = calibrate(views, W, H, IntrinsicsOptions(drop_outliers=False))
    lin = calibrate(views, W, H, IntrinsicsOptions(drop_outliers=False, sigma_method="linearised"))
    assert auto.sigma_method == "linearised" and auto.cov_linearised is None
    np.testing.assert_array_equal(auto.cov, lin.cov)


def test_thin_prism_sigma_is_resampled_and_wider_along_the_tilt(monkeypatch):
    # the view bootstrap (warm-started), not thin_prism's default (test_intrinsics_bootstrap.py), on 6 draws
    from handeye_cli.core import intrinsics_resample

    monkeypatch.setattr(intrinsics_resample, "BOOTSTRAP_REPLICATES", 6)
    views, truth = synth_views("thin_prism", 204)
    opts = IntrinsicsOptions(model="thin_prism", drop_outliers=False, sigma_method="bootstrap")
    res = calibrate(views, W, H, opts)
    assert res.sigma_method == "bootstrap"
    lin = np.sqrt(np.diag(res.cov_linearised))
    sig = np.array([res.sigma[n] for n in res.param_names])
    assert np.all(sig >= lin * (1 - 1e-9))
    assert sig[2] > 2.0 * lin[2] and sig[3] > 2.0 * lin[3], (sig[:4], lin[:4])  # cx, cy: the tilt
    with pytest.raises(InputError):
        IntrinsicsOptions(model="thin_prism", sigma_method="delta")


def test_equidistant_recovers_a_fisheye():
    views, truth = synth_views("equidistant", seed=5)
    res = calibrate(views, W, H, IntrinsicsOptions(model="equidistant"))
    e, dof = nees(res, truth)
    assert e / dof < 5.0
    assert res.corner_sigma_px == pytest.approx(0.3, rel=0.1)


def test_fix_options_hold_parameters():
    views, _ = synth_views("plumb_bob", seed=6)
    res = calibrate(
        views, W, H, IntrinsicsOptions(fix_principal_point=True, fix_aspect_ratio=True, fix=("k3", "p1"))
    )
    assert res.K[0, 2] == pytest.approx((W - 1) / 2) and res.K[1, 2] == pytest.approx((H - 1) / 2)
    assert res.K[0, 0] == pytest.approx(res.K[1, 1])
    assert res.dist[4] == 0.0 and res.dist[2] == 0.0 and res.dist[3] == 0.0
    for n in ("cx", "cy", "k3", "p1", "p2"):
        assert res.sigma[n] == 0.0
    assert res.sigma["fx"] > 0 and res.sigma["fx"] == pytest.approx(
        res.sigma["fy"] * res.K[0, 0] / res.K[1, 1]
    )


def test_outlier_view_is_named_and_dropped():
    views, truth = synth_views("plumb_bob", seed=7)
    bad = views[4]
    rng = np.random.default_rng(0)
    views[4] = View(
        name=bad.name, object_m=bad.object_m, image_px=bad.image_px + rng.normal(0, 3.0, bad.image_px.shape)
    )
    res = calibrate(views, W, H)
    assert [name for name, _ in res.dropped] == [bad.name]
    assert res.outlier_threshold_px < res.dropped[0][1]
    assert bad.name not in res.views


def test_robust_loss_resists_bad_corners():
    views, truth = synth_views("plumb_bob", seed=8)
    rng = np.random.default_rng(1)
    corrupted = []
    for v in views:  # 3% of the corners 5-10 px off, spread over every view
        img = v.image_px.copy()
        hit = rng.random(len(img)) < 0.03
        img[hit] += rng.uniform(5, 10, (hit.sum(), 2)) * rng.choice([-1, 1], (hit.sum(), 2))
        corrupted.append(View(name=v.name, object_m=v.object_m, image_px=img))
    plain = calibrate(corrupted, W, H, IntrinsicsOptions(drop_outliers=False))
    robust = calibrate(corrupted, W, H, IntrinsicsOptions(drop_outliers=False, loss="soft_l1"))
    err_plain = np.abs(plain.params[:4] - truth[:4]).max()
    err_robust = np.abs(robust.params[:4] - truth[:4]).max()
    assert err_robust < 0.5 * err_plain
    assert robust.robust_scale_px is not None and robust.robust_scale_px < 1.0


def test_too_few_views_is_unsolvable():
    from handeye_cli.errors import UnsolvableError

    views, _ = synth_views("plumb_bob", seed=9, n_views=2)
    with pytest.raises(UnsolvableError):
        calibrate(views, W, H)


def test_opencv_calibrate_thin_prism_has_12_coefficients():
    views, truth = synth_views("thin_prism", seed=10, noise_px=0.05)
    _, K, dist, _, _ = opencv_calibrate(views, (W, H), IntrinsicsOptions(model="thin_prism"))
    assert dist.size == 12
    np.testing.assert_allclose(K[:2, :3].ravel()[[0, 2, 4, 5]], truth[[0, 2, 1, 3]], atol=2.0)


CAM0_T_CAM1 = se3.make_T(
    se3.matrix_from_rotvec(np.deg2rad([1.0, -3.0, 2.0])), np.array([0.06, 0.002, -0.001])
)


def synth_rig(seed: int, n_views: int = 20, noise_px: float = 0.3, model: str = "plumb_bob"):
    """Two cameras of ``model``, cam1 beside cam0; frames where both see the whole board."""
    rng = np.random.default_rng(seed)
    obj = board_points()
    K0 = K_FISHEYE if model == "equidistant" else K_TRUE
    K1 = K0 + np.array([[4.0, 0, -3.0], [0, 4.0, 2.0], [0, 0, 0]])
    d1 = DIST_TRUE[model] * 0.9
    cam1_T_cam0 = se3.invert_T(CAM0_T_CAM1)
    v0, v1 = [], []
    while len(v0) < n_views:
        T = random_cam_T_target(rng, K0, obj, model)
        p1 = se3.apply_T(cam1_T_cam0 @ T, obj)
        uv1 = project_truth(model, K1, d1, p1)
        if not np.all((uv1 > 0) & (uv1 < [W - 1, H - 1])):
            continue
        uv0 = project_truth(model, K0, DIST_TRUE[model], se3.apply_T(T, obj))
        name = f"frame {len(v0)}"
        v0.append(View(name=name, object_m=obj, image_px=uv0 + rng.normal(0, noise_px, uv0.shape)))
        v1.append(View(name=name, object_m=obj, image_px=uv1 + rng.normal(0, noise_px, uv1.shape)))
    return v0, v1


def _rig_nees(seeds, model: str = "plumb_bob") -> float:
    from handeye_cli.core.intrinsics_rig import calibrate_rig, rig_nees

    values = []
    opts = IntrinsicsOptions(model=model, drop_outliers=False)
    for seed in seeds:
        v0, v1 = synth_rig(seed, model=model)
        c0 = calibrate(v0, W, H, opts)
        c1 = calibrate(v1, W, H, opts)
        rig = calibrate_rig("cam1", list(zip(v0, v1, strict=True)), c0, c1)
        values.append(rig_nees(rig, CAM0_T_CAM1) / 6)
    return float(np.mean(values))


def test_rig_recovers_cam0_T_cam1_within_sigma():
    from handeye_cli.core.intrinsics_rig import calibrate_rig

    v0, v1 = synth_rig(300)
    c0 = calibrate(v0, W, H)
    c1 = calibrate(v1, W, H)
    rig = calibrate_rig("cam1", list(zip(v0, v1, strict=True)), c0, c1)
    err_mm = 1e3 * np.abs(rig.cam0_T_cam[:3, 3] - CAM0_T_CAM1[:3, 3])
    assert np.all(err_mm < 4 * rig.sigma_t_mm + 1e-9)
    assert np.all(rig.sigma_t_mm < 2.0) and rig.corner_sigma_px == pytest.approx(0.3, rel=0.1)
    assert 0.5 <= _rig_nees(range(301, 305)) <= 2.0


@pytest.mark.slow
def test_rig_nees_20_seeds():
    assert 0.5 <= _rig_nees(range(400, 420)) <= 2.0


def test_fisheye_rig_recovers_cam0_T_cam1_within_sigma():
    # cv2.fisheye.stereoCalibrate starts it; our Gauss-Newton and covariance through the fisheye Jacobian
    from handeye_cli.core.intrinsics_rig import calibrate_rig, rig_nees

    v0, v1 = synth_rig(310, model="equidistant")
    opts = IntrinsicsOptions(model="equidistant", drop_outliers=False)
    c0, c1 = calibrate(v0, W, H, opts), calibrate(v1, W, H, opts)
    rig = calibrate_rig("cam1", list(zip(v0, v1, strict=True)), c0, c1)
    err_mm = 1e3 * np.abs(rig.cam0_T_cam[:3, 3] - CAM0_T_CAM1[:3, 3])
    assert np.all(err_mm < 4 * rig.sigma_t_mm) and np.all(rig.sigma_t_mm < 3.0)
    assert rig.corner_sigma_px == pytest.approx(0.3, rel=0.1)
    assert rig_nees(rig, CAM0_T_CAM1) / 6 < 4.0  # measured 0.68; 20 seeds in the slow test


@pytest.mark.slow
def test_fisheye_rig_nees_20_seeds():
    # measured: mean 1.21 per dof (median 1.13), about 5 min on one loaded core
    assert 0.7 <= _rig_nees(range(500, 520), "equidistant") <= 1.4


def test_coverage_names_empty_cells_and_select_spreads_views():
    from handeye_cli.core.intrinsics_coverage import cell_name, empty_cells, select_views

    views, _ = synth_views("plumb_bob", seed=11, n_views=30)
    res = calibrate(views, W, H, IntrinsicsOptions(drop_outliers=False))
    assert empty_cells(views, W, H) == []
    left = [
        View(name=v.name, object_m=v.object_m, image_px=v.image_px[v.image_px[:, 0] < W / 3 - 1])
        for v in views
    ]
    names = [cell_name(i, j) for i, j in empty_cells(left, W, H)]
    assert names == ["top", "top-right", "centre", "middle-right", "bottom", "bottom-right"]
    picked = select_views(views, res.rvecs, W, H, 8)
    assert len(picked) == 8 and len(set(picked)) == 8
    # the chosen 8 cover the image as well as all 30 do, and better than the first 8
    assert empty_cells([views[k] for k in picked], W, H) == []
    from handeye_cli.core.intrinsics_coverage import SELECT_GRID, _cells

    def n_cells(vs):
        return len(set(np.concatenate([_cells(v.image_px, W, H, SELECT_GRID) for v in vs]).tolist()))

    assert n_cells([views[k] for k in picked]) >= n_cells(views[:8])
