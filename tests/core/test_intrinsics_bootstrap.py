"""thin_prism's default 1-sigma, the parametric bootstrap of calibrations from scratch
(core/intrinsics_resample.py): the simulation, its agreement with the linearised sigma where that one is
right (plumb_bob), OpenCV as the oracle of the point estimate, and the NEES of the reported covariance
over two disjoint seed ranges (docs/intrinsics.md)."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from handeye_cli.core.intrinsics import IntrinsicsOptions, _free_map, calibrate, projection_nees
from handeye_cli.core.intrinsics_resample import (
    parametric_replicates,
    refit,
    simulated_views,
    spiked_covariance,
)
from tests.core.test_intrinsics import H, W, central_rays, default_calibration, synth_views


def test_simulated_views_are_the_estimate_plus_the_corner_noise_and_a_cold_refit_finds_it():
    views, _ = synth_views("plumb_bob", 12)
    opts = IntrinsicsOptions(drop_outliers=False)
    res = calibrate(views, W, H, opts)
    clean = simulated_views(dataclasses.replace(res, corner_sigma_px=0.0), views, np.random.default_rng(0))
    noisy = simulated_views(res, views, np.random.default_rng(0))
    d = np.concatenate([(n.image_px - c.image_px).ravel() for n, c in zip(noisy, clean, strict=True)])
    assert d.std() == pytest.approx(res.corner_sigma_px, rel=0.05) and abs(d.mean()) < 0.05 * d.std()
    # the clean corners are the estimate's: its residuals are the data's, and a calibration from
    # scratch (not from the estimate) on them returns the estimate, to the float32 rounding of the
    # corners OpenCV takes (measured 1.2e-4 sigma at most)
    r = np.concatenate([(v.image_px - c.image_px).ravel() for v, c in zip(views, clean, strict=True)])
    assert np.sqrt(np.mean(r**2) * 2) == pytest.approx(res.rms_px, rel=1e-6)
    theta = refit(clean, (W, H), opts, np.eye(3), np.zeros(5), _free_map(opts, res.K), warm=False)
    off = np.abs(theta - res.params) / np.sqrt(np.diag(res.cov))
    assert off.max() < 1e-3, off


def test_spiked_covariance_keeps_the_linearised_one_unless_the_replicates_show_more():
    rng = np.random.default_rng(0)
    p, n = 16, 64
    scale = np.r_[np.logspace(2, -5, p), 0.0]  # parameters of very different units, the last one fixed
    A0 = rng.normal(size=(p, p))
    A = np.zeros((p + 1, p + 1))
    A[:p, :p] = (A0 @ A0.T / p + 0.1 * np.eye(p)) * np.outer(scale[:p], scale[:p])
    Lc = np.linalg.cholesky(A[:p, :p])  # whitened coordinates z: x = Lc z

    def moment(spike_z: np.ndarray | None) -> np.ndarray:
        z = rng.normal(size=(n, p))
        if spike_z is not None:
            z += rng.normal(size=(n, 1)) * spike_z
        x = z @ Lc.T
        M = np.zeros_like(A)
        M[:p, :p] = x.T @ x / n
        return M

    # replicates of the linearised covariance itself: their eigenvalues stay below the edge, nothing changes
    np.testing.assert_allclose(spiked_covariance(A, moment(None), n), A, rtol=1e-9, atol=0)
    # 50 more linearised variances along e: widened there by what they show (51 within the noise of 64
    # draws), and only there (R - A of rank 1)
    e = rng.normal(size=p)
    e /= np.linalg.norm(e)
    R = spiked_covariance(A, moment(np.sqrt(50.0) * e), n)
    assert np.all(R[p] == 0) and np.all(R[:, p] == 0)
    Li = np.linalg.inv(Lc)
    lam, U = np.linalg.eigh(Li @ (R[:p, :p] - A[:p, :p]) @ Li.T)
    assert np.all(np.abs(lam[:-1]) < 1e-6 * lam[-1]) and abs(U[:, -1] @ e) > 0.95
    assert 1 + lam[-1] == pytest.approx(51.0, rel=0.4)


def test_parametric_bootstrap_of_plumb_bob_spreads_as_its_linearised_sigma():
    # plumb_bob's likelihood is Gaussian: the cold refits' spread is the linearised sigma (30 replicates,
    # a sigma to +-13 %); replicates without noise, or with noise per point instead of per coordinate,
    # would not
    views, _ = synth_views("plumb_bob", 13)
    opts = IntrinsicsOptions(drop_outliers=False)
    res = calibrate(views, W, H, opts)
    reps = parametric_replicates(res, views, opts, _free_map(opts, res.K), 30)
    assert reps.shape == (30, 9)
    spread = np.sqrt(np.mean((reps - res.params) ** 2, axis=0))
    lin = np.sqrt(np.diag(res.cov))
    np.testing.assert_allclose(spread / lin, 1.0, atol=0.35)
    assert 0.8 < np.exp(np.mean(np.log(spread / lin))) < 1.2, spread / lin


def test_thin_prism_point_estimate_is_opencv():
    import cv2

    views, _ = synth_views("thin_prism", 3)
    res = default_calibration("thin_prism", 3)  # shared with tests/cli/test_intrinsics.py
    assert res.dropped == [] and res.sigma_method == "parametric_bootstrap"
    obj = [v.object_m.astype(np.float32) for v in views]
    img = [v.image_px.astype(np.float32) for v in views]
    flags = cv2.CALIB_RATIONAL_MODEL | cv2.CALIB_THIN_PRISM_MODEL
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)  # ours (core/intrinsics.py)
    rms, K, D, _, _ = cv2.calibrateCamera(obj, img, (W, H), None, None, flags=flags, criteria=criteria)
    ours = np.concatenate([res.K.ravel(), res.dist])
    theirs = np.concatenate([K.ravel(), D.ravel()[:12]])
    nz = theirs != 0
    assert np.max(np.abs(ours[nz] - theirs[nz]) / np.abs(theirs[nz])) < 1e-6
    assert res.rms_px == pytest.approx(rms, rel=1e-6)
    # OpenCV's default stop (30 iterations) ends elsewhere along the flat valley of the tilt: the
    # principal point within a few reported sigmas of ours (measured in docs/intrinsics.md)
    _, K30, _, _, _ = cv2.calibrateCamera(obj, img, (W, H), None, None, flags=flags)
    for n, (i, j) in {"cx": (0, 2), "cy": (1, 2)}.items():
        assert abs(K30[i, j] - K[i, j]) < 3 * res.sigma[n], (n, K30[i, j], K[i, j], res.sigma[n])


@functools.cache
def _thin_prism_nees(seeds: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Projection NEES / dof of thin_prism with the reported (default) and the linearised covariance,
    from the same fits (about 6 s CPU a seed)."""
    reported, linearised = [], []
    for seed in seeds:
        views, truth = synth_views("thin_prism", seed)
        res = calibrate(views, W, H, IntrinsicsOptions(model="thin_prism", drop_outliers=False))
        assert res.sigma_method == "parametric_bootstrap" and res.n_replicates == 16
        for out, r in ((reported, res), (linearised, dataclasses.replace(res, cov=res.cov_linearised))):
            e, dof = projection_nees(r, truth, central_rays("thin_prism"))
            out.append(e / dof)
    return np.array(reported), np.array(linearised)


