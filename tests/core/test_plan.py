"""Pose planning: spread, visible, solvable, and an honest predicted error (docs/solvers.md#planning).

Scenarios are the small test ones (640x480 and 320x240 rig); the noise of
the simulated checks is the planner's own expected noise, so the prediction
and the simulation describe the same calibration.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from handeye_cli.convert import scenario_from_dict
from handeye_cli.core import plan as planner
from handeye_cli.core import se3
from handeye_cli.core import simulate as sim
from handeye_cli.core.filter import nontrivial_check
from handeye_cli.core.render import visible_points
from handeye_cli.core.solve import VerticalConstraint, solve
from handeye_cli.core.solve.bundle import bundle_adjust
from handeye_cli.errors import InputError, UnsolvableError
from tests.scenarios import scenario_doc

ERRORS = {"corner_noise_px": 0.3, "robot_noise_mm": 0.2, "robot_noise_deg": 0.02}
NOISE = planner.PlanNoise(corner_sigma_px=0.3, robot_sigma_m=2e-4, robot_sigma_rad=np.deg2rad(0.02))
HEIGHTS = {
    "eye_to_hand": {"target_height_m": 0.04, "sigma_m": 5e-4},
    "eye_in_hand": {"target_z_in_base_m": -1.3, "sigma_m": 5e-4},
}
CASES = [(c, r) for c in ("eye_to_hand", "eye_in_hand") for r in ("parallel4", "arm6")]


def _scenario(configuration: str, robot_type: str) -> tuple[sim.Scenario, VerticalConstraint | None]:
    doc = scenario_doc(configuration, robot_type, errors=ERRORS)
    constraint = None
    if robot_type == "parallel4":
        doc["constraints"] = HEIGHTS[configuration]
        constraint = VerticalConstraint(**HEIGHTS[configuration])
    return scenario_from_dict(doc, "scenario.yaml"), constraint


def _plan(configuration: str, robot_type: str, n: int = 8, seed: int = 0, **kwargs) -> planner.Plan:
    sc, constraint = _scenario(configuration, robot_type)
    return planner.plan_poses(
        sc, n, np.random.default_rng(seed), NOISE, constraint=constraint, n_candidates=150, **kwargs
    )


def _observe(sc: sim.Scenario, base_T_flange: np.ndarray, rng: np.random.Generator):
    """Simulate the true flange poses: reported poses, cam0 PnP poses and every camera's corners."""
    robot = dataclasses.replace(sc.robot, poses=base_T_flange, n_poses=len(base_T_flange))
    session = sim.simulate_session(dataclasses.replace(sc, robot=robot), rng)
    P = np.stack([sim.reported_pose_at(session, f.stamp_ns) for f in session.frames])
    obs = [[sim.observe_corners(session, f, cam, rng) for cam in sc.cameras] for f in session.frames]
    return P, np.stack([row[0]["cam_T_target"] for row in obs]), obs


def _x_error(sc: sim.Scenario, X: np.ndarray) -> np.ndarray:
    """``[dr (deg), dt (mm)]`` of X against the truth, left perturbation as the covariance."""
    dr = se3.rotvec_from_matrix(X[:3, :3] @ sc.X[:3, :3].T)
    return np.concatenate([np.rad2deg(dr), 1e3 * (X[:3, 3] - sc.X[:3, 3])])


@pytest.mark.parametrize(("configuration", "robot_type"), CASES)
def test_every_planned_pose_shows_the_whole_board_to_every_camera(configuration, robot_type):
    plan = _plan(configuration, robot_type, margin_px=12.0, max_view_angle_deg=50.0)
    sc, _ = _scenario(configuration, robot_type)
    centre = np.array([*np.mean(np.reshape(sc.board.plate_extent_m(), (2, 2)), axis=0), 0.0])
    assert len(plan.base_T_flange) == 8
    for P, C in zip(plan.base_T_flange, plan.cam_T_target, strict=True):
        inv = se3.invert_T  # the chain written out, not core/chain.py: P Y = X C, or P X C = Y
        expected = inv(sc.X) @ P @ sc.Y if configuration == "eye_to_hand" else inv(sc.X) @ inv(P) @ sc.Y
        np.testing.assert_allclose(C, expected, atol=1e-12)
        for cam, cam0_T_cam in zip(sc.cameras, sc.cam0_T_cams, strict=True):
            cam_T_target = se3.invert_T(cam0_T_cam) @ C
            assert visible_points(cam, cam_T_target, sc.board, margin_px=12.0).all()
            to_cam = -se3.apply_T(cam_T_target, centre[None])[0]
            cos = -cam_T_target[:3, 2] @ to_cam / np.linalg.norm(to_cam)
            assert np.degrees(np.arccos(cos)) <= 50.0 + 1e-9
    assert np.all(plan.view_angle_deg <= 50.0) and np.all(plan.border_px >= 12.0 - 0.5)


