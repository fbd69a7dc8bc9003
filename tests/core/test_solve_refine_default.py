"""The default pose-pair refinement (issue 11): noise from the data, robust, from any start.

`handeye solve` on pose pairs runs ``refine(..., loss="huber", estimate_noise=True)`` from the
Kronecker solve; these tests hold that configuration to the truth of the simulator.
"""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.chain import perturb
from handeye_cli.core.solve import VerticalConstraint, solve
from handeye_cli.core.solve.refine import linearise, refine
from handeye_cli.model import Configuration
from handeye_cli.stages.solve_refine import POSE_PAIR_CAM_MODEL, POSE_PAIR_COVARIANCE
from tests.core.synth import make_scene, pose_errors

E2H, EIH = Configuration.eye_to_hand, Configuration.eye_in_hand
NOISE = {
    "cam_rot_noise_deg": 0.05,
    "cam_trans_noise_mm": 0.5,
    "robot_rot_noise_deg": 0.02,
    "robot_trans_noise_mm": 0.2,
}
#: Deliberately wrong starting sigmas (camera rotation 4x, translation 0.6x): the noise is estimated.
START = {"cam_sigma_deg": 0.2, "cam_sigma_mm": 0.3, "robot_sigma_deg": 0.02, "robot_sigma_mm": 0.2}
#: The stage's settings (stages/solve_refine.py): robust, noise from the data in the camera frame, the
#: model's covariance or the block jackknife's where larger.
DEFAULT = {
    "loss": "huber",
    "estimate_noise": True,
    "cam_model": POSE_PAIR_CAM_MODEL,
    "covariance": POSE_PAIR_COVARIANCE,
    **START,
}


def _constraint(sc, sigma_m=1e-3, noise=0.0):
    if sc.configuration is E2H:
        return VerticalConstraint(target_height_m=sc.target_height_m + noise, sigma_m=sigma_m)
    return VerticalConstraint(target_z_in_base_m=sc.target_z_in_base_m + noise, sigma_m=sigma_m)


def _error(T, T_true):
    return np.concatenate([se3.rotvec_from_matrix(T[:3, :3] @ T_true[:3, :3].T), T[:3, 3] - T_true[:3, 3]])


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("dof", [6, 4])
def test_analytic_jacobians_match_finite_differences(configuration, dof):
    sc = make_scene(
        np.random.default_rng(0), configuration, n=5, dof=dof, cam_rot_noise_deg=2, cam_trans_noise_mm=20
    )
    C_inv = se3.invert_T(sc.cam_T_target)
    con = _constraint(sc)
    src = con.given()[0]

    def lin(X, Y, P=sc.base_T_flange):
        return linearise(P, C_inv, configuration, X, Y, dof, con, src)

    at = lin(sc.X, sc.Y)
    h = 1e-7
    for k in range(12):
        d = np.zeros(12)
        d[k] = h
        plus = lin(perturb(sc.X, d[:6]), perturb(sc.Y, d[6:]))
        minus = lin(perturb(sc.X, -d[:6]), perturb(sc.Y, -d[6:]))
        np.testing.assert_allclose((plus.e - minus.e) / (2 * h), at.J[:, :, k], atol=1e-6)
        if dof == 4:
            assert (plus.height - minus.height) / (2 * h) == pytest.approx(at.height_grad[k], abs=1e-3)
    for k, col in enumerate(range(6) if dof == 6 else (3, 4, 5, 2)):  # [w, d] or [d_x, d_y, d_z, yaw]
        c = np.zeros(6)
        c[col] = h
        plus, minus = (
            lin(sc.X, sc.Y, perturb(sc.base_T_flange, c)),
            lin(sc.X, sc.Y, perturb(sc.base_T_flange, -c)),
        )
        np.testing.assert_allclose((plus.e - minus.e) / (2 * h), at.J_P[:, :, k], atol=1e-6)


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("dof", [6, 4])
def test_noise_free_is_exact_to_1e_9_with_the_default_settings(configuration, dof):
    sc = make_scene(np.random.default_rng(1), configuration, n=10, dof=dof)
    con = _constraint(sc) if dof == 4 else None
    start = solve(sc.base_T_flange, sc.cam_T_target, configuration, constraints=con)
    X0, Y0 = perturb(start.X, np.full(6, 1e-3)), perturb(start.Y, np.full(6, -1e-3))  # not the answer already
    r = refine(sc.base_T_flange, sc.cam_T_target, configuration, X0, Y0, dof=dof, constraint=con, **DEFAULT)
    assert max(pose_errors(r.X, sc.X)) < 1e-9 and max(pose_errors(r.Y, sc.Y)) < 1e-9
    assert np.all(r.weights == 1.0)