def test_thin_prism_reported_sigma_covers_the_valley_fast():
    # the calibration the other default-run tests share (seed 3, default options); seed 205, NEES / dof
    # 139 linearised and 1.42 reported, and the 20-seed ranges are in the slow test
    _, truth = synth_views("thin_prism", 3)
    res = default_calibration("thin_prism", 3)
    assert res.sigma_method == "parametric_bootstrap" and res.n_replicates == 16
    rays = central_rays("thin_prism")
    e, dof = projection_nees(res, truth, rays)
    e_lin, dof_lin = projection_nees(dataclasses.replace(res, cov=res.cov_linearised), truth, rays)
    assert e_lin / dof_lin > 10 and e / dof < 3, (e / dof, e_lin / dof_lin)  # measured 0.98 and 14.3
    lin = np.sqrt(np.diag(res.cov_linearised))
    sig = np.array([res.sigma[n] for n in res.param_names])
    assert np.all(sig >= lin * (1 - 1e-9))  # never below the linearised sigma
    assert sig[2] > 2.0 * lin[2] and sig[3] > 2.0 * lin[3], (sig[:4], lin[:4])  # cx, cy: the tilt


@pytest.mark.slow
@pytest.mark.parametrize("first", [200, 300])  # 300-319: held out, not looked at while choosing
def test_thin_prism_reported_sigma_nees_20_seeds(first):
    # heavy-tailed for the linearised sigma (like rational_polynomial's): the median is asserted
    reported, linearised = _thin_prism_nees(tuple(range(first, first + 20)))
    assert 0.7 <= float(np.median(reported)) <= 1.4, reported
    assert float(np.mean(reported)) <= 2.0, reported
    assert float(np.median(linearised)) > 1.4, linearised  # the linearised sigma fails this test
