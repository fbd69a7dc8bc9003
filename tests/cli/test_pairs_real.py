"""Real pose-pair sets from other labs, straight from their own files through `handeye filter` / `solve`.

No conversion: each file as its tool wrote it (camodocal's OpenCV YAML,
MoveIt's pose_samples.json, ETH-ASL's two pose streams), with flags only
where the file cannot say (the direction of ETH's camera poses). Read in
place from ../shared/real-data; skipped, naming the reason, where it is
absent. Published values and PROVENANCE.md checks are the oracles, with the
tolerance each set supports stated at its test.
"""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.io.artefact import read_artefact
from handeye_cli.model import pose_from_dict
from tests import real_data
from tests.cli.conftest import run_cli

# MoveIt's unit test (handeye_solver_test.cpp): base_T_cam, Euler angles printed to 3 decimals
MOVEIT_T_M = np.array([0.659, -0.249, 0.830])
MOVEIT_R = np.array([[0.3052, 0.7659, -0.5660], [0.9523, -0.2406, 0.1880], [0.0078, -0.5963, -0.8027]])
# camodocal PROVENANCE.md: OpenCV PARK, ee_T_marker translation (m)
CAMODOCAL_PARK_T_M = np.array([0.0117, 0.1026, -0.0025])
# ETH-ASL PROVENANCE.md: nearest stamps (< 11 ms), every 15th camera pose, OpenCV PARK: hand_T_eye (m)
ETH_PARK_T_M = np.array([0.0006, -0.0160, 0.0043])
ETH_ROBOT = "robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv"
ETH_CAMERA = "robot_arm_complete_bag_color_and_ir_target_ir.csv"


def _solve(tmp_path, args: list[str], name: str = "calib.yaml") -> tuple[dict, str]:
    out = tmp_path / name
    result = run_cli(["solve", *args, "-o", str(out)])
    assert result.exit_code == 0, result.stderr
    return read_artefact(out, "calibration"), result.stderr


def _pose(calib: dict, key: str) -> np.ndarray:
    return pose_from_dict(calib[key], key)


def _rot_deg(A: np.ndarray, B: np.ndarray) -> float:
    return float(np.degrees(se3.rotation_distance(A[:3, :3], B[:3, :3])))


def test_moveit_pose_samples_solve_matches_the_published_camera_pose(tmp_path):
    """Measured: 1.2 mm and 0.32 deg from the published base_T_cam (its rotation is printed to 0.06 deg)."""
    f = real_data.require("moveit-calibration-e2h-poses") / "pose_samples.json"
    calib, log = _solve(tmp_path, [str(f)])
    assert calib["configuration"] == "eye_to_hand" and "eye_to_hand, found from the data" in log
    X = _pose(calib, "base_T_cam")
    assert np.linalg.norm(X[:3, 3] - MOVEIT_T_M) < 3e-3
    assert _rot_deg(X, se3.make_T(se3.project_to_SO3(MOVEIT_R), MOVEIT_T_M)) < 0.5
    # and through filter first: nothing of this clean set is dropped, the same answer
    poses = tmp_path / "poses.yaml"
    result = run_cli(["filter", str(f), "-o", str(poses), "-q"])
    assert result.exit_code == 0, result.stderr
    assert len(read_artefact(poses, "poseset")["frames"]) == 50
    calib2, _ = _solve(tmp_path, [str(poses)], "calib2.yaml")
    assert np.linalg.norm(_pose(calib2, "base_T_cam")[:3, 3] - MOVEIT_T_M) < 3e-3


def _wrong_reading_is_caught(tmp_path, args: list[str], right: dict) -> None:
    """A wrong reading stops on solve's convention check naming a flag, or at least does not close."""
    out = tmp_path / "wrong.yaml"
    result = run_cli(["solve", *args, "-o", str(out)])
    if result.exit_code == 2:
        assert "pass --" in result.stderr, result.stderr
        return
    assert result.exit_code == 0, result.stderr
    wrong = read_artefact(out, "calibration")
    assert wrong["diagnostics"]["loop_trans_rms_mm"] > 10 * right["diagnostics"]["loop_trans_rms_mm"]


