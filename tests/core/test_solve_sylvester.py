"""The second paper's constrained Sylvester solve (docs/solvers.md#sylvester-solver)."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.solve.classic import tsai
from handeye_cli.core.solve.sylvester import solve_sylvester, sylvester_residual
from handeye_cli.model import Configuration
from tests.core.synth import make_scene, pose_errors

NOISE = {
    "cam_rot_noise_deg": 0.1,
    "cam_trans_noise_mm": 1.0,
    "robot_rot_noise_deg": 0.05,
    "robot_trans_noise_mm": 0.5,
}


def _perturbed(rng: np.random.Generator, X: np.ndarray) -> np.ndarray:
    """X turned by 10 deg about a random axis and moved by 50 mm in a random direction."""
    axis, shift = rng.normal(size=3), rng.normal(size=3)
    return X @ se3.make_T(
        se3.matrix_from_rotvec(axis / np.linalg.norm(axis) * np.radians(10.0)),
        shift / np.linalg.norm(shift) * 0.05,
    )


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_converges_from_a_perturbed_start(configuration, seed):
    """From 10 deg / 50 mm away on noise-free data to 1e-9.

    Measured: 3e-13 to 5e-12 deg and 2e-12 to 5e-11 mm, 51 to 79 CG
    iterations, one multiplier round (the optimum has zero multipliers).
    """
    rng = np.random.default_rng(seed)
    sc = make_scene(rng, configuration)
    X0 = _perturbed(rng, sc.X)
    rot0, trans0 = pose_errors(X0, sc.X)
    assert rot0 > 9.9 and trans0 > 40.0  # a solver that returned its start would fail below
    X, Y, diag = solve_sylvester(sc.base_T_flange, sc.cam_T_target, configuration, X0=X0)
    for est, truth in ((X, sc.X), (Y, sc.Y)):
        rot, trans = pose_errors(est, truth)
        assert rot < 1e-9 and trans < 1e-9, (rot, trans)
    assert diag["cg_iterations"] > 10 and diag["outer_iterations"] >= 1
    assert diag["constraint_violation"] < 1e-10
    assert diag["residual"] < 1e-20 < diag["residual_start"]


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("seed", [3, 4])
def test_noisy_at_least_as_good_as_tsai_in_the_sylvester_residual(configuration, seed):
    sc = make_scene(np.random.default_rng(seed), configuration, n=12, **NOISE)
    X_t, _, _ = tsai(sc.base_T_flange, sc.cam_T_target, configuration)
    X, _, diag = solve_sylvester(sc.base_T_flange, sc.cam_T_target, configuration)
    r_tsai = sylvester_residual(X_t, sc.base_T_flange, sc.cam_T_target, configuration)
    r_syl = sylvester_residual(X, sc.base_T_flange, sc.cam_T_target, configuration)
    assert r_syl <= r_tsai * (1 + 1e-12)
    assert diag["residual"] == pytest.approx(r_syl, rel=1e-9)
    assert diag["residual_start"] == pytest.approx(r_tsai, rel=1e-9)
    assert diag["constraint_violation"] < 1e-10
    rot, trans = pose_errors(X, sc.X)
    assert rot < 0.5 and trans < 5.0


def test_residual_is_unit_free():
    sc = make_scene(np.random.default_rng(8), Configuration.eye_in_hand, **NOISE)
    P_mm, C_mm, X_mm = sc.base_T_flange.copy(), sc.cam_T_target.copy(), sc.X.copy()
    for T in (P_mm, C_mm, X_mm):
        T[..., :3, 3] *= 1000.0
    r_m = sylvester_residual(sc.X, sc.base_T_flange, sc.cam_T_target, Configuration.eye_in_hand)
    r_mm = sylvester_residual(X_mm, P_mm, C_mm, Configuration.eye_in_hand)
    assert r_mm == pytest.approx(r_m, rel=1e-12)
