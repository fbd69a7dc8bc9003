"""Relative motions, robot-world form, axis spread and screw invariants (docs/frames.md)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handeye_cli.core import se3
from handeye_cli.core.motions import (
    pair_indices,
    relative_motions,
    robot_world_form,
    rotation_axis_spread,
    screw_invariants,
    y_from_x,
)
from handeye_cli.errors import InputError
from handeye_cli.model import Configuration
from tests.core.synth import make_scene


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240611)


def test_pair_indices_modes():
    assert pair_indices(4, "all").tolist() == [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]
    assert pair_indices(4, "consecutive").tolist() == [[0, 1], [1, 2], [2, 3]]
    assert pair_indices(4, "star").tolist() == [[0, 1], [0, 2], [0, 3]]
    with pytest.raises(InputError, match="pairs: expected one of all, consecutive, star"):
        pair_indices(4, "every")


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("pairs", ["all", "consecutive", "star"])
def test_relative_motions_satisfy_ax_xb(rng, configuration, pairs):
    sc = make_scene(rng, configuration, n=6)
    A, B, idx = relative_motions(sc.base_T_flange, sc.cam_T_target, configuration, pairs)
    assert A.shape == B.shape == (len(idx), 4, 4)
    np.testing.assert_allclose(A @ sc.X, sc.X @ B, atol=1e-12)


@pytest.mark.parametrize("configuration", [*Configuration])
def test_robot_world_form_and_y_from_x(rng, configuration):
    sc = make_scene(rng, configuration, n=6)
    A, B = robot_world_form(sc.base_T_flange, sc.cam_T_target, configuration)
    np.testing.assert_allclose(A @ sc.X, sc.Y @ B, atol=1e-12)
    np.testing.assert_allclose(
        y_from_x(sc.X, sc.base_T_flange, sc.cam_T_target, configuration), sc.Y, atol=1e-12
    )


@settings(deadline=None, derandomize=True, max_examples=25)
@given(seed=st.integers(0, 2**32 - 1), eye_in_hand=st.booleans())
def test_relative_motions_property(seed, eye_in_hand):
    configuration = Configuration.eye_in_hand if eye_in_hand else Configuration.eye_to_hand
    sc = make_scene(np.random.default_rng(seed), configuration, n=4, max_angle_deg=90.0)
    A, B, _ = relative_motions(sc.base_T_flange, sc.cam_T_target, configuration)
    np.testing.assert_allclose(A @ sc.X, sc.X @ B, atol=1e-11)


@pytest.mark.parametrize("flange_down", [False, True])
def test_axis_spread_detects_4dof(rng, flange_down):
    sc = make_scene(rng, Configuration.eye_to_hand, dof=4, flange_down=flange_down)
    spread = rotation_axis_spread(sc.base_T_flange)
    assert spread.spread_deg < 1e-9
    assert spread.axis_tilt_deg < 1e-6
    np.testing.assert_allclose(spread.axis_in_base, [0, 0, 1], atol=1e-9)
    assert spread.flange_z == ("down" if flange_down else "up")
    assert spread.max_rotation_deg > 10


def test_axis_spread_of_6dof_and_of_one_tilted_axis(rng):
    sc = make_scene(rng, Configuration.eye_in_hand)
    assert rotation_axis_spread(sc.base_T_flange).spread_deg > 10
    axis = np.array([1.0, 2.0, 0.5]) / np.linalg.norm([1.0, 2.0, 0.5])
    R0 = se3.random_rotation(rng)
    P = se3.make_T(
        se3.matrix_from_rotvec(np.outer(np.linspace(-0.5, 0.7, 8), axis)) @ R0, rng.normal(size=(8, 3))
    )
    spread = rotation_axis_spread(P)
    assert spread.spread_deg < 1e-9
    assert abs(abs(spread.axis_in_base @ axis) - 1) < 1e-12
    assert spread.axis_tilt_deg == pytest.approx(np.degrees(np.arccos(axis[2])), abs=1e-6)


@pytest.mark.parametrize("configuration", [*Configuration])
def test_screw_invariants_hold_whatever_x_and_flag_a_bad_pair(rng, configuration):
    sc = make_scene(rng, configuration, n=8, max_angle_deg=90.0)
    A, B, _ = relative_motions(sc.base_T_flange, sc.cam_T_target, configuration, "consecutive")
    inv = screw_invariants(A, B)
    assert np.max(np.abs(inv.angle_diff_rad)) < 1e-12
    assert np.max(np.abs(inv.pitch_diff_m)) < 1e-12
    assert np.all(np.abs(inv.translation_norm_diff_m) <= inv.chord * np.linalg.norm(sc.X[:3, 3]) + 1e-12)
    # a camera pose from the wrong moment breaks the two motions that use it
    C = sc.cam_T_target.copy()
    C[3] = C[3] @ se3.exp_se3(np.array([0.05, -0.02, 0.03, 0.01, 0.02, -0.01]))
    A, B, _ = relative_motions(sc.base_T_flange, C, configuration, "consecutive")
    bad = screw_invariants(A, B)
    flagged = np.abs(bad.angle_diff_rad) > 1e-3
    assert flagged.tolist() == [False, False, True, True, False, False, False]


def test_screw_pitch_ratio_gives_the_unit_away(rng):
    sc = make_scene(rng, Configuration.eye_in_hand, n=6)
    C_mm = sc.cam_T_target.copy()
    C_mm[:, :3, 3] *= 1000.0
    A, B, _ = relative_motions(sc.base_T_flange, C_mm, Configuration.eye_in_hand)
    inv = screw_invariants(A, B)
    big = np.abs(inv.pitch_a_m) > 1e-3
    np.testing.assert_allclose(inv.pitch_b_m[big] / inv.pitch_a_m[big], 1000.0, rtol=1e-9)


def test_screw_invariants_near_half_turn_compare_magnitudes():
    X = se3.make_T(se3.Rx(0.3) @ se3.Ry(-0.2), [0.1, 0.0, 0.05])
    A = se3.make_T(se3.matrix_from_rotvec(np.array([[0.0, 0.0, np.pi - 1e-4]])), [[0.1, 0.2, 0.3]])
    B = se3.invert_T(X) @ A @ X
    inv = screw_invariants(A, B)
    assert inv.near_half_turn.tolist() == [True]
    assert abs(inv.pitch_diff_m[0]) < 1e-12
    assert inv.pitch_a_m[0] == pytest.approx(0.3, abs=1e-12)
