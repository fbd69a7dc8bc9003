"""Corner bundle refinement with robot corrections (docs/solvers.md#corner-bundle).

Data come from the session simulator: reported robot poses at the image
stamps, and board corners with Gaussian noise from ``observe_corners``
(chessboard with 7 x 6 inner corners, 640 x 480 camera, 12 poses).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import pytest

from handeye_cli.convert import scenario_from_dict
from handeye_cli.core import se3
from handeye_cli.core.simulate import Scenario, observe_corners, reported_pose_at, simulate_session
from handeye_cli.core.solve import SOLVERS, VerticalConstraint, solve
from handeye_cli.core.solve.bundle import BundleResult, bundle_adjust
from handeye_cli.errors import InputError, UnsolvableError
from handeye_cli.model import Configuration, pose_to_dict
from tests.scenarios import BOARDS, CAMERAS, scenario_doc

NOISE = {"corner_noise_px": 0.3, "robot_noise_mm": 0.2, "robot_noise_deg": 0.02}
NOISE_FREE = {"corner_noise_px": 0.0, "robot_noise_mm": 0.0, "robot_noise_deg": 0.0}
SIGMAS = {"robot_sigma_mm": 0.2, "robot_sigma_deg": 0.02, "corner_sigma_px": 0.3}
CASES = {"eye_in_hand_6dof": ("eye_in_hand", "arm6"), "eye_to_hand_4dof": ("eye_to_hand", "parallel4")}
HEIGHT_SIGMA_M = 1e-3
#: chi-square quantile of 12 degrees of freedom at 99.73 %, the 3-sigma level of a 1-D Gaussian.
CHI2_12_3SIGMA = 30.21


@dataclass(frozen=True, eq=False)
class Recording:
    """One simulated session as the bundle sees it, with the truth beside it."""

    scenario: Scenario
    base_T_flange: np.ndarray  # (N, 4, 4) reported at the image stamps, m
    observations: list  # [frame][camera] -> observe_corners dict
    cam_T_target: np.ndarray  # (N, 4, 4) cam0 PnP poses, m
    constraint: VerticalConstraint | None  # 4-DOF: the height, drawn with HEIGHT_SIGMA_M noise

    def bundle(self, **kwargs) -> BundleResult:
        sc = self.scenario
        kwargs = {"constraint": self.constraint, **SIGMAS, **kwargs}
        if len(sc.cameras) > 1:
            kwargs.setdefault("cam0_T_cams", sc.cam0_T_cams)
        return bundle_adjust(
            self.base_T_flange,
            self.observations,
            sc.cameras,
            sc.board.object_points(),
            sc.configuration,
            **kwargs,
        )


def record(
    case: str,
    seed: int,
    *,
    errors: dict | None = None,
    cameras: list | None = None,
    robot: dict | None = None,
    height_noise: bool = True,
) -> Recording:
    """Simulate a session of ``case`` (see ``CASES``) with a seeded generator; ``errors`` default ``NOISE``."""
    configuration, robot_type = CASES[case]
    doc = scenario_doc(
        configuration,
        robot_type,
        robot={"n_poses": 12, **(robot or {})},
        cameras=cameras or CAMERAS[:1],
        board=BOARDS["chessboard"],
        errors=NOISE if errors is None else errors,
    )
    sc = scenario_from_dict(doc, "test")
    rng = np.random.default_rng(seed)
    session = simulate_session(sc, rng)
    P = np.stack([reported_pose_at(session, f.stamp_ns) for f in session.frames])
    obs = [[observe_corners(session, f, cam, rng) for cam in sc.cameras] for f in session.frames]
    constraint = None
    if robot_type == "parallel4":
        # eye-to-hand: h = (R_P Y.t)_z, board origin above the TCP along base z (section 4)
        h = float((session.frames[0].base_T_flange[:3, :3] @ sc.Y[:3, 3])[2])
        noise = HEIGHT_SIGMA_M * rng.normal() if height_noise else 0.0
        constraint = VerticalConstraint(target_height_m=h + noise, sigma_m=HEIGHT_SIGMA_M)
    return Recording(sc, P, obs, np.stack([o[0]["cam_T_target"] for o in obs]), constraint)


def left_error(T: np.ndarray, T_true: np.ndarray) -> np.ndarray:
    """``[rotvec(R R_true^T) (rad), t - t_true (m)]``, the bundle's left perturbation."""
    return np.concatenate([se3.rotvec_from_matrix(T[:3, :3] @ T_true[:3, :3].T), T[:3, 3] - T_true[:3, 3]])


