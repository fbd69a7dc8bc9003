"""Kronecker solver with unit scaling (docs/solvers.md#unit-scaling)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handeye_cli.core import se3
from handeye_cli.core.motions import relative_motions
from handeye_cli.core.solve import classic
from handeye_cli.core.solve.kronecker import kronecker_from_motions, kronecker_system, solve_kronecker
from handeye_cli.errors import UnsolvableError
from handeye_cli.model import Configuration
from tests.core.synth import make_scene, pose_errors

NOISE = {
    "cam_rot_noise_deg": 0.1,
    "cam_trans_noise_mm": 1.0,
    "robot_rot_noise_deg": 0.05,
    "robot_trans_noise_mm": 0.5,
}


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(7)


def _in_mm(T: np.ndarray) -> np.ndarray:
    T = np.array(T, dtype=float)
    T[..., :3, 3] *= 1000.0
    return T


def test_system_rows_vanish_at_the_truth(rng):
    sc = make_scene(rng, Configuration.eye_in_hand)
    A, B, _ = relative_motions(sc.base_T_flange, sc.cam_T_target, Configuration.eye_in_hand)
    M, b = kronecker_system(A, B, 0.3)
    x = np.concatenate([sc.X[:3, :3].reshape(9, order="F"), sc.X[:3, 3] / 0.3])
    assert np.max(np.abs(M @ x - b)) < 1e-12


@pytest.mark.parametrize("configuration", [*Configuration])
def test_noise_free_recovery_and_diagnostics(rng, configuration):
    sc = make_scene(rng, configuration)
    X, Y, diag = solve_kronecker(sc.base_T_flange, sc.cam_T_target, configuration)
    for est, truth in ((X, sc.X), (Y, sc.Y)):
        rot, trans = pose_errors(est, truth)
        assert rot < 1e-9 and trans < 1e-9
    assert diag["rank"] == 12
    assert diag["raw_orthogonality"] < 1e-12
    assert diag["null_space"] == [] and diag["degenerate_directions"] == []
    assert len(diag["singular_values"]) == 12
    assert 1 <= diag["condition_number"] < 1e3


@pytest.mark.parametrize("configuration", [*Configuration])
def test_rescaling_units_leaves_the_result_unchanged(rng, configuration):
    sc = make_scene(rng, configuration, **NOISE)
    X_m, _, d_m = solve_kronecker(sc.base_T_flange, sc.cam_T_target, configuration)
    X_mm, _, d_mm = solve_kronecker(_in_mm(sc.base_T_flange), _in_mm(sc.cam_T_target), configuration)
    assert se3.rotation_distance(X_m[:3, :3], X_mm[:3, :3]) < 1e-12
    assert np.max(np.abs(X_mm[:3, 3] / 1000.0 - X_m[:3, 3])) < 1e-12
    np.testing.assert_allclose(d_mm["singular_values"], d_m["singular_values"], rtol=1e-12, atol=1e-14)
    assert d_mm["raw_orthogonality"] == pytest.approx(d_m["raw_orthogonality"], rel=1e-9, abs=1e-15)


def test_unscaled_andreff_depends_on_the_unit(rng):
    """Why the scaling matters: the joint system without it changes with the unit.

    Measured here: 0.12 deg and 2.5 mm between the answers in m and in mm.
    """
    sc = make_scene(rng, Configuration.eye_to_hand, **NOISE)
    X_m, _, _ = classic.andreff(sc.base_T_flange, sc.cam_T_target, Configuration.eye_to_hand)
    X_mm, _, _ = classic.andreff(_in_mm(sc.base_T_flange), _in_mm(sc.cam_T_target), Configuration.eye_to_hand)
    assert np.degrees(se3.rotation_distance(X_m[:3, :3], X_mm[:3, :3])) > 0.01


@pytest.mark.parametrize("configuration", [*Configuration])
def test_noisy_error_is_small(rng, configuration):
    sc = make_scene(rng, configuration, n=15, **NOISE)
    X, _, diag = solve_kronecker(sc.base_T_flange, sc.cam_T_target, configuration)
    rot, trans = pose_errors(X, sc.X)
    assert rot < 0.5 and trans < 5.0
    assert 1e-4 < diag["raw_orthogonality"] < 0.1


@pytest.mark.parametrize("configuration", [*Configuration])
def test_4dof_data_rank_11_and_the_null_vector_is_tz(rng, configuration):
    sc = make_scene(rng, configuration, dof=4)
    A, B, _ = relative_motions(sc.base_T_flange, sc.cam_T_target, configuration)
    sol = kronecker_from_motions(A, B)
    assert sol.diagnostics["rank"] == 11
    (null,) = sol.diagnostics["null_space"]
    assert abs(abs(null[11]) - 1) < 1e-12  # t_z of X, nothing else
    (words,) = sol.diagnostics["degenerate_directions"]
    assert "unobservable from motion" in words["description"]
    assert pose_errors(se3.make_T(sol.R, sol.t), sc.X)[0] < 1e-9  # rotation is fine, t_z is not


def test_no_translation_refused(rng):
    R = se3.random_rotation(rng, 5)
    P = se3.make_T(R, np.zeros((5, 3)))
    X = se3.make_T(se3.random_rotation(rng), [0.0, 0.0, 0.0])
    C = se3.invert_T(X) @ se3.invert_T(P) @ se3.make_T(np.eye(3), [0.0, 0.0, 0.0])
    with pytest.raises(UnsolvableError, match="no robot motion translates"):
        solve_kronecker(P, C, Configuration.eye_in_hand)


@settings(deadline=None, derandomize=True, max_examples=30)
@given(seed=st.integers(0, 2**32 - 1), eye_in_hand=st.booleans(), n=st.integers(3, 12))
def test_kronecker_recovers_random_x_and_y(seed, eye_in_hand, n):
    configuration = Configuration.eye_in_hand if eye_in_hand else Configuration.eye_to_hand
    sc = make_scene(np.random.default_rng(seed), configuration, n=n, max_angle_deg=60.0)
    X, Y, _ = solve_kronecker(sc.base_T_flange, sc.cam_T_target, configuration)
    assert max(pose_errors(X, sc.X)) < 1e-8
    assert max(pose_errors(Y, sc.Y)) < 1e-8
