"""Frame filtering maths: invariants, RANSAC, solvability, best subset, conventions (docs/invariants-and-conventions.md)."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.filter import (
    best_subset,
    diagnose_conventions,
    nontrivial_check,
    pair_consistency,
    ransac_frames,
    subset_conditioning,
)
from handeye_cli.core.solve import solve
from handeye_cli.errors import InputError, UnsolvableError
from handeye_cli.model import Configuration
from tests.core.synth import Scene, make_scene, pose_errors, random_unit, robot_poses_4dof, robot_poses_6dof

E2H, EIH = Configuration.eye_to_hand, Configuration.eye_in_hand
#: Realistic noise: camera 0.05 deg / 0.2 mm, robot 0.01 deg / 0.05 mm (1-sigma per axis).
NOISE = {
    "cam_rot_noise_deg": 0.05,
    "cam_trans_noise_mm": 0.2,
    "robot_rot_noise_deg": 0.01,
    "robot_trans_noise_mm": 0.05,
}


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(11)


def _camera_poses(sc: Scene, P: np.ndarray, rng: np.random.Generator, rot_deg: float, trans_mm: float):
    """``cam_T_target`` for robot poses ``P`` with the scene's X and Y, plus camera noise."""
    if sc.configuration is E2H:
        C = se3.invert_T(sc.X) @ P @ sc.Y
    else:
        C = se3.invert_T(sc.X) @ se3.invert_T(P) @ sc.Y
    noise = np.concatenate(
        [rng.normal(size=(len(P), 3)) * np.radians(rot_deg), rng.normal(size=(len(P), 3)) * trans_mm / 1e3],
        -1,
    )
    return C @ se3.exp_se3(noise)


def _seen_scene(rng: np.random.Generator, configuration: Configuration, **kwargs) -> Scene:
    """A scene whose camera sees the board in every frame, as a real one does.

    The target lies in front of the camera (``cam_T_target`` t_z > 0) and the
    camera on the side the board's z points away from (OpenCV's boards), which
    the random X and Y of :func:`make_scene` do not guarantee.
    """
    for _ in range(500):
        sc = make_scene(rng, configuration, **kwargs)
        C = sc.cam_T_target
        if np.all(C[:, 2, 3] > 0) and np.all(se3.invert_T(C)[:, 2, 3] < 0):
            return sc
    raise AssertionError("no scene with the board in view")


def _in_mm(T: np.ndarray) -> np.ndarray:
    return se3.make_T(T[:, :3, :3], 1e3 * T[:, :3, 3])


# --- pair_consistency ---------------------------------------------------------------------------


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("dof", [6, 4])
def test_invariants_pass_on_clean_noisy_data(rng, configuration, dof):
    sc = make_scene(rng, configuration, n=15, dof=dof, **NOISE)
    pc = pair_consistency(sc.base_T_flange, sc.cam_T_target, configuration, pairs="all")
    assert pc.index_pairs.shape == (105, 2)
    assert pc.passed.all() and not any(pc.reasons)
    # measured: angle differences up to 0.19 deg, pitch differences up to 32 mm on 4-DOF pairs
    # with small angles (their tolerance grows as 1 / (2 sin(theta / 2)))
    assert np.abs(pc.angle_diff_deg).max() < 0.25
    assert np.nanmax(np.abs(pc.pitch_diff_mm) / pc.pitch_tol_mm) < 1.0


