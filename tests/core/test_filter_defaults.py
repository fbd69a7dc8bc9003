"""Filter defaults from the data, large sets, RANSAC without consensus, and the convention fixes of issue 12."""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.filter import diagnose_conventions, ransac_frames
from handeye_cli.core.filter.pairs import ALL_PAIRS_MAX_FRAMES, motion_pairs
from handeye_cli.core.filter.tolerances import (
    MIN_ANGLE_TOL_DEG,
    MIN_REPROJ_PX,
    invariant_tolerances,
    reprojection_tolerance,
    robust_tolerance,
)
from handeye_cli.core.motions import pair_indices
from handeye_cli.errors import UnsolvableError
from handeye_cli.model import Configuration
from tests import real_data
from tests.core.synth import make_scene
from tests.core.test_filter import NOISE, _camera_poses, _seen_scene

E2H, EIH = Configuration.eye_to_hand, Configuration.eye_in_hand


def _table_arrays(table: dict) -> tuple[np.ndarray, np.ndarray, Configuration]:
    """The plain 4x4 pose-pair table of tests/real_data.py as arrays."""
    P = np.array([p["base_T_flange"] for p in table["pairs"]], dtype=float)
    C = np.array([p["cam_T_target"] for p in table["pairs"]], dtype=float)
    return P, C, Configuration(table["configuration"])


def _in_mm(T: np.ndarray) -> np.ndarray:
    return se3.make_T(T[:, :3, :3], 1e3 * T[:, :3, 3])


# --- tolerances from the data -------------------------------------------------------------------


def test_robust_tolerance_ignores_outliers_and_keeps_its_floor():
    rng = np.random.default_rng(0)
    clean = 0.3 + 0.02 * rng.normal(size=40)
    t = robust_tolerance("max_reproj_px", np.r_[clean, [2.4, 3.0, 50.0]], 0.1)
    assert t.auto and t.n == 43
    assert t.median == pytest.approx(0.3, abs=0.02) and t.sigma == pytest.approx(0.02, rel=0.4)
    assert t.value == pytest.approx(t.median + 5 * t.sigma) and t.value < 0.5
    assert "median" in t.describe() and "robust sigma" in t.describe()
    exact = robust_tolerance("angle_tol_deg", np.zeros(10), MIN_ANGLE_TOL_DEG, absolute=True)
    assert exact.value == MIN_ANGLE_TOL_DEG and "the floor" in exact.describe()
    few = reprojection_tolerance(np.array([0.2, 0.3]))
    assert few.value == MIN_REPROJ_PX and few.median is None


@pytest.mark.parametrize("configuration", [*Configuration])
def test_invariant_tolerances_follow_the_noise(configuration):
    """Ten times the noise gives about ten times the tolerance; the defaults were absolute before."""
    tols = {}
    for scale in (1.0, 10.0):
        noise = {k: scale * v for k, v in NOISE.items()}
        sc = make_scene(np.random.default_rng(4), configuration, n=20, **noise)
        tols[scale] = invariant_tolerances(sc.base_T_flange, sc.cam_T_target, configuration)
    ratio_angle = tols[10.0][0].value / tols[1.0][0].value
    ratio_pitch = tols[10.0][1].value / tols[1.0][1].value
    # measured: 9.7 to 10.1 (angle), 8.3 to 9.9 (pitch)
    assert 7 < ratio_angle < 13 and 6 < ratio_pitch < 13, (ratio_angle, ratio_pitch)
    assert all(t.n == 190 or t.name == "pitch_tol_mm" for t in tols[1.0])


def _real_sets():
    return [
        pytest.param(real_data.moveit_e2h, id="moveit-50"),
        pytest.param(real_data.ethz_eih, id="ethz-113"),
    ]