def point_error_mm(X: np.ndarray, X_true: np.ndarray, cam_T_target: np.ndarray) -> float:
    """RMS displacement, mm, that an error of X causes at points of the camera's working volume.

    The points lie in front of the camera at its median board distance, spread
    over the board's size: rotation and translation errors of X in one number,
    as they reach the robot's work.
    """
    d = float(np.median(np.linalg.norm(cam_T_target[:, :3, 3], axis=1)))
    points_in_cam = np.array([[0, 0, d], [0.1, 0, d], [0, 0.1, d], [-0.1, -0.1, d]])
    moved = se3.apply_T(X, points_in_cam) - se3.apply_T(X_true, points_in_cam)
    return float(1e3 * np.sqrt(np.mean(np.sum(moved**2, axis=1))))


def linear_solutions(rec: Recording) -> dict[str, np.ndarray]:
    """X from every solver of ``SOLVERS`` that applies to the data, on the cam0 PnP poses."""
    out = {}
    for solver in SOLVERS:
        try:
            r = solve(
                rec.base_T_flange,
                rec.cam_T_target,
                rec.scenario.configuration,
                solver=solver,
                constraints=rec.constraint,
            )
        except UnsolvableError:
            continue  # 4-DOF: only kronecker applies (docs/four-dof.md)
        out[solver] = r.X
    return out


@pytest.mark.parametrize("case", [*CASES])
def test_noise_free_recovers_the_truth_from_a_perturbed_start(case):
    rec = record(case, 3, errors=NOISE_FREE, height_noise=False)
    sc = rec.scenario
    X0 = se3.exp_se3(np.r_[np.radians([1.5, -1.0, 0.8]), [0.012, -0.010, 0.011]]) @ sc.X
    Y0 = se3.exp_se3(np.r_[np.radians([-0.9, 1.3, 1.0]), [-0.011, 0.012, 0.009]]) @ sc.Y
    assert np.degrees(se3.rotation_distance(X0[:3, :3], sc.X[:3, :3])) > 1.9
    assert 1e3 * np.linalg.norm(X0[:3, 3] - sc.X[:3, 3]) > 19.0
    r = rec.bundle(X0=X0, Y0=Y0)
    assert np.max(np.abs(left_error(r.X, sc.X))) < 1e-8
    assert np.max(np.abs(left_error(r.Y, sc.Y))) < 1e-8
    assert r.cost_before > 1e4 and r.cost_after < 1e-12 and r.n_iterations >= 3
    assert r.reproj_rms_px < 1e-8 and np.max(np.abs(r.robot_correction_mm)) < 1e-8
    if case == "eye_to_hand_4dof":
        assert r.dof == 4 and "unobservable" in r.unobservable and "target_height_m" in r.unobservable
        assert np.all(r.robot_correction_deg[:, :2] == 0)  # 4-DOF: no roll or pitch corrections
        # the constraint's own sigma carries the height direction (section 9), not a pseudo-inverse's zero
        assert 0.5 * HEIGHT_SIGMA_M * 1e3 < r.sigma_X_mm[2] < 3 * HEIGHT_SIGMA_M * 1e3
    else:
        assert r.dof == 6 and r.unobservable is None