@pytest.mark.parametrize("configuration", [*Configuration])
def test_invariants_are_exact_and_blind_to_conventions(rng, configuration):
    """Section 5: exact on noise-free data, and identical after inverting all robot or camera poses."""
    sc = make_scene(rng, configuration, n=8)
    P, C = sc.base_T_flange, sc.cam_T_target
    pc = pair_consistency(P, C, configuration, pairs="all")
    assert np.abs(pc.angle_diff_deg).max() < 1e-9
    assert np.nanmax(np.abs(pc.pitch_diff_mm)) < 1e-9
    for P_r, C_r in ((se3.invert_T(P), C), (P, se3.invert_T(C))):
        other = pair_consistency(P_r, C_r, configuration, pairs="all")
        np.testing.assert_allclose(other.angle_robot_deg, pc.angle_robot_deg, atol=1e-9)
        np.testing.assert_allclose(other.angle_camera_deg, pc.angle_camera_deg, atol=1e-9)
        np.testing.assert_allclose(other.pitch_robot_mm, pc.pitch_robot_mm, atol=1e-9)
        np.testing.assert_allclose(other.pitch_camera_mm, pc.pitch_camera_mm, atol=1e-9)


@pytest.mark.parametrize("configuration", [*Configuration])
def test_a_corrupted_pair_is_flagged(rng, configuration):
    sc = make_scene(rng, configuration, n=10, **NOISE)
    P, C = sc.base_T_flange.copy(), sc.cam_T_target.copy()
    # bad detection in frame 4: 2 deg about the axis of the camera motion 3 -> 4
    B34 = C[4] @ se3.invert_T(C[3])
    w = se3.rotvec_from_matrix(B34[:3, :3])
    C[4] = se3.make_T(se3.matrix_from_rotvec(np.radians(2.0) * w / np.linalg.norm(w)), np.zeros(3)) @ C[4]
    pc = pair_consistency(P, C, configuration)
    failed = {tuple(int(v) for v in ij) for ij in pc.index_pairs[~pc.passed]}
    assert (3, 4) in failed and failed <= {(3, 4), (4, 5)}
    k = int(np.nonzero((pc.index_pairs == (3, 4)).all(axis=1))[0][0])
    assert abs(abs(pc.angle_diff_deg[k]) - 2.0) < 0.2
    assert pc.reasons[k].startswith(
        f"inconsistent_motion: rotation angle differs by {abs(pc.angle_diff_deg[k]):.2f} deg"
    )
    assert "from the robot's" in pc.reasons[k]


def test_a_slide_along_the_screw_axis_is_flagged(rng):
    """The pitch check: the flange at frame 6 reported 30 mm off along the axis of motion 6 -> 7."""
    sc = make_scene(rng, E2H, n=10, **NOISE)
    P, C = sc.base_T_flange.copy(), sc.cam_T_target
    A67 = P[7] @ se3.invert_T(P[6])  # eye-to-hand: motion in base, t_A = t_7 - R_A t_6
    w = se3.rotvec_from_matrix(A67[:3, :3])
    P[6, :3, 3] += 0.030 * w / np.linalg.norm(w)  # changes the pitch of 6 -> 7 by -30 mm
    pc = pair_consistency(P, C, E2H)
    k = 6
    assert tuple(pc.index_pairs[k]) == (6, 7)
    assert not pc.passed[k] and pc.angle_ok[k] and not pc.pitch_ok[k]
    assert abs(pc.pitch_diff_mm[k] - 30.0) < 1.0
    assert "translation along the screw axis differs by 3" in pc.reasons[k]


def test_pair_consistency_refuses_bad_input(rng):
    sc = make_scene(rng, E2H, n=5)
    with pytest.raises(InputError, match="cam_T_target has 4"):
        pair_consistency(sc.base_T_flange, sc.cam_T_target[:4], E2H)
    with pytest.raises(InputError, match="pairs"):
        pair_consistency(sc.base_T_flange, sc.cam_T_target, E2H, pairs="every")


# --- ransac_frames ------------------------------------------------------------------------------