@pytest.mark.parametrize("load", _real_sets())
def test_auto_tolerances_keep_every_frame_of_clean_real_sets(load):
    """MoveIt (50 pairs) and ETH (113): nothing dropped. Measured: MoveIt 0.40 deg / 20 mm, ETH
    2.2 deg / 23 mm, from robust sigmas of 0.078 deg / 4.0 mm and 0.44 deg / 4.5 mm."""
    P, C, cfg = _table_arrays(load())
    angle, pitch = invariant_tolerances(P, C, cfg)
    ff = ransac_frames(
        P, C, cfg, rng=np.random.default_rng(0), angle_tol_deg=angle.value, pitch_tol_mm=pitch.value
    )
    assert ff.inliers.all(), [r for r in ff.reasons if r]
    assert ff.iterations < 20  # a consensus comes at once (500 draws with the old 0.5 deg / 2 mm)


def test_auto_tolerances_make_ransac_work_on_a_noisy_real_set():
    """camodocal's 42 noisy pairs (loop RMS 4 deg): the old 0.5 deg / 2 mm found no consensus at all;
    from the data (measured 9.2 deg / 27 mm) one frame goes, 23 deg off the chain (measured)."""
    P, C, cfg = _table_arrays(real_data.camodocal_e2h())
    with pytest.raises(UnsolvableError, match="none of 500 samples"):
        ransac_frames(P, C, cfg, rng=np.random.default_rng(0), angle_tol_deg=0.5, pitch_tol_mm=2.0)
    angle, pitch = invariant_tolerances(P, C, cfg)
    ff = ransac_frames(
        P, C, cfg, rng=np.random.default_rng(0), angle_tol_deg=angle.value, pitch_tol_mm=pitch.value
    )
    assert (~ff.inliers).sum() <= 2
    assert ff.loop_rot_deg[~ff.inliers].min() > 3 * np.median(ff.loop_rot_deg[ff.inliers])


@pytest.mark.parametrize("configuration", [*Configuration])
def test_auto_tolerances_keep_clean_simulated_sets_and_catch_outliers(configuration):
    """Realistic noise (camera 0.05 deg / 0.2 mm, robot 0.01 deg / 0.05 mm), 5 seeds: nothing clean is
    dropped; a wrong pairing and a 3 deg board error injected are found."""
    for seed in range(5):
        sc = make_scene(np.random.default_rng(100 + seed), configuration, n=16, **NOISE)
        P, C = sc.base_T_flange, sc.cam_T_target.copy()
        angle, pitch = invariant_tolerances(P, C, configuration)
        ff = ransac_frames(P, C, configuration, rng=np.random.default_rng(0), angle_tol_deg=angle.value,
                           pitch_tol_mm=pitch.value)  # fmt: skip
        assert ff.inliers.all(), (seed, [r for r in ff.reasons if r])
        C[[2, 9]] = C[[9, 2]]
        C[5] = C[5] @ se3.exp_se3(np.array([0.04, 0.0, 0.03, 0.0, 0.0, 0.0]))
        angle, pitch = invariant_tolerances(P, C, configuration)
        ff = ransac_frames(P, C, configuration, rng=np.random.default_rng(0), angle_tol_deg=angle.value,
                           pitch_tol_mm=pitch.value)  # fmt: skip
        assert set(np.flatnonzero(~ff.inliers).tolist()) == {2, 5, 9}, seed


# --- RANSAC without consensus (issue 12) --------------------------------------------------------


def test_ransac_without_any_consensus_says_so_instead_of_crashing():
    """Eight poses in mm read as m and a tight pitch tolerance: no sample agrees with itself.

    Before: ``OverflowError: cannot convert float infinity to integer`` from the adaptive stop.
    """
    sc = make_scene(np.random.default_rng(2), EIH, n=8, **NOISE)
    P, C = _in_mm(sc.base_T_flange), _in_mm(sc.cam_T_target)
    with pytest.raises(UnsolvableError, match="none of 500 samples") as err:
        ransac_frames(P, C, EIH, rng=np.random.default_rng(0), angle_tol_deg=0.5, pitch_tol_mm=0.01)
    assert "--pitch-tol-mm" in str(err.value)