def test_moveit_with_the_wrong_configuration_does_not_close(tmp_path):
    f = real_data.require("moveit-calibration-e2h-poses") / "pose_samples.json"
    right, _ = _solve(tmp_path, [str(f), "--configuration", "eye_to_hand"], "right.yaml")
    _wrong_reading_is_caught(tmp_path, [str(f), "--configuration", "eye_in_hand"], right)


def _sigma_norms(calib: dict, key: str) -> tuple[float, float]:
    """Root-sum-square of the reported per-axis 1-sigmas of one transform: (deg, mm)."""
    t = next(u for u in calib["uncertainty"]["transforms"] if u["name"] == key)
    return float(np.linalg.norm(t["rot_sigma_deg"])), float(np.linalg.norm(t["trans_sigma_mm"]))


def test_camodocal_opencv_yaml_solve_near_opencv_park(tmp_path):
    """42 noisy pairs (loop RMS 4.0 deg / 6.8 mm per pose, relative rotations up to 175 deg).

    The reader, with `--no-refine` (the linear Kronecker solve): base_T_cam against OpenCV Park on the
    same pairs, measured 1.2 mm and 0.45 deg; flange_T_target 5.4 mm from PROVENANCE's OpenCV-Park
    translation (how that Y was formed is not stated), so 8 mm. The default refinement is not held to
    Park: at this set's own noise (estimated by the refinement) the linear solvers' error of base_T_cam
    is 7.3 mm RMS (Park and Kronecker alike, 20 simulated sets on these robot poses), the refinement's
    2.4 mm; the default lands 9.1 mm from Park and 7.9 mm from --no-refine (docs/solvers.md#on-real-sets).
    """
    from handeye_cli.core.solve.opencv import opencv_hand_eye
    from handeye_cli.io.posepairs import read_poses
    from handeye_cli.stages.solve import pose_arrays

    f = real_data.require("camodocal-jhu-artag") / "TransformPairsInput.yml"
    linear, log = _solve(tmp_path, [str(f), "--no-refine"], "linear.yaml")
    assert linear["configuration"] == "eye_to_hand" and "camodocal OpenCV FileStorage" in log
    assert np.linalg.norm(_pose(linear, "flange_T_target")[:3, 3] - CAMODOCAL_PARK_T_M) < 8e-3
    a = pose_arrays(read_poses(f, provenance={}), str(f))
    X_cv = opencv_hand_eye(a.base_T_flange, a.cam_T_target, a.configuration, "park")
    X_lin = _pose(linear, "base_T_cam")
    assert np.linalg.norm(X_lin[:3, 3] - X_cv[:3, 3]) < 3e-3 and _rot_deg(X_lin, X_cv) < 1.0
    # the default: measured 2.4 mm from PROVENANCE's Park flange_T_target, 7.9 mm / 0.93 deg from --no-refine
    calib, _ = _solve(tmp_path, [str(f)])
    Y = _pose(calib, "flange_T_target")
    assert np.linalg.norm(Y[:3, 3] - CAMODOCAL_PARK_T_M) < 8e-3, Y[:3, 3]
    X = _pose(calib, "base_T_cam")
    assert np.linalg.norm(X[:3, 3] - X_lin[:3, 3]) < 2 * 7.3e-3 and _rot_deg(X, X_lin) < 2.0
    # what the default guarantees: its reported sigma is at least the linearised leave-one-out spread
    # (measured 1.14x the model's here) and within a factor 2 of it (the exact refits: test below)
    ref = calib["diagnostics"]["refinement"]
    assert ref["cam_model"] == "camera_axes" and 0.5 < ref["jackknife_sigma_ratio"] < 2.0
    # the published refinement (camodocal + Ceres) is a sanity bound only on this set: 9 deg, 22 mm
    pub = real_data._opencv_matrices(f.parent / "CalibratedTransform.yml")["ArmTipToMarkerTagTransform"]
    assert float(np.degrees(se3.rotation_distance(Y[:3, :3], se3.project_to_SO3(pub[:3, :3])))) < 10.0
    assert np.linalg.norm(Y[:3, 3] - pub[:3, 3]) < 40e-3


