"""Nonlinear refinement with robot priors and its covariance (docs/solvers.md#covariance-and-nees)."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.solve import VerticalConstraint, solve
from handeye_cli.core.solve.refine import refine
from handeye_cli.errors import InputError
from handeye_cli.model import Configuration
from tests.core.synth import make_scene, pose_errors

SIGMA = {"cam_sigma_deg": 0.1, "cam_sigma_mm": 1.0, "robot_sigma_deg": 0.05, "robot_sigma_mm": 0.5}
NOISE = {
    "cam_rot_noise_deg": 0.1,
    "cam_trans_noise_mm": 1.0,
    "robot_rot_noise_deg": 0.05,
    "robot_trans_noise_mm": 0.5,
}
E2H, EIH = Configuration.eye_to_hand, Configuration.eye_in_hand


def _error(T: np.ndarray, T_true: np.ndarray) -> np.ndarray:
    """Left-perturbation error ``[rotvec(R R_true^T), t - t_true]`` (rad, m)."""
    return np.concatenate([se3.rotvec_from_matrix(T[:3, :3] @ T_true[:3, :3].T), T[:3, 3] - T_true[:3, 3]])


def _constraint(sc, rng, sigma_m: float) -> VerticalConstraint:
    """The scene's height, measured with a 1-sigma error of ``sigma_m``."""
    noise = sigma_m * rng.normal()
    if sc.configuration is E2H:
        return VerticalConstraint(target_height_m=sc.target_height_m + noise, sigma_m=sigma_m)
    return VerticalConstraint(target_z_in_base_m=sc.target_z_in_base_m + noise, sigma_m=sigma_m)


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("dof", [6, 4])
def test_nees_matches_the_number_of_parameters(configuration, dof):
    """Mean NEES of the 12 parameters of X and Y over 25 seeds, 10 poses each.

    Measured (30 seeds): 12.6 / 11.7 (6-DOF eye-in-hand / eye-to-hand),
    12.1 / 12.7 (4-DOF, height known to 1 mm). Required: 0.7 x 12 to 1.4 x 12.
    """
    nees, err_linear, err_refined = [], [], []
    for seed in range(25):
        rng = np.random.default_rng(seed)
        sc = make_scene(rng, configuration, n=10, dof=dof, **NOISE)
        constraint = _constraint(sc, rng, 1e-3) if dof == 4 else None
        start = solve(sc.base_T_flange, sc.cam_T_target, configuration, constraints=constraint)
        r = refine(
            sc.base_T_flange,
            sc.cam_T_target,
            configuration,
            start.X,
            start.Y,
            dof=dof,
            constraint=constraint,
            **SIGMA,
        )
        e = np.concatenate([_error(r.X, sc.X), _error(r.Y, sc.Y)])
        nees.append(e @ np.linalg.solve(r.covariance, e))
        err_linear.append(pose_errors(start.X, sc.X)[1])
        err_refined.append(pose_errors(r.X, sc.X)[1])
    assert 0.7 * 12 < np.mean(nees) < 1.4 * 12
    assert np.mean(err_refined) < np.mean(err_linear)


def test_noise_free_stays_exact_and_4dof_corrections_are_4dof():
    rng = np.random.default_rng(1)
    sc = make_scene(rng, E2H, dof=4, flange_down=True)
    constraint = VerticalConstraint(target_height_m=sc.target_height_m, sigma_m=1e-3)
    start = solve(sc.base_T_flange, sc.cam_T_target, E2H, constraints=constraint)
    r = refine(
        sc.base_T_flange, sc.cam_T_target, E2H, start.X, start.Y, dof=4, constraint=constraint, **SIGMA
    )
    assert max(pose_errors(r.X, sc.X)) < 1e-7 and max(pose_errors(r.Y, sc.Y)) < 1e-7
    assert np.all(r.robot_corrections[:, :2] == 0)  # no roll or pitch corrections on a 4-DOF robot
    assert r.diagnostics["constraint"]["source"] == "target_height_m"


def test_the_unobservable_direction_carries_the_constraint_sigma():
    """4-DOF eye-to-hand: the 1-sigma of X's height is the height's own (5 mm), not a pseudo-inverse's 0."""
    rng = np.random.default_rng(2)
    sc = make_scene(rng, E2H, n=12, dof=4, **NOISE)
    constraint = VerticalConstraint(target_height_m=sc.target_height_m, sigma_m=5e-3)
    start = solve(sc.base_T_flange, sc.cam_T_target, E2H, constraints=constraint)
    r = refine(
        sc.base_T_flange, sc.cam_T_target, E2H, start.X, start.Y, dof=4, constraint=constraint, **SIGMA
    )
    assert r.sigma_X_mm[2] == pytest.approx(5.0, rel=0.05)
    assert r.sigma_X_mm[0] < 3.0 and r.sigma_X_mm[1] < 3.0


def test_robust_loss_resists_an_outlier():
    rng = np.random.default_rng(3)
    sc = make_scene(rng, EIH, n=12, **NOISE)
    C = sc.cam_T_target.copy()
    C[5] = C[5] @ se3.make_T(se3.Rx(np.radians(3.0)), [0.02, 0.0, 0.0])  # a bad detection
    start = solve(sc.base_T_flange, C, EIH)
    plain = refine(sc.base_T_flange, C, EIH, start.X, start.Y, **SIGMA)
    robust = refine(sc.base_T_flange, C, EIH, start.X, start.Y, loss="cauchy", **SIGMA)
    assert pose_errors(robust.X, sc.X)[1] < 0.5 * pose_errors(plain.X, sc.X)[1]


def test_refine_input_checks():
    sc = make_scene(np.random.default_rng(4), E2H, dof=4)
    with pytest.raises(InputError, match="4-DOF refinement needs the height and its sigma"):
        refine(sc.base_T_flange, sc.cam_T_target, E2H, sc.X, sc.Y, dof=4, **SIGMA)
    with pytest.raises(InputError, match="cam_sigma_mm: expected a positive number, got 0"):
        refine(sc.base_T_flange, sc.cam_T_target, E2H, sc.X, sc.Y, **{**SIGMA, "cam_sigma_mm": 0})
    with pytest.raises(InputError, match="loss: expected one of linear"):
        refine(sc.base_T_flange, sc.cam_T_target, E2H, sc.X, sc.Y, loss="l1", **SIGMA)