@pytest.mark.parametrize(("configuration", "robot_type"), CASES)
def test_the_plan_satisfies_the_nontrivial_solution_check(configuration, robot_type):
    plan = _plan(configuration, robot_type)
    sc, _ = _scenario(configuration, robot_type)
    dof = 4 if robot_type == "parallel4" else 6
    check = nontrivial_check(plan.base_T_flange, plan.cam_T_target, sc.configuration, dof=dof)
    assert check.ok and plan.check.ok, check.failures
    assert check.smallest_relative > 0.05
    if dof == 4:
        # section 4: rotations about base z only, a change of height, not all about one vertical line
        assert check.axis_spread_deg < 1e-6 and check.height_change_rms_mm > 10.0
        assert check.common_line_rms_mm > 10.0


def test_poses_stay_in_the_workspace_and_spread_over_it():
    plan = _plan("eye_to_hand", "parallel4", n=10)
    sc, _ = _scenario("eye_to_hand", "parallel4")
    rb = sc.robot
    t = plan.base_T_flange[:, :3, 3]
    yaw = np.rad2deg(np.arctan2(plan.base_T_flange[:, 1, 0], plan.base_T_flange[:, 0, 0]))
    assert np.all(np.hypot(*(t[:, :2] - rb.cylinder_center_m[:2]).T) <= rb.cylinder_radius_m + 1e-12)
    assert np.all(np.abs(t[:, 2] - rb.cylinder_center_m[2]) <= rb.cylinder_height_m / 2 + 1e-12)
    assert np.all((yaw >= -50 - 1e-9) & (yaw <= 50 + 1e-9))
    # flange z down, rotations about base z only
    np.testing.assert_allclose(plan.base_T_flange[:, :3, 2], np.tile([0.0, 0.0, -1.0], (10, 1)), atol=1e-12)
    # one pose per ideal pose, each within half the spacing, and the ideal poses spread to the boundary
    ideal = plan.ideal_base_T_flange[:, :3, 3]
    assert len(np.unique(ideal.round(9), axis=0)) == 10
    radius = np.hypot(*(ideal[:, :2] - rb.cylinder_center_m[:2]).T)
    assert np.ptp(ideal[:, 2]) == pytest.approx(rb.cylinder_height_m) and radius.max() == pytest.approx(0.1)
    # the first k poses predict an error that only falls as poses are added
    after = plan.x_trans_sigma_mm_after[np.isfinite(plan.x_trans_sigma_mm_after)]
    assert len(after) >= 7 and np.all(np.diff(after) <= 1e-12)
    assert after[-1] == pytest.approx(1e3 * np.sqrt(np.trace(plan.covariance[3:6, 3:6])), rel=1e-9)


def test_farthest_points_starts_at_an_extreme_and_fills_the_gaps():
    line = np.linspace(0.0, 10.0, 11)[:, None]
    assert planner.farthest_points(line, 3).tolist() == [0, 10, 5]


