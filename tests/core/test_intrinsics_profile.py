"""thin_prism's 1-sigma from the profile likelihood (core/intrinsics_profile.py): the integration on
known profiles, the profile of a well-posed model being its quadratic, OpenCV as the oracle of the
point estimate, and the NEES of the reported covariance over seeds (docs/intrinsics.md)."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from handeye_cli.core.intrinsics import IntrinsicsOptions, calibrate, projection_nees
from handeye_cli.core.intrinsics_profile import _second_moment
from tests.core.test_intrinsics import H, W, central_rays, synth_views

NODES = np.array([-32.0, -16, -8, -4, -2, -1, 0, 1, 2, 4, 8, 16, 32])


def test_second_moment_of_a_gaussian_profile_is_the_linearised_step():
    g = np.array([2.0, -1.0, 0.5])
    M, var_t = _second_moment(NODES, NODES**2, NODES[:, None] * g)
    # piecewise-linear Delta between the nodes 2 and 4 is above the parabola: a little narrower
    np.testing.assert_allclose(M, np.outer(g, g), rtol=0.05)
    assert var_t == pytest.approx(1.0, rel=0.05)


def test_second_moment_counts_the_bend_of_the_path_and_a_flat_profile():
    g, h = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.3, 0.0])
    fine = np.linspace(-32, 32, 6401)  # dense nodes: the integral itself, E[t^2] = 1, E[t^4] = 3
    M, _ = _second_moment(fine, fine**2, fine[:, None] * g + fine[:, None] ** 2 * h)
    np.testing.assert_allclose(M, np.outer(g, g) + 3 * np.outer(h, h), rtol=1e-3, atol=1e-6)
    # flat to +-8, then a wall: the variance of a uniform on [-8, 8], 64 / 3
    delta = np.where(np.abs(NODES) <= 8, 0.0, 100.0)
    _, var_t = _second_moment(NODES, delta, NODES[:, None] * g)
    assert var_t == pytest.approx(64 / 3, rel=0.1)
    # the lowest point, not the estimate, is the peak: a profile lower at t = 2 moves the weight there
    _, var_shift = _second_moment(fine, (fine - 2) ** 2 - 4, fine[:, None] * g)
    assert var_shift == pytest.approx(1 + 4, rel=1e-3)


def test_profile_of_a_well_posed_model_is_its_quadratic():
    # plumb_bob at 0.3 px: the likelihood is Gaussian, so the profile rises as t^2 and the covariance
    # is the linearised one; a profile that did nothing or another thing would not
    views, _ = synth_views("plumb_bob", 100)
    opts = IntrinsicsOptions(drop_outliers=False)
    lin = calibrate(views, W, H, dataclasses.replace(opts, sigma_method="linearised"))
    res = calibrate(views, W, H, dataclasses.replace(opts, sigma_method="profile"))
    assert res.sigma_method == "profile" and len(res.profiles) == 2
    np.testing.assert_array_equal(res.params, lin.params)  # the estimate is OpenCV's, untouched
    for prof in res.profiles:
        for t in (-2.0, -1.0, 1.0, 2.0):
            assert prof.delta[prof.t == t][0] == pytest.approx(t**2, rel=0.1), (t, prof.delta)
        assert 0.9 < prof.sigma_ratio < 1.1 and not prof.truncated
    ratio = np.array([res.sigma[n] / lin.sigma[n] for n in res.param_names])
    assert np.all(np.abs(ratio - 1) < 0.1), ratio


def test_thin_prism_point_estimate_is_opencv():
    import cv2

    views, truth = synth_views("thin_prism", 3)
    res = calibrate(
        views, W, H, IntrinsicsOptions(model="thin_prism", drop_outliers=False, sigma_method="linearised")
    )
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
    prof = calibrate(views, W, H, IntrinsicsOptions(model="thin_prism", drop_outliers=False))
    assert prof.sigma_method == "profile"
    for n, (i, j) in {"cx": (0, 2), "cy": (1, 2)}.items():
        assert abs(K30[i, j] - K[i, j]) < 3 * prof.sigma[n], (n, K30[i, j], K[i, j], prof.sigma[n])


@functools.cache
def _thin_prism_nees(seeds: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Projection NEES / dof of thin_prism with the reported (profile) and the linearised covariance,
    from the same fits (about 17 s CPU a seed)."""
    reported, linearised = [], []
    for seed in seeds:
        views, truth = synth_views("thin_prism", seed)
        res = calibrate(views, W, H, IntrinsicsOptions(model="thin_prism", drop_outliers=False))
        assert res.sigma_method == "profile"
        for out, r in ((reported, res), (linearised, dataclasses.replace(res, cov=res.cov_linearised))):
            e, dof = projection_nees(r, truth, central_rays("thin_prism"))
            out.append(e / dof)
    return np.array(reported), np.array(linearised)


def test_thin_prism_profile_sigma_covers_the_tilt_fast():
    # the two seeds of 200-219 where the linearised sigma is worst (NEES / dof 25 and 139)
    reported, linearised = _thin_prism_nees((204, 205))
    assert np.all(linearised > 20) and np.all(reported < 0.4 * linearised), (reported, linearised)


@pytest.mark.slow
def test_thin_prism_profile_sigma_is_less_optimistic_than_the_linearised_20_seeds():
    reported, linearised = _thin_prism_nees(tuple(range(200, 220)))
    # measured: median 1.53 against 2.92, mean 4.56 against 73.7 (docs/intrinsics.md)
    assert np.median(reported) < 0.6 * np.median(linearised), (reported, linearised)
    assert np.mean(reported) < 0.1 * np.mean(linearised)


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="thin_prism's profile sigma is still optimistic on a few seeds (median projection NEES/dof 1.53, "
    "mean 4.56 over seeds 200-219; linearised 2.92 and 73.7): the valley of the tilt is followed by LM "
    "from the estimate's whitening only, and a few truths lie beyond what the profiles reach "
    "(docs/intrinsics.md)",
)
def test_thin_prism_reported_sigma_nees_20_seeds():
    # heavy-tailed like rational_polynomial's: the median is asserted against the 0.7-1.4 target
    reported, _ = _thin_prism_nees(tuple(range(200, 220)))
    assert 0.7 <= float(np.median(reported)) <= 1.4, reported