def _inject_outliers(sc: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Frames 3 and 11 paired wrongly, 7 a bad detection, 15 taken while moving."""
    P, C = sc.base_T_flange.copy(), sc.cam_T_target.copy()
    C[[3, 11]] = C[[11, 3]]
    bad = np.concatenate([np.radians(4.0) * np.array([0.6, 0.0, 0.8]), [0.008, 0.0, 0.0]])
    C[7] = C[7] @ se3.exp_se3(bad)
    P[15] = P[15] @ se3.exp_se3(np.array([0.0, 0.0, 0.0, 0.003, -0.003, 0.002]))
    return P, C


@pytest.mark.parametrize(
    ("configuration", "before_min", "after_max"),
    # measured: before 7.9 deg / 284 mm (eye-to-hand) and 1.0 deg / 70 mm (eye-in-hand);
    # after 0.010 deg / 0.32 mm and 0.045 deg / 0.49 mm
    [(E2H, (5.0, 200.0), (0.03, 1.0)), (EIH, (0.5, 50.0), (0.1, 1.0))],
)
def test_ransac_removes_each_kind_of_outlier(configuration, before_min, after_max):
    sc = make_scene(np.random.default_rng(5), configuration, n=20, **NOISE)
    P, C = _inject_outliers(sc)
    ff = ransac_frames(P, C, configuration, rng=np.random.default_rng(0))
    assert set(np.nonzero(~ff.inliers)[0].tolist()) == {3, 7, 11, 15}
    assert ff.dof == 6 and ff.iterations < 100
    for i in (3, 11):
        assert ff.reasons[i].startswith("inconsistent_motion: rotation angle differs by a median")
        assert ff.consistency[i] < 0.1
    assert ff.reasons[7].startswith("inconsistent_motion:")
    # 5 mm of flange motion keeps every angle and most pitches: only the loop shows it
    assert ff.reasons[15].startswith("loop_residual:")
    assert 4.0 < ff.loop_trans_mm[15] < 6.0
    assert all(r == "" for r, keep in zip(ff.reasons, ff.inliers, strict=True) if keep)
    assert ff.score[ff.inliers].max() <= 1.0 and ff.score[~ff.inliers].min() > 1.0

    before = pose_errors(solve(P, C, configuration).X, sc.X)
    after = pose_errors(solve(P[ff.inliers], C[ff.inliers], configuration).X, sc.X)
    assert before[0] > before_min[0] and before[1] > before_min[1]
    assert after[0] < after_max[0] and after[1] < after_max[1]


@pytest.mark.parametrize("configuration", [*Configuration])
def test_ransac_on_4dof_catches_what_the_invariants_cannot_see(configuration):
    """A 4-DOF view shifted sideways keeps every angle and pitch; its loop residual shows it."""
    sc = make_scene(np.random.default_rng(6), configuration, n=20, dof=4, flange_down=True, **NOISE)
    P, C = sc.base_T_flange, sc.cam_T_target.copy()
    C[[2, 9]] = C[[9, 2]]
    if configuration is E2H:  # the board seen 4 mm / 3 mm off horizontally in the base frame
        C[13] = se3.invert_T(sc.X) @ se3.make_T(np.eye(3), [0.004, -0.003, 0.0]) @ sc.X @ C[13]
    else:  # the board seen 4 mm off along its own x axis
        C[13] = C[13] @ se3.make_T(np.eye(3), [0.004, 0.0, 0.0])
    ff = ransac_frames(P, C, configuration, rng=np.random.default_rng(0))
    assert ff.dof == 4
    assert set(np.nonzero(~ff.inliers)[0].tolist()) == {2, 9, 13}
    assert ff.reasons[2].startswith("inconsistent_motion: rotation angle differs")
    assert ff.reasons[13].startswith("loop_residual:")
    assert ff.consistency[13] > 0.9


def test_ransac_keeps_clean_data_and_is_seeded(rng):
    sc = make_scene(rng, EIH, n=15, **NOISE)
    runs = [
        ransac_frames(sc.base_T_flange, sc.cam_T_target, EIH, rng=np.random.default_rng(3)) for _ in range(2)
    ]
    assert runs[0].inliers.all() and not any(runs[0].reasons)
    assert runs[0].iterations == runs[1].iterations
    np.testing.assert_array_equal(runs[0].score, runs[1].score)


def test_ransac_refuses_when_too_few_frames_agree(rng):
    sc = make_scene(rng, E2H, n=10, **NOISE)
    with pytest.raises(UnsolvableError, match="--min-inliers 11"):
        ransac_frames(sc.base_T_flange, sc.cam_T_target, E2H, rng=rng, min_inliers=11)
    P, C = sc.base_T_flange, sc.cam_T_target
    with pytest.raises(UnsolvableError, match="--angle-tol-deg"):
        ransac_frames(P, C, E2H, rng=rng, angle_tol_deg=1e-4, pitch_tol_mm=1e-4)


# --- nontrivial_check ---------------------------------------------------------------------------


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("dof", [6, 4])
def test_a_good_pose_set_passes(rng, configuration, dof):
    sc = make_scene(rng, configuration, n=12, dof=dof, **NOISE)
    nt = nontrivial_check(sc.base_T_flange, sc.cam_T_target, configuration)
    assert nt.ok and nt.failures == ()
    assert nt.dof == nt.dof_detected == dof
    assert nt.robot_type.startswith(f"{dof}-DOF")
    assert len(nt.singular_values) == (12 if dof == 6 else 11)
    # measured: smallest relative 0.22 to 0.40 (6-DOF), 0.07 to 0.09 (4-DOF)
    assert nt.smallest_relative > 0.05 and nt.condition_number < 20
    if dof == 4:
        assert nt.removed_direction is not None and abs(abs(nt.removed_direction[2]) - 1) < 1e-9
        assert nt.height_change_rms_mm > 10 and nt.common_line_rms_mm > 100


@pytest.mark.parametrize("configuration", [*Configuration])
def test_parallel_axes_with_6dof_claimed(rng, configuration):
    sc = make_scene(rng, configuration, n=12, dof=4, **NOISE)
    nt = nontrivial_check(sc.base_T_flange, sc.cam_T_target, configuration, dof=6)
    assert not nt.ok and nt.dof == 6 and nt.dof_detected == 4
    assert any("rotate about parallel axes" in f and "--dof 4" in f for f in nt.failures)
    assert nt.smallest_relative < 1e-12
    assert "t_X along [0.00, 0.00, " in nt.weakest_direction


@pytest.mark.parametrize("dof", [6, 4])
def test_singular_values_do_not_depend_on_the_length_unit(rng, dof):
    """Section 3: every threshold works on the scaled system, so metres and millimetres agree."""
    sc = make_scene(rng, EIH, n=10, dof=dof, **NOISE)
    P, C = sc.base_T_flange, sc.cam_T_target
    in_m, in_mm = nontrivial_check(P, C, EIH), nontrivial_check(_in_mm(P), _in_mm(C), EIH)
    np.testing.assert_allclose(in_mm.relative_singular_values, in_m.relative_singular_values, atol=1e-12)
    frames = np.arange(0, 10, 2)
    a, b = subset_conditioning(P, C, EIH, frames), subset_conditioning(_in_mm(P), _in_mm(C), EIH, frames)
    assert abs(a - b) < 1e-12


def test_parallel_axes_about_a_tilted_axis(rng):
    sc = make_scene(rng, E2H, n=12)
    a = np.array([1.0, 0.3, 0.2]) / np.linalg.norm([1.0, 0.3, 0.2])
    phi = rng.uniform(-1.0, 1.0, 12)
    t = rng.uniform(-0.3, 0.3, (12, 3)) + [0.5, 0.0, 0.4]
    P = se3.make_T(se3.matrix_from_rotvec(a * phi[:, None]) @ se3.Rx(0.3), t)
    nt = nontrivial_check(P, _camera_poses(sc, P, rng, 0.05, 0.2), E2H)
    assert nt.dof == 6 and "one axis only" in nt.robot_type
    assert any("parallel axes" in f for f in nt.failures)
    assert nt.smallest_relative < 1e-12


@pytest.mark.parametrize("configuration", [*Configuration])
def test_4dof_without_a_change_of_height(rng, configuration):
    sc = make_scene(rng, configuration, n=12, dof=4)
    P = robot_poses_4dof(rng, 12, height_range_m=0.0, flange_down=True)
    nt = nontrivial_check(P, _camera_poses(sc, P, rng, 0.05, 0.2), configuration)
    assert nt.dof == 4 and nt.height_change_rms_mm < 1e-9
    assert any(f.startswith("no change of height") and "second height" in f for f in nt.failures)
    # rank 10 of 11 on perfect data; camera noise lifts the null value to about 3e-3 (measured)
    assert nt.smallest_relative < 1e-2
    assert any("smallest relative singular value" in f for f in nt.failures)


@pytest.mark.parametrize("configuration", [*Configuration])
def test_4dof_motions_about_one_vertical_line(rng, configuration):
    sc = make_scene(rng, configuration, n=12, dof=4)
    c = np.array([0.4, 0.1, 0.0])
    phi, z = rng.uniform(-0.8, 0.8, 12), rng.uniform(-0.05, 0.05, 12)
    screws = se3.make_T(se3.Rz(phi), c - se3.Rz(phi) @ c + z[:, None] * [0.0, 0.0, 1.0])
    P = screws @ se3.make_T(se3.Rz(0.3) @ se3.Rx(np.pi), [0.6, -0.1, 0.2])
    nt = nontrivial_check(P, _camera_poses(sc, P, rng, 0.05, 0.2), configuration)
    assert nt.height_change_rms_mm > 10 and nt.common_line_rms_mm < 1e-9
    assert any(f.startswith("all motions turn about one vertical line") for f in nt.failures)
    assert nt.smallest_relative < 1e-2  # measured 1.7e-3 and 3.0e-3 (rank 9 of 11 on perfect data)


def test_rotations_too_small(rng):
    sc = make_scene(rng, EIH, n=12)
    P = robot_poses_6dof(rng, 12, max_angle_deg=2.0)
    nt = nontrivial_check(P, _camera_poses(sc, P, rng, 0.05, 0.2), EIH)
    assert nt.n_clear_motions == 0 and nt.motion_angles_deg.max() < 4.0
    assert any(f.startswith("no motion rotates by 10 deg or more") for f in nt.failures)


@pytest.mark.parametrize("dof", [6, 4])
def test_rotations_near_a_half_turn(rng, dof):
    sc = make_scene(rng, E2H, n=12, dof=dof)
    if dof == 6:  # I, Rx(pi), Ry(pi), Rz(pi) differ from each other by half turns
        half = [np.eye(3), se3.Rx(np.pi), se3.Ry(np.pi), se3.Rz(np.pi)]
        wobble = se3.matrix_from_rotvec(rng.normal(size=(12, 3)) * np.radians(1.0))
        P = se3.make_T(np.stack([half[i % 4] for i in range(12)]) @ wobble, rng.uniform(-0.3, 0.3, (12, 3)))
    else:  # yaw 0 or 180 deg: every relative rotation is 0 or a half turn
        P = robot_poses_4dof(rng, 12)
        P[:, :3, :3] = se3.Rz(np.pi * (np.arange(12) % 2))
    nt = nontrivial_check(P, _camera_poses(sc, P, rng, 0.05, 0.2), E2H)
    assert nt.dof == dof and nt.n_clear_motions == 0
    assert any("of a half turn" in f for f in nt.failures)


# --- best_subset --------------------------------------------------------------------------------


@pytest.mark.parametrize("configuration", [*Configuration])
def test_best_subset_beats_first_and_random(configuration):
    """24 frames barely move (1-6 deg, 3 cm), then 16 move well; pick 8."""
    rng = np.random.default_rng(7)
    sc = make_scene(rng, configuration, n=3)
    angles = np.radians(np.r_[rng.uniform(1, 6, 24), rng.uniform(20, 50, 16)])
    R = se3.random_rotation(rng) @ se3.matrix_from_rotvec(random_unit(rng, 40) * angles[:, None])
    t = np.r_[rng.uniform(-0.03, 0.03, (24, 3)), rng.uniform(-0.3, 0.3, (16, 3))] + [0.5, 0.0, 0.4]
    P = se3.make_T(R, t)
    C = _camera_poses(sc, P, rng, 0.1, 0.3)
    n = 8
    bs = best_subset(P, C, configuration, n)
    assert bs.dof == 6 and len(set(bs.indices.tolist())) == n and bs.mask.sum() == n

    def rate(frames):
        err = pose_errors(solve(P[frames], C[frames], configuration).X, sc.X)
        return subset_conditioning(P, C, configuration, frames), err

    best, first = rate(bs.indices), rate(np.arange(n))
    randoms = [rate(rng.choice(40, n, replace=False)) for _ in range(20)]
    assert best[0] == pytest.approx(bs.smallest_relative_sv, rel=1e-9)
    assert first[0] == pytest.approx(bs.first_n_smallest_relative_sv, rel=1e-9)
    # measured: best 0.41 / 0.62, first 0.027 / 0.046, best random 0.26 / 0.33
    assert best[0] > 5 * first[0] and best[0] > max(r[0] for r in randoms)
    # measured: best 0.044 deg, 0.31 mm / 0.083 deg, 0.88 mm; first 2.0 deg, 19 mm / 1.3 deg,
    # 12 mm; random median 0.16 deg, 2.1 mm / 0.12 deg, 1.4 mm
    assert best[1][0] < first[1][0] / 10 and best[1][1] < first[1][1] / 10
    assert best[1][0] < np.median([r[1][0] for r in randoms])
    assert best[1][1] < np.median([r[1][1] for r in randoms])


@pytest.mark.parametrize("configuration", [*Configuration])
def test_best_subset_on_4dof(rng, configuration):
    sc = make_scene(rng, configuration, n=40, dof=4, cam_rot_noise_deg=0.1, cam_trans_noise_mm=0.3)
    P, C = sc.base_T_flange, sc.cam_T_target
    bs = best_subset(P, C, configuration, 8)
    assert bs.dof == 4
    randoms = [subset_conditioning(P, C, configuration, rng.choice(40, 8, replace=False)) for _ in range(20)]
    assert bs.smallest_relative_sv > bs.first_n_smallest_relative_sv
    assert bs.smallest_relative_sv > max(randoms)
    assert nontrivial_check(P[bs.indices], C[bs.indices], configuration).ok


def test_best_subset_refuses_a_bad_size(rng):
    sc = make_scene(rng, E2H, n=6)
    with pytest.raises(InputError, match="expected 2 to 6 frames, got 7"):
        best_subset(sc.base_T_flange, sc.cam_T_target, E2H, 7)


# --- diagnose_conventions -----------------------------------------------------------------------


def _readings(d) -> dict[tuple[bool, bool], float]:
    return {(r.robot_inverted, r.camera_inverted): r.residual for r in d.readings}


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("dof", [6, 4])
def test_correct_data_read_as_given(rng, configuration, dof):
    sc = _seen_scene(rng, configuration, n=12, dof=dof, **NOISE)
    d = diagnose_conventions(sc.base_T_flange, sc.cam_T_target, configuration)
    assert d.ok and d.verdict == "as given" and d.mistakes == ()
    assert d.camera_cheirality == "as given" and d.camera_in_front_fraction == 1.0
    assert d.pitch_ratio == pytest.approx(1.0, abs=0.05)
    res = _readings(d)
    # measured: 1.3e-3 to 2.2e-3 as given, 0.54 to 0.87 with one side inverted
    assert res[False, False] < 5e-3
    assert min(res[True, False], res[False, True]) > 0.2


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("dof", [6, 4])
@pytest.mark.parametrize(
    ("mistake", "words"),
    [
        ("robot_inverted", "robot poses look inverted (flange_T_base given for base_T_flange)"),
        ("camera_inverted", "camera poses look inverted (target_T_cam given for cam_T_target"),
        ("both_inverted", "robot and camera poses both look inverted"),
        ("camera_in_mm", "camera translations look like millimetres given for metres"),
        ("robot_in_mm", "robot translations look like millimetres given for metres"),
    ],
)
def test_each_convention_mistake_is_named(rng, configuration, dof, mistake, words):
    sc = _seen_scene(rng, configuration, n=12, dof=dof, **NOISE)
    P, C = sc.base_T_flange, sc.cam_T_target
    P = se3.invert_T(P) if mistake in ("robot_inverted", "both_inverted") else P
    C = se3.invert_T(C) if mistake in ("camera_inverted", "both_inverted") else C
    P = _in_mm(P) if mistake == "robot_in_mm" else P
    C = _in_mm(C) if mistake == "camera_in_mm" else C
    d = diagnose_conventions(P, C, configuration)
    assert d.mistakes == (mistake,) and not d.ok
    assert d.verdict.startswith(words)
    if mistake in ("robot_inverted", "camera_inverted"):
        assert "as given" in d.verdict and "residual" in d.verdict
        best = d.readings[0]
        assert best.residual < 5e-3 and (best.robot_inverted != best.camera_inverted)
    if mistake.endswith("_in_mm"):
        ratio = d.pitch_ratio if mistake == "camera_in_mm" else 1 / d.pitch_ratio
        assert ratio == pytest.approx(1000, rel=0.05)


@pytest.mark.parametrize("configuration", [*Configuration])
def test_a_swapped_configuration_reads_as_inverted_robot_poses(rng, configuration):
    sc = _seen_scene(rng, configuration, n=12, **NOISE)
    swapped = E2H if configuration is EIH else EIH
    d = diagnose_conventions(sc.base_T_flange, sc.cam_T_target, swapped)
    assert d.mistakes == ("robot_inverted",)
    assert f"or the set-up is {configuration.value}, not {swapped.value}" in d.verdict


def test_mm_and_inverted_together(rng):
    sc = _seen_scene(rng, EIH, n=12, **NOISE)
    d = diagnose_conventions(se3.invert_T(sc.base_T_flange), _in_mm(sc.cam_T_target), EIH)
    assert d.mistakes == ("camera_in_mm", "robot_inverted")
    assert "after the unit fix" in d.verdict


def test_readings_fit_in_pairs(rng):
    """Section 5 says only the true reading fits; inverting both sides swaps X and Y and fits as well."""
    sc = make_scene(rng, E2H, n=10)
    d = diagnose_conventions(sc.base_T_flange, sc.cam_T_target, E2H)
    res = _readings(d)
    assert res[False, False] < 1e-12 and res[True, True] < 1e-12  # noise-free
    assert min(res[True, False], res[False, True]) > 0.1


def test_other_unit_mismatch_is_named(rng):
    sc = _seen_scene(rng, E2H, n=12, **NOISE)
    C = se3.make_T(sc.cam_T_target[:, :3, :3], 25.4 * sc.cam_T_target[:, :3, 3])
    d = diagnose_conventions(sc.base_T_flange, C, E2H)
    assert d.mistakes == ("length_units",) and "factor 25.4" in d.verdict


def test_units_need_a_change_of_height_on_4dof(rng):
    sc = make_scene(rng, E2H, n=12, dof=4)
    P = robot_poses_4dof(rng, 12, height_range_m=0.0)
    C = _camera_poses(sc, P, rng, 0.0, 0.0)
    d = diagnose_conventions(P, C, E2H)
    assert d.pitch_ratio is None and d.unit_note.startswith("units not checked")
    # without pitches the lengths still give millimetres away: a camera 1.2 km from the board
    d = diagnose_conventions(P, _in_mm(C), E2H)
    assert d.pitch_ratio is None and d.mistakes[0] == "camera_in_mm" and "median lengths" in d.unit_note