@pytest.mark.parametrize("configuration", [*Configuration])
def test_a_side_the_data_hold_exactly_weighs_no_pose_out(configuration):
    """Noise-free rotations, noisy translations (a table written with exact rotations): the rotation
    components settle at their floor, and the robust scale must not follow them to zero. Found by a
    12-pose eye-in-hand table that stopped with "the information of X and Y is singular": the scale
    was the median of all whitened components, half of them zero."""
    sc = make_scene(np.random.default_rng(3), configuration, n=12, cam_trans_noise_mm=0.1)
    start = solve(sc.base_T_flange, sc.cam_T_target, configuration)
    r = refine(sc.base_T_flange, sc.cam_T_target, configuration, start.X, start.Y, **DEFAULT)
    assert np.count_nonzero(r.weights == 1.0) >= 10, r.weights
    e = np.concatenate([_error(r.X, sc.X), _error(r.Y, sc.Y)])
    assert np.all(np.abs(e) < 4.0 * np.sqrt(np.diag(r.covariance))), (e, np.sqrt(np.diag(r.covariance)))


@pytest.mark.parametrize("configuration", [*Configuration])
def test_a_start_far_from_the_answer_converges_to_the_same_minimum(configuration):
    """20 deg and 100 mm off in X and Y: the linear start's answer, to 15 % of its sigma. With the camera-frame
    model's four camera components on 15 poses, the split between camera roll / lateral and robot noise is
    weakly seen and ends where each start leads it (measured: roll 0.71 vs 0.43 mrad, robot 0.27 vs 0.61
    mrad), which moves X and Y by 0.098 of their sigma; the isotropic model's two split alike to 0.010."""
    sc = make_scene(np.random.default_rng(2), configuration, n=15, **NOISE)
    start = solve(sc.base_T_flange, sc.cam_T_target, configuration)
    near = refine(sc.base_T_flange, sc.cam_T_target, configuration, start.X, start.Y, **DEFAULT)
    off = np.radians(20.0) / np.sqrt(3)
    X0 = perturb(sc.X, np.array([off, -off, off, 0.1, -0.05, 0.05]))
    Y0 = perturb(sc.Y, np.array([-off, off, off, -0.05, 0.1, 0.05]))
    assert pose_errors(X0, sc.X)[0] > 15.0  # degrees
    far = refine(sc.base_T_flange, sc.cam_T_target, configuration, X0, Y0, **DEFAULT)
    d = np.concatenate([_error(far.X, near.X), _error(far.Y, near.Y)])
    assert np.max(np.abs(d) / np.sqrt(np.diag(near.covariance))) < 0.15
    assert far.diagnostics["status"] == 1


def _bad(C, poses):
    C = C.copy()
    for i in poses:  # a wrong detection: 3 deg and 20 mm, 60 and 40 camera sigmas
        C[i] = C[i] @ se3.make_T(se3.Rx(np.radians(3.0)), [0.02, 0.0, 0.0])
    return C