def _leave_one_out_spread(P, C, cfg, drop: list[np.ndarray]) -> tuple[float, float]:
    """Jackknife spread (deg, mm; root-sum-square over axes) of X, refitting the default without each group."""
    from handeye_cli.core.solve import solve
    from handeye_cli.stages.solve import SolveOptions
    from handeye_cli.stages.solve_refine import refine_pose_pairs

    Xs = []
    for k in drop:
        keep = np.setdiff1d(np.arange(len(P)), k)
        arrays = type("A", (), {})()
        arrays.base_T_flange, arrays.cam_T_target, arrays.configuration = P[keep], C[keep], cfg
        arrays.cov_cam_T_target, arrays.indices = None, list(keep)
        start = solve(P[keep], C[keep], cfg)
        Xs.append(refine_pose_pairs(arrays, start, SolveOptions(), None)["X"])
    g = len(Xs)
    w = np.array([se3.rotvec_from_matrix(T[:3, :3] @ Xs[0][:3, :3].T) for T in Xs])
    t = np.array([T[:3, 3] for T in Xs])
    f = (g - 1) / g
    return (
        float(np.degrees(np.sqrt(f * np.sum((w - w.mean(0)) ** 2)))),
        float(1e3 * np.sqrt(f * np.sum((t - t.mean(0)) ** 2))),
    )


@pytest.mark.slow
def test_camodocal_default_sigma_matches_its_leave_one_out_spread(tmp_path):
    """Exact leave-one-out refits of the default: measured 0.202 deg / 2.78 mm against a reported
    0.188 deg / 2.51 mm for base_T_cam (1.07x, 1.11x); must be within a factor 2."""
    from handeye_cli.io.posepairs import read_poses
    from handeye_cli.stages.solve import pose_arrays

    f = real_data.require("camodocal-jhu-artag") / "TransformPairsInput.yml"
    calib, _ = _solve(tmp_path, [str(f)])
    a = pose_arrays(read_poses(f, provenance={}), str(f))
    n = len(a.indices)
    rot, trans = _leave_one_out_spread(
        a.base_T_flange, a.cam_T_target, a.configuration, [np.array([i]) for i in range(n)]
    )
    s_rot, s_trans = _sigma_norms(calib, "base_T_cam")
    assert 0.5 < rot / s_rot < 2.0 and 0.5 < trans / s_trans < 2.0, (rot, s_rot, trans, s_trans)


def test_camodocal_through_filter_with_tolerances_for_its_noise(tmp_path):
    """The set's loop residuals (4 deg, 6.8 mm) are far above filter's default 0.5 deg / 2 mm."""
    f = real_data.require("camodocal-jhu-artag") / "TransformPairsInput.yml"
    poses = tmp_path / "poses.yaml"
    args = ["filter", str(f), "-o", str(poses), "--angle-tol-deg", "8", "--pitch-tol-mm", "20", "-q"]
    result = run_cli(args)
    assert result.exit_code == 0, result.stderr
    calib, _ = _solve(tmp_path, [str(poses)])
    assert np.linalg.norm(_pose(calib, "flange_T_target")[:3, 3] - CAMODOCAL_PARK_T_M) < 10e-3