@pytest.mark.slow
@pytest.mark.parametrize("case", [*CASES])
def test_accuracy_and_honest_covariance_over_50_seeds(case):
    """50 seeds, 0.3 px corners, robot 0.2 mm / 0.02 deg, height known to 1 mm on 4-DOF.

    Accuracy is the point error of X (``point_error_mm``): rotation and
    translation separately favour different solvers. Measured:

    * eye-in-hand 6-DOF: bundle at least as good as the best of the 9 linear
      solvers of that seed in 96 % of seeds; mean NEES 13.2 (of 12); NEES
      within the 3-sigma chi-square bound in 100 % (each of the 12 axes
      within 3 sigma: 99.3 %); mean rotation error 0.24 deg against 0.37
      (the best linear, li), translation 1.22 mm against 3.79 (shah);
    * eye-to-hand 4-DOF (kronecker is the only linear solver that applies):
      100 %; mean NEES 11.8; 100 % (100 %); 0.11 deg against 0.51, 1.44 mm
      against 3.72.
    """
    point_better, nees, covered = [], [], []
    rot_err, trans_err, best_rot, best_trans = [], [], [], []
    for seed in range(50):
        rec = record(case, seed)
        sc = rec.scenario
        r = rec.bundle()
        linear = linear_solutions(rec).values()
        best_point = min(point_error_mm(X, sc.X, rec.cam_T_target) for X in linear)
        point_better.append(point_error_mm(r.X, sc.X, rec.cam_T_target) <= best_point)
        e = np.concatenate([left_error(r.X, sc.X), left_error(r.Y, sc.Y)])
        nees.append(float(e @ np.linalg.solve(r.covariance[:12, :12], e)))
        covered.append(nees[-1] <= CHI2_12_3SIGMA)
        rot_err.append(np.linalg.norm(e[:3]))
        trans_err.append(np.linalg.norm(e[3:6]))
        best_rot.append([se3.rotation_distance(X[:3, :3], sc.X[:3, :3]) for X in linear])
        best_trans.append([np.linalg.norm(X[:3, 3] - sc.X[:3, 3]) for X in linear])
    assert np.mean(point_better) >= 0.9
    assert np.mean(covered) >= 0.95
    assert 0.7 * 12 < np.mean(nees) < 1.4 * 12
    assert np.mean(rot_err) < np.min(np.mean(best_rot, axis=0))
    assert np.mean(trans_err) < np.min(np.mean(best_trans, axis=0))


def test_stereo_rig_observed_jointly_is_more_accurate_than_cam0_alone():
    """Eye-in-hand, cam1 a copy of cam0 8 cm to its right, both seeing every board; 12 seeds.

    Measured (robot noise 0.05 mm / 0.005 deg): mean point error of X
    0.27 / 0.45 mm (stereo / cam0 alone, ratio 0.59; stereo better in 11 of
    12 seeds); the reported sigma of X's translation shrinks by the factor
    0.84, the expected gain, which the 12 seeds' errors happen to beat. With
    the scenario's own rig (cam1 at half the resolution) and a 0.2 mm robot
    the sigma ratio is only 0.93: the robot's noise is shared by both cameras.
    """
    cam1 = copy.deepcopy(CAMERAS[0])
    cam1["camera_id"] = "cam1"
    cam1["cam0_T_cam"] = pose_to_dict(
        se3.make_T(se3.matrix_from_rotvec(np.radians([0.5, -3.0, 0.2])), [0.08, 0, 0])
    )
    quiet_robot = {"corner_noise_px": 0.3, "robot_noise_mm": 0.05, "robot_noise_deg": 0.005}
    sigmas = {"robot_sigma_mm": 0.05, "robot_sigma_deg": 0.005}
    stereo_err, mono_err, stereo_sd, mono_sd = [], [], [], []
    for seed in range(12):
        rec = record("eye_in_hand_6dof", seed, errors=quiet_robot, cameras=[CAMERAS[0], cam1])
        sc = rec.scenario
        both = rec.bundle(**sigmas)
        alone = bundle_adjust(
            rec.base_T_flange,
            [o[:1] for o in rec.observations],
            sc.cameras[:1],
            sc.board.object_points(),
            sc.configuration,
            corner_sigma_px=0.3,
            **sigmas,
        )
        stereo_err.append(point_error_mm(both.X, sc.X, rec.cam_T_target))
        mono_err.append(point_error_mm(alone.X, sc.X, rec.cam_T_target))
        stereo_sd.append(np.linalg.norm(both.sigma_X_mm))
        mono_sd.append(np.linalg.norm(alone.sigma_X_mm))
    assert np.mean(stereo_err) < 0.9 * np.mean(mono_err)
    assert np.mean(stereo_sd) < 0.9 * np.mean(mono_sd)