def test_the_prediction_is_the_refinements_own_covariance_on_noise_free_corners():
    plan = _plan("eye_to_hand", "parallel4")
    sc, constraint = _scenario("eye_to_hand", "parallel4")
    noise_free = dataclasses.replace(sc, errors=dataclasses.replace(sc.errors, corner_noise_px=0.0))
    P, C, obs = _observe(noise_free, plan.base_T_flange, np.random.default_rng(0))
    r = bundle_adjust(
        P,
        obs,
        sc.cameras,
        sc.board.object_points(),
        sc.configuration,
        robot_sigma_mm=0.2,
        robot_sigma_deg=0.02,
        corner_sigma_px=0.3,
        cam0_T_cams=sc.cam0_T_cams,
        X0=sc.X,
        Y0=sc.Y,
        dof=4,
        constraint=constraint,
    )
    np.testing.assert_allclose(r.sigma_X_mm, plan.sigma_X_mm, rtol=0.02)
    np.testing.assert_allclose(r.sigma_X_deg, plan.sigma_X_deg, rtol=0.02)
    np.testing.assert_allclose(r.sigma_Y_mm, plan.sigma_Y_mm, rtol=0.02)


def _refined_x(sc: sim.Scenario, P, C, obs, constraint: VerticalConstraint) -> np.ndarray:
    """X as `handeye solve` gives it from corners: Kronecker + vertical correction, then the refinement."""
    start = solve(P, C, sc.configuration, constraints=constraint)
    refined = bundle_adjust(
        P,
        obs,
        sc.cameras,
        sc.board.object_points(),
        sc.configuration,
        robot_sigma_mm=0.2,
        robot_sigma_deg=0.02,
        corner_sigma_px=0.3,
        cam0_T_cams=sc.cam0_T_cams,
        X0=start.X,
        Y0=start.Y,
        dof=4,
        constraint=constraint,
    )
    return refined.X


def test_the_predicted_sigma_is_honest_over_simulated_seeds():
    """Simulate the planned poses with noise, solve and refine: error / predicted sigma has RMS near 1."""
    sc, constraint = _scenario("eye_to_hand", "parallel4")
    plan = planner.plan_poses(
        sc, 10, np.random.default_rng(3), NOISE, constraint=constraint, n_candidates=150
    )
    sigma = np.concatenate([plan.sigma_X_deg, plan.sigma_X_mm])
    cov_x = plan.covariance[:6, :6]
    z, nees = [], []
    for seed in range(12):
        rng = np.random.default_rng([seed, 7])
        P, C, obs = _observe(sc, plan.base_T_flange, rng)
        # the height is known to its sigma only: draw the user's number with that error
        given = VerticalConstraint(
            target_height_m=constraint.target_height_m + rng.normal(0.0, constraint.sigma_m),
            sigma_m=constraint.sigma_m,
        )
        e = _x_error(sc, _refined_x(sc, P, C, obs, given))
        z.append(e / sigma)
        e_si = np.concatenate([np.deg2rad(e[:3]), e[3:] / 1e3])
        nees.append(e_si @ np.linalg.solve(cov_x, e_si))
    rms = np.sqrt(np.mean(np.square(z), axis=0))
    # measured: per-axis RMS of error / sigma 0.78 to 1.35, overall 1.06; mean NEES 6.7 for 6 parameters
    assert np.all((rms > 0.5) & (rms < 2.0)), rms
    assert 0.5 < np.sqrt(np.mean(np.square(z))) < 1.5
    assert 0.5 * 6 < np.mean(nees) < 2.0 * 6


def test_planned_poses_beat_as_many_random_poses_over_seeds():
    """5 seeds (the 10-seed version is marked slow)."""
    _planned_against_random(range(5))


@pytest.mark.slow
def test_planned_poses_beat_as_many_random_poses_over_10_seeds():
    _planned_against_random(range(10))