def test_eth_two_streams_solve_eye_in_hand(tmp_path):
    """Robot at 50 Hz, camera at 30 Hz, paired by SLERP at the camera stamps; defaults from the data.

    Measured with the defaults (386 pairs at 2.1 deg / 9.8 mm of motion, 10x the camera stream's
    noise): flange_T_cam 2.3 mm from PROVENANCE's value (--no-refine: 4.6 mm) and 3.1 mm / 0.43 deg
    from OpenCV Park on the same pairs (--no-refine: 1.3 mm / 0.25 deg). PROVENANCE's value is one
    subset's Park answer; other subsets of this stream (every 5th to 30th pair, motion thresholds 5x
    to 40x the noise) spread 1 to 5 mm around it (std 1-2 mm per axis), so 6 mm is what the set
    supports for a different subset. Taking the PROVENANCE's subset (every 15th) gives 1.2 mm: the
    second half of the test.
    """
    from handeye_cli.core.solve.opencv import opencv_hand_eye
    from handeye_cli.io.posepairs import PairOptions, read_poses
    from handeye_cli.stages.solve import pose_arrays

    folder = real_data.require("ethz-asl-robot-arm-sr300")
    args = [
        str(folder / ETH_ROBOT),
        "--camera-poses",
        str(folder / ETH_CAMERA),
        "--camera-poses-are",
        "target_T_cam",
    ]
    calib, log = _solve(tmp_path, args)
    assert calib["configuration"] == "eye_in_hand" and "10x the camera stream's frame-to-frame noise" in log
    X = _pose(calib, "flange_T_cam")
    assert np.linalg.norm(X[:3, 3] - ETH_PARK_T_M) < 6e-3, X[:3, 3]
    linear, _ = _solve(tmp_path, [*args, "--no-refine"], "linear.yaml")
    X_lin = _pose(linear, "flange_T_cam")
    options = PairOptions(camera_poses=folder / ETH_CAMERA, camera_poses_are="target_T_cam")
    doc = read_poses(folder / ETH_ROBOT, provenance={}, options=options)
    assert len(doc["frames"]) > 100
    stamps = [f["stamp_ns"] for f in doc["frames"]]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    a = pose_arrays(doc, "eth")
    X_cv = opencv_hand_eye(a.base_T_flange, a.cam_T_target, a.configuration, "park")
    # the reader (the linear solve on its pairs) against OpenCV Park: measured 1.28 mm, 0.25 deg
    assert np.linalg.norm(X_lin[:3, 3] - X_cv[:3, 3]) < 3e-3 and _rot_deg(X_lin, X_cv) < 0.3
    assert calib["diagnostics"]["loop_trans_rms_mm"] < 6.0
    # what the default guarantees on a stream: neighbouring poses share errors, so the model's sigma is
    # scaled up to the linearised jackknife over 20 blocks of consecutive poses (measured 3.15x; exact
    # block refits 3.1x / 3.7x), and the default lies within 3 of those sigmas of --no-refine (measured
    # 0.45 deg, 3.9 mm against 0.175 deg, 2.71 mm: 2.5 and 1.4 sigma)
    ref = calib["diagnostics"]["refinement"]
    assert ref["jackknife_sigma_ratio"] > 2.0, ref["jackknife_sigma_ratio"]
    s_rot, s_trans = _sigma_norms(calib, "flange_T_cam")
    assert _rot_deg(X, X_lin) < 3 * s_rot and np.linalg.norm(X[:3, 3] - X_lin[:3, 3]) < 3e-3 * s_trans
    # PROVENANCE's pairing: every 15th camera pose
    calib15, log15 = _solve(tmp_path, [*args, "--every", "15"], "every15.yaml")
    assert "every 15" in log15
    assert np.linalg.norm(_pose(calib15, "flange_T_cam")[:3, 3] - ETH_PARK_T_M) < 2e-3


def test_eth_streams_through_filter_and_with_the_wrong_direction(tmp_path):
    folder = real_data.require("ethz-asl-robot-arm-sr300")
    base = [str(folder / ETH_ROBOT), "--camera-poses", str(folder / ETH_CAMERA), "--every", "15"]
    poses = tmp_path / "poses.yaml"
    result = run_cli(["filter", *base, "--camera-poses-are", "target_T_cam", "-o", str(poses), "-q"])
    assert result.exit_code == 0, result.stderr
    doc = read_artefact(poses, "poseset")
    assert len(doc["frames"]) > 100
    # the camera stamps before the robot stream started are listed, with the reason
    assert {d["reason"] for d in doc["dropped"]} == {"no_robot_pose"}
    calib, _ = _solve(tmp_path, [str(poses)])
    assert np.linalg.norm(_pose(calib, "flange_T_cam")[:3, 3] - ETH_PARK_T_M) < 2e-3
    # without the direction the stream cannot say: the error names the flag
    result = run_cli(["solve", *base, "-o", str(tmp_path / "x.yaml")])
    assert result.exit_code == 2 and "--camera-poses-are" in result.stderr
    # the wrong direction does not fit as eye-in-hand (read as eye-to-hand it would: inverting the
    # camera poses and swapping the configuration is the same chain, which is why the flag is required)
    wrong = [*base, "--camera-poses-are", "cam_T_target", "--configuration", "eye_in_hand"]
    _wrong_reading_is_caught(tmp_path, wrong, calib)
