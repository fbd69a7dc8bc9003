"""4-DOF robots: detection, rank-11 solve, vertical correction, plate-flat tilt (docs/four-dof.md)."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.solve import HandEyeResult, VerticalConstraint, solve
from handeye_cli.core.solve.opencv import HAND_EYE_METHODS, opencv_hand_eye, opencv_robot_world
from handeye_cli.core.solve.vertical import solve_vertical
from handeye_cli.errors import InputError, UnsolvableError
from handeye_cli.model import Configuration
from tests.core.synth import Scene, make_scene, pose_errors

E2H, EIH = Configuration.eye_to_hand, Configuration.eye_in_hand


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(4)


def _height(sc: Scene, **extra) -> VerticalConstraint:
    """The number the user knows for the scene's configuration."""
    if sc.configuration is E2H:
        return VerticalConstraint(target_height_m=sc.target_height_m, **extra)
    return VerticalConstraint(target_z_in_base_m=sc.target_z_in_base_m, **extra)


def _assert_exact(result: HandEyeResult, sc: Scene, tol: float = 1e-9) -> None:
    for est, truth in ((result.X, sc.X), (result.Y, sc.Y)):
        rot, trans = pose_errors(est, truth)
        assert rot < tol and trans < tol, (rot, trans)


def _rebuild(sc: Scene, P: np.ndarray) -> Scene:
    """Same X and Y, other robot poses (noise-free)."""
    if sc.configuration is E2H:
        C = se3.invert_T(sc.X) @ P @ sc.Y
        h = float((P[0, :3, :3] @ sc.Y[:3, 3])[2])
    else:
        C = se3.invert_T(sc.X) @ se3.invert_T(P) @ sc.Y
        h = sc.target_height_m
    return Scene(sc.configuration, P, C, sc.X, sc.Y, h, sc.target_z_in_base_m, sc.camera_z_on_flange_m)


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("flange_down", [False, True])
def test_noise_free_full_3d_recovery_with_the_height(rng, configuration, flange_down):
    sc = make_scene(rng, configuration, dof=4, flange_down=flange_down)
    result = solve(sc.base_T_flange, sc.cam_T_target, configuration, constraints=_height(sc, sigma_m=1e-3))
    assert result.dof == 4
    _assert_exact(result, sc)
    d = result.diagnostics
    assert d["flange_z"] == ("down" if flange_down else "up")
    assert d["axis_spread_deg"] < 1e-9
    assert d["rank"] == 11 and d["solved_rank"] == 11
    vc = d["vertical_correction"]
    assert vc["applied"] and vc["source"] == (
        "target_height_m" if configuration is E2H else "target_z_in_base_m"
    )
    assert vc["sigma_m"] == 1e-3 and vc["offset_sigma_m"] == pytest.approx(1e-3, rel=1e-6)
    assert any("fixed by" in w["description"] for w in d["degenerate_directions"])


@pytest.mark.parametrize("flange_down", [False, True])
def test_eye_in_hand_camera_height_on_the_flange(rng, flange_down):
    sc = make_scene(rng, EIH, dof=4, flange_down=flange_down)
    constraint = VerticalConstraint(camera_z_on_flange_m=sc.camera_z_on_flange_m)
    result = solve(sc.base_T_flange, sc.cam_T_target, EIH, constraints=constraint)
    _assert_exact(result, sc)
    assert result.diagnostics["vertical_correction"]["source"] == "camera_z_on_flange_m"


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("flange_down", [False, True])
def test_plate_flat_constraint(rng, configuration, flange_down):
    sc = make_scene(rng, configuration, dof=4, flange_down=flange_down, target_flat=True)
    result = solve(
        sc.base_T_flange, sc.cam_T_target, configuration, constraints=_height(sc, target_flat=True)
    )
    _assert_exact(result, sc)
    flat = result.diagnostics["target_flat"]
    assert flat["applied"] and flat["normal_spread_deg"] < 1e-6 and flat["tilt_change_deg"] < 1e-9