def _planned_against_random(seeds: range) -> None:
    """Median X error over seeds with 8 poses, planned against the simulator's random stops."""
    sc, constraint = _scenario("eye_to_hand", "parallel4")
    errors: dict[str, list] = {"planned": [], "random": []}
    predicted: dict[str, list] = {"planned": [], "random": []}
    eight = dataclasses.replace(sc, robot=dataclasses.replace(sc.robot, n_poses=8))
    for seed in seeds:
        poses = {
            "planned": planner.plan_poses(
                sc, 8, np.random.default_rng(seed), NOISE, constraint=constraint, n_candidates=150
            ).base_T_flange,
            "random": sim.robot_stops(eight, np.random.default_rng(seed)),
        }
        for motion, true_poses in poses.items():
            P, C, obs = _observe(sc, true_poses, np.random.default_rng([seed, 5]))
            errors[motion].append(np.linalg.norm(_x_error(sc, _refined_x(sc, P, C, obs, constraint))[3:]))
            cov = planner.predicted_covariance(sc, true_poses, NOISE, dof=4, constraint=constraint)
            predicted[motion].append(1e3 * np.sqrt(np.trace(cov[3:6, 3:6])))
    median = {m: float(np.median(v)) for m, v in errors.items()}
    # measured: median X translation error 0.64 mm planned against 1.35 mm random (10 seeds), 0.58 mm
    # against 1.47 mm (seeds 0-4)
    assert median["planned"] < 0.7 * median["random"], median
    assert all(p < r for p, r in zip(predicted["planned"], predicted["random"], strict=True))


def test_the_same_seed_gives_the_same_plan_and_another_seed_another():
    a, b = _plan("eye_in_hand", "arm6", seed=4), _plan("eye_in_hand", "arm6", seed=4)
    np.testing.assert_array_equal(a.base_T_flange, b.base_T_flange)
    np.testing.assert_array_equal(a.covariance, b.covariance)
    c = _plan("eye_in_hand", "arm6", seed=5)
    assert not np.allclose(a.base_T_flange, c.base_T_flange)


def test_bad_requests_name_what_to_change():
    sc, constraint = _scenario("eye_to_hand", "parallel4")
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match="--poses: at least 3"):
        planner.plan_poses(sc, 2, rng, NOISE, constraint=constraint)
    with pytest.raises(InputError, match="--candidates"):
        planner.plan_poses(sc, 10, rng, NOISE, constraint=constraint, n_candidates=5)
    with pytest.raises(InputError, match="constraints.target_height_m"):
        planner.plan_poses(sc, 6, rng, NOISE, constraint=None, n_candidates=50)
    with pytest.raises(InputError, match="--max-view-angle-deg"):
        planner.plan_poses(sc, 6, rng, NOISE, constraint=constraint, max_view_angle_deg=120.0)
    with pytest.raises(InputError, match="robot_sigma_m"):
        planner.PlanNoise(corner_sigma_px=0.3, robot_sigma_m=0.0, robot_sigma_rad=1e-4)
    with pytest.raises(UnsolvableError, match="show the whole board"):
        planner.plan_poses(sc, 6, rng, NOISE, constraint=constraint, margin_px=1000.0)


def test_a_flat_workspace_cannot_be_planned_on_a_4dof_robot():
    """Without a change of height the rotation of X is not determined (section 4): exit 1, with why."""
    sc, constraint = _scenario("eye_to_hand", "parallel4")
    flat = dataclasses.replace(sc, robot=dataclasses.replace(sc.robot, cylinder_height_m=0.0))
    with pytest.raises(UnsolvableError, match="do not determine|no change of height"):
        planner.plan_poses(flat, 6, np.random.default_rng(0), NOISE, constraint=constraint, n_candidates=60)


def test_the_plan_csv_angles_read_back_through_the_kuka_preset():
    # the plan writes KUKA A, B, C (stages/plan.py) and the folder reader reads them (controllers.py):
    # both through se3's Euler converters, so a planned rotation comes back exactly
    from handeye_cli.io.readers.controllers import poses_from_controller
    from handeye_cli.stages.plan import abc_deg

    R = se3.random_rotation(np.random.default_rng(11), 50)
    R[0] = se3.Rz(0.3) @ se3.Ry(np.pi / 2) @ se3.Rx(-0.2)  # gimbal lock: B = 90 deg
    t_mm = np.random.default_rng(12).uniform(-800.0, 800.0, (50, 3))
    rows = np.array([[*t, *abc_deg(r)] for t, r in zip(t_mm, R, strict=True)])
    T = poses_from_controller(rows, "kuka")
    np.testing.assert_allclose(T[:, :3, :3], R, atol=1e-12)
    np.testing.assert_allclose(T[:, :3, 3], t_mm / 1e3, atol=1e-15)