def test_ransac_keeps_a_good_frame_its_own_fit_would_pull_in():
    """ViSP's 8 real images: the frame that only fits with itself in the fit stays (readmission).

    Measured: without it, flange_T_cam moves 3.8 mm / 0.42 deg away from ViSP's published eMc; all 8
    are within 0.14 mm / 0.06 deg. Its loop residual is 1.34 deg / 2.6 mm in the full fit, 1.95 deg /
    3.1 mm out of it, against tolerances of 1.27 deg / 3.45 mm.
    """
    folder, _ = real_data.visp_eih()
    P = real_data.visp_flange_poses(folder)
    C, rms = _visp_camera_poses(folder)
    # measured RMS 0.39 to 0.93 px (a real lens read without distortion; 1.13 px before the classic
    # finder came first): the tolerance from the data keeps every frame
    assert rms.max() > 0.8 and reprojection_tolerance(rms).value > rms.max()
    angle, pitch = invariant_tolerances(P, C, EIH)
    ff = ransac_frames(P, C, EIH, rng=np.random.default_rng(0), angle_tol_deg=angle.value,
                       pitch_tol_mm=pitch.value)  # fmt: skip
    assert ff.inliers.all(), [r for r in ff.reasons if r]


def _visp_camera_poses(folder) -> tuple[np.ndarray, np.ndarray]:
    """Board poses and RMS reprojection errors of ViSP's 8 images from our detector."""
    detections = real_data.visp_board_detections(folder)
    return np.stack([d.cam_T_target for d in detections]), np.array([d.reproj_rms_px for d in detections])


# --- bounded pairs for large sets (issue 12) ----------------------------------------------------


def test_small_sets_use_every_pair_large_ones_a_bounded_set():
    rng = np.random.default_rng(0)
    sc = make_scene(rng, EIH, n=ALL_PAIRS_MAX_FRAMES)
    np.testing.assert_array_equal(
        motion_pairs(sc.base_T_flange, EIH), pair_indices(ALL_PAIRS_MAX_FRAMES, "all")
    )
    # a robot stream: 2,000 poses along a smooth path, consecutive ones 0.5 deg apart
    t = np.linspace(0.0, 20.0, 2000)[:, None]
    r = 0.6 * np.sin(t * [1.0, 1.3, 0.7] + [0.0, 1.0, 2.0])
    big = se3.make_T(se3.matrix_from_rotvec(r), 0.3 * np.sin(t * [0.9, 1.1, 0.5]) + [0.5, 0.0, 0.4])
    idx = motion_pairs(big, EIH)
    assert idx.shape[0] <= 10 * 2000 and np.all(idx[:, 0] < idx[:, 1])
    assert np.array_equal(idx, np.unique(idx, axis=0))
    assert np.array_equal(np.unique(idx), np.arange(2000))  # every frame takes part

    def angles(pairs):
        R = big[:, :3, :3]
        rel = np.swapaxes(R[pairs[:, 1]], 1, 2) @ R[pairs[:, 0]]
        return np.degrees(np.linalg.norm(se3.rotvec_from_matrix(rel), axis=-1))

    # measured: median 0.42 deg between consecutive poses, 63 deg over the chosen pairs
    assert np.median(angles(pair_indices(2000, "consecutive"))) < 1.0
    assert np.median(angles(idx)) > 30.0
    np.testing.assert_array_equal(idx, motion_pairs(big, EIH))  # deterministic


# --- conventions (issue 12) ---------------------------------------------------------------------


def _facing_scene(configuration: Configuration, seed: int):
    """A seen scene whose board z points towards the camera (ArUco and AprilTag boards, the three real
    sets): the target is in front of the camera and the camera in front of the board, so the sign of
    ``t_z`` cannot tell ``cam_T_target`` from ``target_T_cam``."""
    sc = _seen_scene(np.random.default_rng(seed), configuration, n=12, **NOISE)
    flip = se3.make_T(se3.Rx(np.pi), np.zeros(3))
    C = sc.cam_T_target @ flip
    assert np.all(C[:, 2, 3] > 0) and np.all(se3.invert_T(C)[:, 2, 3] > 0)
    return sc.base_T_flange, C


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize(
    ("robot_inv", "camera_inv", "mistake", "flag"),
    [
        (True, True, "both_inverted", "--robot-poses flange_T_base and --camera-poses-are target_T_cam"),
        (True, False, "robot_inverted", "--robot-poses flange_T_base"),
        (False, True, "camera_inverted", "--camera-poses-are target_T_cam"),
    ],
)
def test_inversions_of_a_board_facing_the_camera_are_named(
    configuration, robot_inv, camera_inv, mistake, flag
):
    """Before: both inverted read "as given" (solve then swapped X and Y), one side "robot or camera".
    The hand-mounted transform is the shorter one; only the right reading of each pair says so."""
    P, C = _facing_scene(configuration, 3)
    assert diagnose_conventions(P, C, configuration).ok
    d = diagnose_conventions(se3.invert_T(P) if robot_inv else P, se3.invert_T(C) if camera_inv else C,
                             configuration)  # fmt: skip
    assert d.camera_cheirality == "undecided"
    assert d.mistakes == (mistake,) and d.verdict.endswith(f"pass {flag}"), d.verdict


