"""The profile-likelihood 1-sigma (core/intrinsics_profile.py, ``sigma_method="profile"``, no longer
thin_prism's default: test_intrinsics_bootstrap.py): the integration on known profiles, the profile of a
well-posed model being its quadratic, and thin_prism's profile against the linearised sigma
(docs/intrinsics.md)."""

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


@functools.cache
def _thin_prism_nees(seeds: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Projection NEES / dof of thin_prism with the profile and the linearised covariance, from the same
    fits (about 17 s CPU a seed)."""
    reported, linearised = [], []
    for seed in seeds:
        views, truth = synth_views("thin_prism", seed)
        opts = IntrinsicsOptions(model="thin_prism", drop_outliers=False, sigma_method="profile")
        res = calibrate(views, W, H, opts)
        assert res.sigma_method == "profile"
        for out, r in ((reported, res), (linearised, dataclasses.replace(res, cov=res.cov_linearised))):
            e, dof = projection_nees(r, truth, central_rays("thin_prism"))
            out.append(e / dof)
    return np.array(reported), np.array(linearised)


@pytest.mark.slow
def test_thin_prism_profile_sigma_covers_the_tilt():
    # two seeds of 200-219 where the linearised sigma is bad (NEES / dof 25 and 139); over the 20 seeds
    # the profile gave median 1.53, mean 4.56 (docs/intrinsics.md), not honest: no longer the default
    reported, linearised = _thin_prism_nees((204, 205))
    assert np.all(linearised > 20) and np.all(reported < 0.4 * linearised), (reported, linearised)