def test_rig_transform_is_estimated_jointly():
    """Noise-free stereo: a rig start off by 1 deg and 10 mm is pulled back onto the truth."""
    rec = record("eye_in_hand_6dof", 4, errors=NOISE_FREE, cameras=CAMERAS[:2])
    sc = rec.scenario
    rig_start = (
        np.eye(4),
        se3.exp_se3(np.r_[np.radians([0.6, -0.5, 0.6]), [0.006, -0.005, 0.006]]) @ sc.cam0_T_cams[1],
    )
    r = rec.bundle(cam0_T_cams=rig_start, estimate_rig=True)
    assert np.max(np.abs(left_error(r.cam0_T_cams[1], sc.cam0_T_cams[1]))) < 1e-8
    assert np.max(np.abs(left_error(r.X, sc.X))) < 1e-8
    assert r.covariance.shape == (18, 18) and r.parameter_names[12] == "cam0_T_cam1.rx"


def test_robot_correction_moves_by_the_posterior_gain():
    """Linear loss: one pose 3 mm off moves its correction by ``-(1 - sigma_post^2 / sigma_prior^2) 3 mm``.

    This is the linear-Gaussian posterior: the correction takes what the
    corners tell beyond the robot's 0.2 mm prior. Measured, eye-to-hand 4-DOF
    seed 0: -1.7915 mm (x), -2.3419 mm (y), -0.7962 mm (z) against the
    predicted -1.7920, -2.3420, -0.7969. Only a robust loss recovers the
    whole 3 mm (next test). ``loss="linear"``: the default frame loss would drop the pose.
    """
    rec = record("eye_to_hand_4dof", 0)
    clean = rec.bundle(loss="linear")
    for axis in range(3):
        P = rec.base_T_flange.copy()
        P[5, axis, 3] += 3e-3
        r = bundle_adjust(
            P,
            rec.observations,
            rec.scenario.cameras,
            rec.scenario.board.object_points(),
            rec.scenario.configuration,
            constraint=rec.constraint,
            loss="linear",
            **SIGMAS,
        )
        moved = r.robot_correction_mm[5, axis] - clean.robot_correction_mm[5, axis]
        gain = 1.0 - (r.robot_correction_sigma_mm[5, axis] / SIGMAS["robot_sigma_mm"]) ** 2
        assert moved == pytest.approx(-3.0 * gain, rel=0.01)


def test_robust_loss_recovers_a_3mm_pose_error():
    """Cauchy loss on every residual row: the 15-sigma pose error is taken as an outlier of the robot
    prior and corrected (the frame loss held off, ``loss="linear"``).

    Measured, eye-to-hand 4-DOF seeds 0 and 1: corrections of -3.04, -2.91,
    -2.23 mm and -2.72, -2.86, -2.31 mm for 3 mm along base x, y, z.
    """
    for seed in (0, 1):
        rec = record("eye_to_hand_4dof", seed)
        clean = rec.bundle(loss="linear")
        for axis in range(3):
            P = rec.base_T_flange.copy()
            P[5, axis, 3] += 3e-3
            r = bundle_adjust(
                P,
                rec.observations,
                rec.scenario.cameras,
                rec.scenario.board.object_points(),
                rec.scenario.configuration,
                constraint=rec.constraint,
                loss="linear",
                residual_loss="cauchy",
                **SIGMAS,
            )
            moved = r.robot_correction_mm[5] - clean.robot_correction_mm[5]
            assert abs(moved[axis] + 3.0) < 1.0
            assert np.all(np.abs(np.delete(moved, axis)) < 0.5)


