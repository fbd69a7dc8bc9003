"""Systematic robot error models: undoing, observability, compensation (docs/solvers.md#systematic-robot-models)."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.convert import scenario_from_dict
from handeye_cli.core.simulate import reported_pose_at, simulate_session
from handeye_cli.core.solve.bundle import bundle_adjust
from handeye_cli.core.solve.systematic import SYSTEMATIC_MODELS, systematic_model
from handeye_cli.errors import InputError
from tests.core.test_bundle import NOISE, NOISE_FREE, SIGMAS, left_error, point_error_mm, record
from tests.scenarios import BOARDS, CAMERAS, scenario_doc

#: An arm6 workspace wide enough for a translation scale to show: 20 views, 0.35 to 0.9 m, 45 deg tilt.
WIDE = {"n_poses": 20, "distance_range_m": [0.35, 0.9], "tilt_max_deg": 45.0}
HALF_PERCENT = [0.005, 0.005, 0.005]


@pytest.mark.parametrize(
    ("robot_type", "name", "params"),
    [
        ("arm6", "scale", [0.004, -0.003, 0.006]),
        ("arm6", "affine", [0.004, 0, 0, 0, -0.003, 0, 0, 0, 0.006]),
        ("parallel4", "scale+yaw_scale", [0.004, -0.003, 0.006, 0.01]),
    ],
)
def test_true_poses_undo_the_simulators_injection(robot_type, name, params):
    configuration = "eye_in_hand" if robot_type == "arm6" else "eye_to_hand"
    scale = [params[0], params[4], params[8]] if name == "affine" else params[:3]
    errors = {**NOISE_FREE, "robot_scale": scale, "robot_yaw_scale": params[3] if len(params) == 4 else 0.0}
    doc = scenario_doc(
        configuration, robot_type, cameras=CAMERAS[:1], board=BOARDS["chessboard"], errors=errors
    )
    session = simulate_session(scenario_from_dict(doc, "test"), np.random.default_rng(0))
    reported = np.stack([reported_pose_at(session, f.stamp_ns) for f in session.frames])
    true = np.stack([f.base_T_flange for f in session.frames])
    model = systematic_model(name, 6 if robot_type == "arm6" else 4)
    assert np.max(np.abs(reported - true)) > 1e-4
    np.testing.assert_allclose(model.true_poses(reported, np.asarray(params)), true, atol=1e-12)


def test_noise_free_scale_is_exact_and_a_constant_offset_is_absorbed_by_y():
    """Reported ``t'' = (1 + S) t + c``: S comes out exactly, and ``c / (1 + S)`` lands in Y = base_T_target."""
    S = np.array([0.005, -0.004, 0.003])
    rec = record("eye_in_hand_6dof", 0, errors={**NOISE_FREE, "robot_scale": S.tolist()}, robot=WIDE)
    sc = rec.scenario
    offset = np.array([0.05, -0.02, 0.03])
    P = rec.base_T_flange.copy()
    P[:, :3, 3] += offset
    for reported, shift in ((rec.base_T_flange, np.zeros(3)), (P, offset / (1 + S))):
        r = bundle_adjust(
            reported,
            rec.observations,
            sc.cameras,
            sc.board.object_points(),
            sc.configuration,
            systematic="scale",
            **SIGMAS,
        )
        np.testing.assert_allclose(r.systematic_values, S, atol=1e-9)
        assert np.max(np.abs(left_error(r.X, sc.X))) < 1e-8
        np.testing.assert_allclose(r.Y[:3, 3], sc.Y[:3, 3] + shift, atol=1e-8)
        assert r.systematic.unobservable == [] and np.all(r.systematic.observable)


def test_half_percent_scale_is_compensated():
    """Scale 0.5 % on every base axis, injected by the simulator; eye-in-hand, wide workspace, 6 seeds.

    Measured: mean point error of X 2.96 mm uncompensated, 0.63 mm with
    ``systematic="scale"`` (ratio 0.21); the estimates sit 2.7 to 7.1 sigma from
    zero and within 3 sigma of 0.005. On this scenario's narrower default
    workspace (12 views, 0.55 to 0.7 m, 25 deg) the scale is barely observable
    (sigma 0.4 to 0.6 %) and compensation only reaches a ratio of 0.68.
    """
    plain, compensated = [], []
    for seed in range(6):
        rec = record("eye_in_hand_6dof", seed, errors={**NOISE, "robot_scale": HALF_PERCENT}, robot=WIDE)
        plain.append(point_error_mm(rec.bundle().X, rec.scenario.X, rec.cam_T_target))
        r = rec.bundle(systematic="scale")
        compensated.append(point_error_mm(r.X, rec.scenario.X, rec.cam_T_target))
        assert np.all(np.abs(r.systematic_values - 0.005) < 3 * r.systematic_sigmas)
    assert np.mean(compensated) < np.mean(plain) / 3


def test_scale_without_injection_stays_within_two_sigma_of_zero():
    """No scale injected, 6 seeds, 3 axes each: measured largest ``|s| / sigma`` 1.56.

    The price of estimating it anyway, measured over 8 seeds: the mean point
    error of X grows from 0.36 mm to 0.65 mm (the scale's own uncertainty).
    """
    z = []
    for seed in range(6):
        rec = record("eye_in_hand_6dof", seed, robot=WIDE)
        r = rec.bundle(systematic="scale")
        z.append(r.systematic_values / r.systematic_sigmas)
    assert np.all(np.abs(z) < 2.0)


def test_an_axis_the_robot_never_moves_along_is_reported_and_not_estimated():
    """4-DOF robot at one height: s_z is a constant offset (relative singular value 2.4e-4), absorbed."""
    flat = {"cylinder": {"center_m": [0.0, 0.0, -0.8], "radius_m": 0.1, "height_m": 0.0}}
    rec = record("eye_to_hand_4dof", 0, robot=flat)
    r = rec.bundle(systematic="scale")
    a = r.systematic
    np.testing.assert_array_equal(a.observable, [True, True, False])
    assert len(a.unobservable) == 1 and "s_z" in a.unobservable[0] and "base z" in a.unobservable[0]
    assert "not estimated" in a.unobservable[0]
    assert r.systematic_values[2] == 0.0 and np.isnan(r.systematic_sigmas[2])
    assert np.all(np.isfinite(r.systematic_sigmas[:2]))


def test_a_turn_of_the_reported_translations_about_base_z_is_unobservable_on_4dof():
    """``A_xy - A_yx`` turns every reported translation about base z: X and Y turn with it (9e-10)."""
    rec = record("eye_to_hand_4dof", 0)
    r = rec.bundle(systematic="affine")
    (words,) = r.systematic.unobservable
    assert "A_xy" in words and "A_yx" in words


def test_yaw_scale_is_estimated_on_4dof():
    """1 % yaw scale injected (reported yaw = 1.01 true yaw), eye-to-hand 4-DOF, 4 seeds.

    Judged on the horizontal translation of X, the part motion observes (the
    height comes from the 1 mm constraint; docs/errors.md#translation-error).
    Measured: 5.19 mm uncompensated, 0.52 mm compensated; s_yaw estimated as
    0.0095, 0.0101, 0.0100, 0.0109 with sigma 0.0007; with the model the X and
    Y estimates equal those of the same session without the injected scale.
    """
    plain, compensated = [], []
    for seed in range(4):
        rec = record("eye_to_hand_4dof", seed, errors={**NOISE, "robot_yaw_scale": 0.01})
        X_true = rec.scenario.X
        plain.append(np.linalg.norm(rec.bundle().X[:2, 3] - X_true[:2, 3]))
        r = rec.bundle(systematic="yaw_scale")
        compensated.append(np.linalg.norm(r.X[:2, 3] - X_true[:2, 3]))
        assert abs(r.systematic_values[0] - 0.01) < 3 * r.systematic_sigmas[0]
    assert np.mean(compensated) < np.mean(plain) / 3


def test_unknown_or_misapplied_models_are_refused():
    with pytest.raises(InputError, match="expected one of"):
        systematic_model("quadratic", 6)
    with pytest.raises(InputError, match="4-DOF robots only"):
        systematic_model("yaw_scale", 6)
    assert set(SYSTEMATIC_MODELS) == {"none", "scale", "affine", "yaw_scale", "scale+yaw_scale"}