@pytest.mark.parametrize("n_bad", [1, 2])
def test_one_or_two_gross_bad_poses_give_the_clean_answer(n_bad):
    """Median over 8 seeds of X's error with bad poses within 1.2x of the clean set's; the plain loss is not."""
    ratios, plain_ratios = [], []
    for seed in range(8):
        sc = make_scene(np.random.default_rng(10 + seed), EIH, n=20, **NOISE)
        P = sc.base_T_flange
        bad = [3, 11][:n_bad]
        C = _bad(sc.cam_T_target, bad)
        clean_start = solve(P, sc.cam_T_target, EIH)
        clean = refine(P, sc.cam_T_target, EIH, clean_start.X, clean_start.Y, **DEFAULT)
        start = solve(P, C, EIH)
        robust = refine(P, C, EIH, start.X, start.Y, **DEFAULT)
        plain = refine(P, C, EIH, start.X, start.Y, **{**DEFAULT, "loss": "linear"})
        assert np.all(robust.weights[bad] == 0.0) and robust.diagnostics["n_dropped"] == n_bad
        e_clean = np.array(pose_errors(clean.X, sc.X))
        ratios.append(np.array(pose_errors(robust.X, sc.X)) / e_clean)
        plain_ratios.append(np.array(pose_errors(plain.X, sc.X)) / e_clean)
    assert np.all(np.median(ratios, axis=0) < 1.2)
    assert np.all(np.median(plain_ratios, axis=0) > 3.0)


def _nees(configuration, dof, seeds, n):
    nees = []
    for seed in range(seeds):
        rng = np.random.default_rng(100 + seed)
        sc = make_scene(rng, configuration, n=n, dof=dof, **NOISE)
        con = _constraint(sc, 1e-3, 1e-3 * rng.normal()) if dof == 4 else None
        start = solve(sc.base_T_flange, sc.cam_T_target, configuration, constraints=con)
        r = refine(
            sc.base_T_flange,
            sc.cam_T_target,
            configuration,
            start.X,
            start.Y,
            dof=dof,
            constraint=con,
            **DEFAULT,
        )
        e = np.concatenate([_error(r.X, sc.X), _error(r.Y, sc.Y)])
        nees.append(e @ np.linalg.solve(r.covariance, e))
    return float(np.mean(nees))


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("dof", [6, 4])
def test_nees_of_the_default_fast(configuration, dof):
    """8 seeds, 20 poses: mean NEES of the 12 parameters within 0.5x to 1.8x of 12 (the slow test is tighter)."""
    assert 0.5 * 12 < _nees(configuration, dof, 8, 20) < 1.8 * 12


@pytest.mark.slow
@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("dof", [6, 4])
def test_nees_of_the_default_over_30_seeds(configuration, dof):
    """30 seeds, 20 poses, the noise estimated from the data and the huber loss: 0.7x to 1.4x of 12."""
    assert 0.7 * 12 < _nees(configuration, dof, 30, 20) < 1.4 * 12


def test_per_pose_covariances_are_used_and_their_scale_estimated():
    """Anisotropic camera covariances per pose, the noise drawn from 2x their sigma: the estimated factor is 2."""
    rng = np.random.default_rng(7)
    n = 40
    sc = make_scene(rng, EIH, n=n, robot_rot_noise_deg=0.02, robot_trans_noise_mm=0.2)
    sd = np.column_stack([np.radians(rng.uniform(0.02, 0.1, (n, 3))), 1e-3 * rng.uniform(0.2, 1.5, (n, 3))])
    cov = np.stack([np.diag(s**2) for s in sd])
    C = sc.cam_T_target @ se3.exp_se3(2.0 * sd * rng.normal(size=(n, 6)))
    start = solve(sc.base_T_flange, C, EIH)
    r = refine(sc.base_T_flange, C, EIH, start.X, start.Y, cam_covariances=cov, **DEFAULT)
    assert r.noise.sigmas["cam_scale"] == pytest.approx(2.0, rel=0.2)
    e = np.concatenate([_error(r.X, sc.X), _error(r.Y, sc.Y)])
    assert e @ np.linalg.solve(r.covariance, e) < 40.0  # chi-square(12) p = 1e-4