def test_plate_flat_fixes_the_tilt_on_noisy_data(rng):
    """The tilt of R_X from the board normals beats the tilt from motion.

    Camera noise 0.1 deg / 1 mm, 8 poses, 8 seeds: mean tilt error 0.096 deg
    from motion alone, 0.038 deg with ``target_flat``.
    """
    tilt_motion, tilt_flat = [], []
    for seed in range(8):
        sc = make_scene(
            np.random.default_rng(seed),
            E2H,
            dof=4,
            target_flat=True,
            n=8,
            cam_rot_noise_deg=0.1,
            cam_trans_noise_mm=1.0,
        )
        for flat, out in ((False, tilt_motion), (True, tilt_flat)):
            r = solve(sc.base_T_flange, sc.cam_T_target, E2H, constraints=_height(sc, target_flat=flat))
            g, g_true = r.X[:3, :3].T @ [0, 0, 1], sc.X[:3, :3].T @ [0, 0, 1]
            out.append(np.degrees(np.arccos(np.clip(g @ g_true, -1, 1))))
    assert np.mean(tilt_flat) < 0.6 * np.mean(tilt_motion)


def test_plate_not_flat_is_refused(rng):
    sc = make_scene(rng, E2H, dof=4, target_flat=False)
    with pytest.raises(InputError, match="the plate is not mounted flat"):
        solve(sc.base_T_flange, sc.cam_T_target, E2H, constraints=_height(sc, target_flat=True))


@pytest.mark.parametrize("configuration", [*Configuration])
def test_no_change_of_height_still_exact(rng, configuration):
    sc = make_scene(rng, configuration, dof=4)
    P = sc.base_T_flange.copy()
    P[:, 2, 3] = 0.2
    sc = _rebuild(sc, P)
    result = solve(sc.base_T_flange, sc.cam_T_target, configuration, constraints=_height(sc))
    _assert_exact(result, sc)
    d = result.diagnostics
    assert d["height_change_rms_mm"] < 1e-9
    assert any("no change of height" in w["description"] for w in d["degenerate_directions"])


@pytest.mark.parametrize("configuration", [*Configuration])
def test_screws_about_one_vertical_line_refused(rng, configuration):
    sc = make_scene(rng, configuration, dof=4)
    n = len(sc.base_T_flange)
    P = se3.make_T(
        se3.Rz(np.linspace(-0.6, 0.8, n)),
        np.stack([np.full(n, 0.3), np.full(n, -0.1), np.linspace(0.1, 0.3, n)], -1),
    )
    sc = _rebuild(sc, P)
    with pytest.raises(UnsolvableError, match="all motions turn about one vertical line"):
        solve(sc.base_T_flange, sc.cam_T_target, configuration, constraints=_height(sc))


@pytest.mark.parametrize("configuration", [*Configuration])
def test_noisy_4dof_within_noise(rng, configuration):
    sc = make_scene(
        rng,
        configuration,
        dof=4,
        n=15,
        cam_rot_noise_deg=0.05,
        cam_trans_noise_mm=0.5,
        robot_rot_noise_deg=0.02,
        robot_trans_noise_mm=0.2,
    )
    result = solve(sc.base_T_flange, sc.cam_T_target, configuration, constraints=_height(sc))
    assert result.dof == 4
    rot, trans = pose_errors(result.X, sc.X)
    assert rot < 0.5 and trans < 5.0
    assert result.diagnostics["loop_trans_rms_mm"] < 5.0


@pytest.mark.parametrize(
    ("configuration", "option"), [(E2H, "--target-height-mm"), (EIH, "--target-z-in-base-mm")]
)
def test_4dof_without_a_height_names_the_option(rng, configuration, option):
    sc = make_scene(rng, configuration, dof=4)
    with pytest.raises(UnsolvableError, match=f"camera height is unobservable from motion; give {option}"):
        solve(sc.base_T_flange, sc.cam_T_target, configuration)
    with pytest.raises(UnsolvableError, match=r"4-DOF robot \(all rotations about base z, spread 0.00 deg\)"):
        solve(
            sc.base_T_flange, sc.cam_T_target, configuration, constraints=VerticalConstraint(target_flat=True)
        )