@pytest.mark.parametrize("load", [real_data.moveit_e2h, real_data.camodocal_e2h, real_data.ethz_eih])
def test_real_sets_inverted_both_ways_are_named(load):
    P, C, cfg = _table_arrays(load())
    assert diagnose_conventions(P, C, cfg).ok
    d = diagnose_conventions(se3.invert_T(P), se3.invert_T(C), cfg)
    assert d.mistakes == ("both_inverted",), d.verdict


@pytest.mark.parametrize("configuration", [*Configuration])
def test_everything_in_mm_is_flagged(configuration):
    """Before: the pitch ratio is 1, so nothing was said, and the answer came out in mm read as m."""
    sc = _seen_scene(np.random.default_rng(8), configuration, n=12, **NOISE)
    d = diagnose_conventions(_in_mm(sc.base_T_flange), _in_mm(sc.cam_T_target), configuration)
    assert d.mistakes == ("all_in_mm",)
    assert "both look like millimetres" in d.verdict and d.verdict.endswith("pass --length-unit mm")
    assert diagnose_conventions(sc.base_T_flange, sc.cam_T_target, configuration).ok


@pytest.mark.parametrize("configuration", [*Configuration])
def test_mm_flags_are_named(configuration):
    sc = _seen_scene(np.random.default_rng(9), configuration, n=12, **NOISE)
    P, C = sc.base_T_flange, sc.cam_T_target
    assert diagnose_conventions(_in_mm(P), C, configuration).verdict.endswith("pass --length-unit mm")
    assert diagnose_conventions(P, _in_mm(C), configuration).verdict.endswith("pass --camera-length-unit mm")


@pytest.mark.parametrize("configuration", [*Configuration])
@pytest.mark.parametrize("n", [3, 6])
@pytest.mark.parametrize(("axis", "words"), [("vertical", "vertical line"), ("tilted", "parallel axes")])
def test_poses_turning_about_one_axis_are_undetermined_not_inverted(configuration, n, axis, words):
    """Before: poses turning about one vertical line (a 4-DOF-looking set) gave "robot poses look
    inverted" or "both look inverted" on 7 of these 10 seeds at n = 6 (every reading fits to the noise
    there); ``solve`` says "parallel axes". Now: undetermined, naming the degeneracy."""
    for seed in range(10):
        rng = np.random.default_rng(seed)
        sc = make_scene(rng, configuration, n=3)
        a = np.array([0.0, 0.0, 1.0]) if axis == "vertical" else np.array([1.0, 0.3, 0.2]) / np.sqrt(1.13)
        c = rng.uniform(-0.3, 0.3, 3)
        Rs = se3.matrix_from_rotvec(np.radians(rng.uniform(-60, 60, n))[:, None] * a)
        R0 = se3.Rx(np.pi) if axis == "vertical" else se3.Rx(0.3)
        P = se3.make_T(Rs, c - Rs @ c + rng.uniform(0.0, 0.05, n)[:, None] * a) @ se3.make_T(
            R0, [0.5, 0.1, 0.4]
        )
        d = diagnose_conventions(P, _camera_poses(sc, P, rng, 0.05, 0.2), configuration)
        assert not any(m.endswith("inverted") for m in d.mistakes), (seed, d.verdict)
        assert d.verdict.startswith("undetermined: the readings of the conventions cannot be told apart")
        assert words in d.verdict, d.verdict
