"""Every solver on 6-DOF data, agreement with OpenCV, and the input checks of ``solve``."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.solve import (
    SOLVERS,
    HandEyeResult,
    VerticalConstraint,
    classic,
    loop_residuals,
    robotworld,
    solve,
)
from handeye_cli.core.solve.opencv import (
    HAND_EYE_METHODS,
    ROBOT_WORLD_METHODS,
    opencv_hand_eye,
    opencv_robot_world,
)
from handeye_cli.errors import InputError, UnsolvableError
from handeye_cli.model import Configuration
from tests.core.synth import make_scene, pose_errors

NOISE = {
    "cam_rot_noise_deg": 0.1,
    "cam_trans_noise_mm": 1.0,
    "robot_rot_noise_deg": 0.05,
    "robot_trans_noise_mm": 0.5,
}
#: Identical algorithms agree to rounding; measured below 1e-11 deg and 1e-11 mm.
AGREE_DEG = AGREE_MM = 1e-6


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(11)


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("solver", SOLVERS)
def test_noise_free_recovery(rng, solver, configuration):
    sc = make_scene(rng, configuration)
    result = solve(sc.base_T_flange, sc.cam_T_target, configuration, solver=solver)
    assert isinstance(result, HandEyeResult) and result.dof == 6 and result.solver == solver
    for est, truth in ((result.X, sc.X), (result.Y, sc.Y)):
        rot, trans = pose_errors(est, truth)
        assert rot < 1e-9 and trans < 1e-9, (rot, trans)
    d = result.diagnostics
    assert max(d["loop_rot_deg"]) < 1e-9 and max(d["loop_trans_mm"]) < 1e-9
    assert d["vertical_correction"] == {"applied": False, "reason": "6-DOF motion observes the height"}
    assert result.x_name == ("flange_T_cam" if configuration is Configuration.eye_in_hand else "base_T_cam")
    with pytest.raises(ValueError):
        result.X[0, 0] = 2.0


def test_diagnostics_are_plain_python(rng):
    import json

    sc = make_scene(rng, Configuration.eye_to_hand, **NOISE)
    result = solve(sc.base_T_flange, sc.cam_T_target, Configuration.eye_to_hand)
    json.dumps(result.diagnostics)
    assert len(result.diagnostics["loop_rot_deg"]) == len(sc.base_T_flange)


@pytest.mark.parametrize("configuration", [*Configuration])
def test_opencv_adapter_pins_the_conventions(rng, configuration):
    sc = make_scene(rng, configuration)
    for method in HAND_EYE_METHODS:
        assert (
            max(pose_errors(opencv_hand_eye(sc.base_T_flange, sc.cam_T_target, configuration, method), sc.X))
            < 1e-9
        )
    for method in ROBOT_WORLD_METHODS:
        X, Y = opencv_robot_world(sc.base_T_flange, sc.cam_T_target, configuration, method)
        assert max(pose_errors(X, sc.X)) < 1e-9 and max(pose_errors(Y, sc.Y)) < 1e-9


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("method", [*HAND_EYE_METHODS])
@pytest.mark.parametrize("max_angle_deg", [45.0, 80.0])
def test_agrees_with_opencv_calibrate_hand_eye(method, configuration, max_angle_deg):
    """Same noisy data, same pairs: OpenCV 5.1 forms every pair i < j (``pairs="all"``), not consecutive ones.

    Tolerance 1e-6 deg / 1e-6 mm; measured differences are below 1e-11 for
    all five. Tsai: OpenCV 5.1 drops motions with ``2 sin(theta/2)`` outside
    [0.3, 1.7]; we reproduce it with ``angle_range_deg``. ``max_angle_deg=80``
    gives pairs turning up to 160 deg, past the 120 deg where quaternion
    signs need fixing (both fix them).
    """
    sc = make_scene(np.random.default_rng(3), configuration, n=12, max_angle_deg=max_angle_deg, **NOISE)
    kw = {"angle_range_deg": classic.OPENCV_TSAI_ANGLE_RANGE_DEG} if method == "tsai" else {}
    X, _, _ = getattr(classic, method)(sc.base_T_flange, sc.cam_T_target, configuration, **kw)
    X_cv = opencv_hand_eye(sc.base_T_flange, sc.cam_T_target, configuration, method)
    rot, trans = pose_errors(X, X_cv)
    assert rot < AGREE_DEG and trans < AGREE_MM
    assert 0.01 < pose_errors(X, sc.X)[0] < 0.5  # the noise is visible: the agreement is not trivial


def test_opencv_uses_all_pairs_and_filters_tsai_motions():
    """Which pairs OpenCV forms, measured on this data.

    Park with consecutive pairs differs from OpenCV by 0.07 deg, with all
    pairs by 1e-14 deg. Our Tsai on every motion differs from OpenCV's
    filtered Tsai by 0.004 deg / 0.13 mm.
    """
    configuration = Configuration.eye_in_hand
    sc = make_scene(np.random.default_rng(3), configuration, **NOISE)
    X_cv = opencv_hand_eye(sc.base_T_flange, sc.cam_T_target, configuration, "park")
    X_cons, _, _ = classic.park(sc.base_T_flange, sc.cam_T_target, configuration, pairs="consecutive")
    assert pose_errors(X_cons, X_cv)[0] > 0.01
    X_t, _, _ = classic.tsai(sc.base_T_flange, sc.cam_T_target, configuration)
    X_tcv = opencv_hand_eye(sc.base_T_flange, sc.cam_T_target, configuration, "tsai")
    assert pose_errors(X_t, X_tcv)[0] > 1e-4


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("method", [*ROBOT_WORLD_METHODS])
def test_agrees_with_opencv_robot_world(method, configuration):
    """Shah and Li on the camera-left chain as OpenCV builds it: measured below 1e-11 deg / 1e-11 mm."""
    sc = make_scene(np.random.default_rng(5), configuration, n=12, **NOISE)
    X, Y, _ = getattr(robotworld, method)(sc.base_T_flange, sc.cam_T_target, configuration)
    X_cv, Y_cv = opencv_robot_world(sc.base_T_flange, sc.cam_T_target, configuration, method)
    for ours, theirs in ((X, X_cv), (Y, Y_cv)):
        rot, trans = pose_errors(ours, theirs)
        assert rot < AGREE_DEG and trans < AGREE_MM


def test_loop_residuals_zero_at_truth_and_positive_off_it(rng):
    for configuration in Configuration:
        sc = make_scene(rng, configuration)
        rot, trans = loop_residuals(sc.X, sc.Y, sc.base_T_flange, sc.cam_T_target, configuration)
        assert rot.shape == trans.shape == (len(sc.base_T_flange),)
        assert rot.max() < 1e-9 and trans.max() < 1e-9
        X_off = sc.X @ se3.make_T(np.eye(3), [0.001, 0.0, 0.0])
        _, trans = loop_residuals(X_off, sc.Y, sc.base_T_flange, sc.cam_T_target, configuration)
        assert trans.min() > 0.5


def test_6dof_constraint_is_not_used(rng):
    sc = make_scene(rng, Configuration.eye_to_hand)
    result = solve(
        sc.base_T_flange,
        sc.cam_T_target,
        Configuration.eye_to_hand,
        constraints=VerticalConstraint(target_height_m=1.0),
    )
    assert max(pose_errors(result.X, sc.X)) < 1e-9
    assert "target_height_m not used" in result.diagnostics["vertical_correction"]["reason"]


# --- degenerate and malformed inputs -------------------------------------------------------


def test_fewer_than_three_poses(rng):
    sc = make_scene(rng, Configuration.eye_in_hand, n=2)
    with pytest.raises(UnsolvableError, match="need at least 3 poses, got 2"):
        solve(sc.base_T_flange, sc.cam_T_target, Configuration.eye_in_hand)


def test_identical_poses(rng):
    sc = make_scene(rng, Configuration.eye_in_hand, n=5)
    P = sc.base_T_flange.copy()
    P[2:] = P[1]
    with pytest.raises(
        UnsolvableError, match=r"only 2 distinct robot poses among 5 \(base_T_flange\[2\] repeats \[1\]\)"
    ):
        solve(P, sc.cam_T_target, Configuration.eye_in_hand)


def test_nan_pose(rng):
    sc = make_scene(rng, Configuration.eye_in_hand)
    C = sc.cam_T_target.copy()
    C[4, 1, 3] = np.nan
    with pytest.raises(InputError, match=r"cam_T_target\[4\]: transform has non-finite values"):
        solve(sc.base_T_flange, C, Configuration.eye_in_hand)


def test_shapes_and_names(rng):
    sc = make_scene(rng, Configuration.eye_in_hand)
    with pytest.raises(InputError, match=r"base_T_flange has 10 poses but cam_T_target has 9"):
        solve(sc.base_T_flange, sc.cam_T_target[:9], Configuration.eye_in_hand)
    with pytest.raises(InputError, match=r"cam_T_target: expected shape \(N, 4, 4\), got \(10, 3, 4\)"):
        solve(sc.base_T_flange, sc.cam_T_target[:, :3], Configuration.eye_in_hand)
    with pytest.raises(InputError, match="solver: expected one of kronecker, tsai"):
        solve(sc.base_T_flange, sc.cam_T_target, Configuration.eye_in_hand, solver="opencv")
    with pytest.raises(InputError, match="dof: expected 4 or 6, got 5"):
        solve(sc.base_T_flange, sc.cam_T_target, Configuration.eye_in_hand, dof=5)


def test_parallel_axes_with_6dof_claimed(rng):
    sc = make_scene(rng, Configuration.eye_to_hand, dof=4)
    with pytest.raises(
        UnsolvableError,
        match=r"all 9 motions rotate about parallel axes \(spread 0.0 deg\); "
        "a rotation about another axis is needed, or this is a 4-DOF robot: "
        "give --dof 4 and a height constraint",
    ):
        solve(sc.base_T_flange, sc.cam_T_target, Configuration.eye_to_hand, dof=6)


def test_parallel_tilted_axes_detected(rng):
    """A 6-DOF arm turned about one tilted axis only: refused even without --dof."""
    axis = np.array([0.6, 0.0, 0.8])
    P = se3.make_T(se3.matrix_from_rotvec(np.outer(np.linspace(-0.6, 0.6, 7), axis)), rng.normal(size=(7, 3)))
    X = se3.make_T(se3.random_rotation(rng), [0.05, 0.0, 0.1])
    C = se3.invert_T(X) @ se3.invert_T(P) @ se3.make_T(np.eye(3), [0.5, 0.0, 0.0])
    with pytest.raises(UnsolvableError, match="all 6 motions rotate about parallel axes"):
        solve(P, C, Configuration.eye_in_hand)


def test_dof4_claimed_on_6dof_data(rng):
    sc = make_scene(rng, Configuration.eye_in_hand)
    with pytest.raises(InputError, match="--dof 4 given, but the robot rotates about several axes"):
        solve(sc.base_T_flange, sc.cam_T_target, Configuration.eye_in_hand, dof=4)


def test_robot_never_rotates(rng):
    P = se3.make_T(np.repeat(np.eye(3)[None], 5, 0), rng.normal(size=(5, 3)))
    C = se3.invert_T(P)
    with pytest.raises(UnsolvableError, match="the robot never rotates"):
        solve(P, C, Configuration.eye_in_hand)