def test_robust_loss_reduces_an_outlier_frames_influence():
    """Pose 5 reported 12 mm and 0.9 deg off; influence = point-error shift of X against the clean run.

    ``residual_loss`` on every row, the frame loss held off. Measured, eye-in-hand 6-DOF seed 0:
    3.39 mm (linear), 0.80 (soft_l1), 0.78 (huber), 0.14 (cauchy). The default frame loss:
    tests/core/test_bundle_frames.py.
    """
    rec = record("eye_in_hand_6dof", 0)
    P = rec.base_T_flange.copy()
    P[5] = se3.exp_se3(np.r_[np.radians([0.5, -0.7, 0.3]), [0.010, -0.005, 0.004]]) @ P[5]
    sc = rec.scenario
    influence = {}
    for loss in ("linear", "soft_l1", "huber", "cauchy"):
        losses = {"loss": "linear", "residual_loss": loss}
        clean = rec.bundle(**losses)
        hit = bundle_adjust(
            P, rec.observations, sc.cameras, sc.board.object_points(), sc.configuration, **losses, **SIGMAS
        )
        influence[loss] = point_error_mm(hit.X, clean.X, rec.cam_T_target)
    assert influence["linear"] > 2.0
    assert influence["soft_l1"] < 0.3 * influence["linear"]
    assert influence["huber"] < 0.3 * influence["linear"]
    assert influence["cauchy"] < 0.1 * influence["linear"]


def test_corner_sigma_is_estimated_from_the_pnp_residuals():
    rec = record("eye_in_hand_6dof", 2)
    r = rec.bundle(corner_sigma_px=None)
    assert r.corner_sigma_estimated
    assert r.corner_sigma_px == pytest.approx(0.3, rel=0.1)
    assert r.reproj_rms_px == pytest.approx(np.sqrt(2) * 0.3, rel=0.15)
    assert r.reproj_rms_px_per_frame.shape == (12,)


def test_malformed_inputs_are_refused_with_a_message():
    rec = record("eye_in_hand_6dof", 1, errors=NOISE_FREE)
    sc = rec.scenario
    args = (sc.cameras, sc.board.object_points(), sc.configuration)
    with pytest.raises(InputError, match="one entry per robot pose"):
        bundle_adjust(rec.base_T_flange, rec.observations[:-1], *args, **SIGMAS)
    bad = [list(o) for o in rec.observations]
    bad[3][0] = {**bad[3][0], "point_ids": bad[3][0]["point_ids"] + 100}
    with pytest.raises(InputError, match=r"observations\[3\]\[0\].*beyond the board"):
        bundle_adjust(rec.base_T_flange, bad, *args, **SIGMAS)
    with pytest.raises(InputError, match="loss"):
        bundle_adjust(rec.base_T_flange, rec.observations, *args, loss="tukey", **SIGMAS)
    with pytest.raises(InputError, match="residual_loss"):
        bundle_adjust(rec.base_T_flange, rec.observations, *args, residual_loss="tukey", **SIGMAS)
    with pytest.raises(InputError, match="robot_sigma_mm"):
        bundle_adjust(rec.base_T_flange, rec.observations, *args, **{**SIGMAS, "robot_sigma_mm": 0.0})
    rig = record("eye_in_hand_6dof", 1, errors=NOISE_FREE, cameras=CAMERAS[:2])
    with pytest.raises(InputError, match="cam0_T_cams"):
        bundle_adjust(
            rig.base_T_flange,
            rig.observations,
            rig.scenario.cameras,
            sc.board.object_points(),
            sc.configuration,
            **SIGMAS,
        )
    four = record("eye_to_hand_4dof", 1, errors=NOISE_FREE)
    with pytest.raises(InputError, match="target_height_m and its sigma_m"):
        bundle_adjust(
            four.base_T_flange,
            four.observations,
            four.scenario.cameras,
            sc.board.object_points(),
            Configuration.eye_to_hand,
            constraint=VerticalConstraint(target_height_m=0.04),
            **SIGMAS,
        )
