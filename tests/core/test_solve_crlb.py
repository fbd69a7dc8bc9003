"""Cramer-Rao bound of pose pairs (issue 11) against the refinement's errors over seeds."""

from __future__ import annotations

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.solve import solve
from handeye_cli.core.solve.crlb import cramer_rao_bound
from handeye_cli.core.solve.refine import refine
from handeye_cli.model import Configuration
from tests.core.synth import make_scene

NOISE = {
    "cam_rot_noise_deg": 0.05,
    "cam_trans_noise_mm": 0.5,
    "robot_rot_noise_deg": 0.02,
    "robot_trans_noise_mm": 0.2,
}
SIGMAS = {"cam_sigma_deg": 0.05, "cam_sigma_mm": 0.5, "robot_sigma_deg": 0.02, "robot_sigma_mm": 0.2}
EIH = Configuration.eye_in_hand
#: median of the norm of a 3-D standard Gaussian over sqrt(3): the median error of an efficient estimator
#: is about this times the bound's sqrt(trace).
MEDIAN_CHI3 = 0.888


def _bound(seed: int, n: int, scale: float = 1.0):
    truth = make_scene(np.random.default_rng(seed), EIH, n=n, dof=6)
    sig = {k: scale * v for k, v in SIGMAS.items()}
    return truth, cramer_rao_bound(truth.base_T_flange, truth.cam_T_target, EIH, truth.X, truth.Y, **sig)


def test_the_bound_scales_with_the_noise_and_shrinks_with_more_poses():
    _, b1 = _bound(0, 20)
    _, b2 = _bound(0, 20, scale=2.0)
    np.testing.assert_allclose(b2.covariance, 4.0 * b1.covariance, rtol=1e-6, atol=1e-18)
    _, b50 = _bound(0, 50)
    assert b50.trans_X_mm < b1.trans_X_mm and b50.rot_X_deg < b1.rot_X_deg


def test_the_refinement_reaches_the_bound_and_the_linear_start_does_not():
    """8 seeds, 20 poses, eye-in-hand: median error / bound-median of X, refined and linear."""
    ref, lin, bound = [], [], []
    for seed in range(8):
        truth, b = _bound(seed, 20)
        sc = make_scene(np.random.default_rng(seed), EIH, n=20, dof=6, **NOISE)
        start = solve(sc.base_T_flange, sc.cam_T_target, EIH)
        r = refine(sc.base_T_flange, sc.cam_T_target, EIH, start.X, start.Y, **SIGMAS)
        for out, X in ((ref, r.X), (lin, start.X)):
            out.append(
                (
                    np.degrees(se3.rotation_distance(X[:3, :3], truth.X[:3, :3])),
                    1e3 * np.linalg.norm(X[:3, 3] - truth.X[:3, 3]),
                )
            )
        bound.append((b.rot_X_deg, b.trans_X_mm))
    B = MEDIAN_CHI3 * np.median(bound, axis=0)
    ratio_ref, ratio_lin = np.median(ref, axis=0) / B, np.median(lin, axis=0) / B
    print("refined / CRLB", ratio_ref, "linear / CRLB", ratio_lin)
    assert np.all(ratio_ref < 1.5) and np.all(ratio_ref > 0.5)
    assert np.all(ratio_ref < ratio_lin)


def test_the_marginal_bound_equals_the_full_models():
    """The 12-parameter information (robot noise in the residual covariance) against the full J^T J over
    X, Y and every robot pose, by finite differences: the same bound (Woodbury), 6-DOF and 4-DOF."""
    from handeye_cli.core.solve import VerticalConstraint
    from handeye_cli.core.solve.crlb import fisher_information, whitening

    for configuration in Configuration:
        for dof in (6, 4):
            sc = make_scene(np.random.default_rng(5), configuration, n=8, dof=dof)
            con = (
                VerticalConstraint(target_height_m=sc.target_height_m, sigma_m=1e-3)
                if configuration is Configuration.eye_to_hand
                else VerticalConstraint(target_z_in_base_m=sc.target_z_in_base_m, sigma_m=1e-3)
            )
            cov_c = np.diag(np.repeat([np.radians(0.05) ** 2, 0.5e-3**2], 3))
            W = whitening(np.broadcast_to(cov_c, (8, 6, 6)), "test")
            args = (sc.base_T_flange, sc.cam_T_target, configuration, sc.X, sc.Y, W, 0.02, 0.2, dof, con)
            fast, full = fisher_information(*args), fisher_information(*args, full=True)
            np.testing.assert_allclose(fast, full, rtol=1e-4, atol=1e-6 * np.abs(full).max())