def test_height_for_the_other_configuration_refused(rng):
    sc = make_scene(rng, EIH, dof=4)
    with pytest.raises(InputError, match="--target-height-mm applies to eye_to_hand, not eye_in_hand"):
        solve(sc.base_T_flange, sc.cam_T_target, EIH, constraints=VerticalConstraint(target_height_m=0.05))
    with pytest.raises(InputError, match="give one height, got 2"):
        VerticalConstraint(target_height_m=0.05, camera_z_on_flange_m=0.1)


@pytest.mark.parametrize(
    "solver", ["tsai", "park", "horaud", "andreff", "daniilidis", "shah", "li", "sylvester"]
)
def test_classic_solvers_refuse_4dof(rng, solver):
    sc = make_scene(rng, E2H, dof=4)
    with pytest.raises(
        UnsolvableError, match=f"solver '{solver}' is not defined for a 4-DOF robot.*kronecker"
    ):
        solve(sc.base_T_flange, sc.cam_T_target, E2H, solver=solver, constraints=_height(sc))


def test_common_axis_not_vertical_refused(rng):
    sc = make_scene(rng, E2H, dof=4)
    tilt = se3.make_T(se3.Rx(np.radians(10.0)), np.zeros(3))
    P = tilt @ sc.base_T_flange  # a 4-DOF robot whose base frame is tilted by 10 deg
    with pytest.raises(
        UnsolvableError, match="expects rotations about base z, but the common axis is 10.0 deg"
    ):
        solve_vertical(P, sc.cam_T_target, E2H, _height(sc))


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("flange_down", [False, True])
def test_opencv_is_wrong_on_4dof_data(rng, configuration, flange_down):
    """What OpenCV 5.1 returns on the same noise-free 4-DOF data, next to our exact answer.

    Measured over seeds 0-2 (docs/four-dof.md lists them): Tsai and
    Horaud rotate X by 11 to 175 deg; Park returns NaN with flange z up (and
    a rotation 53 deg off with flange z down); Andreff gets R_X right but
    returns t_z = 0 (the minimum-norm point of the null space); Daniilidis
    gets R_X right and t_z off by 0.1 to 160 m; Li gets R_X right and t_z off
    by 4 to 650 mm; Shah raises ("determinant(R) is null").
    """
    sc = make_scene(rng, configuration, dof=4, flange_down=flange_down)
    ours = solve(sc.base_T_flange, sc.cam_T_target, configuration, constraints=_height(sc))
    _assert_exact(ours, sc)
    dz_true = abs(sc.X[2, 3])
    for method in HAND_EYE_METHODS:
        X = opencv_hand_eye(sc.base_T_flange, sc.cam_T_target, configuration, method)
        rot, trans = pose_errors(X, sc.X)
        wrong = not np.all(np.isfinite(X)) or rot > 1.0 or trans > 1.0
        assert wrong, (method, rot, trans)
        if method == "andreff":
            assert rot < 1e-9 and abs(X[2, 3]) < 1e-9 and dz_true > 0.001
        if method == "daniilidis":
            assert rot < 1e-9 and abs(X[2, 3] - sc.X[2, 3]) > 0.01
        if method == "park" and not flange_down:
            assert np.all(np.isnan(X[:3, :3]))
    X_li, _ = opencv_robot_world(sc.base_T_flange, sc.cam_T_target, configuration, "li")
    assert pose_errors(X_li, sc.X)[0] < 1e-9 and abs(X_li[2, 3] - sc.X[2, 3]) > 1e-3
    with pytest.raises(UnsolvableError, match=r"calibrateRobotWorldHandEye \(shah\) failed"):
        opencv_robot_world(sc.base_T_flange, sc.cam_T_target, configuration, "shah")
