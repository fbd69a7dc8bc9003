"""Solvers on real recordings from public projects (../shared/real-data), read from their own files.

Each set is read as its tool wrote it, by :func:`handeye_cli.io.posepairs.read_poses`
(no conversion in test code). Published results are the projects' own; where a
recording is too noisy for its published value to be a tight oracle, OpenCV's
solver on the same pairs is the oracle and the published value only a sanity bound.
"""

from __future__ import annotations

import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.core.solve import solve
from handeye_cli.core.solve.opencv import opencv_hand_eye
from handeye_cli.io.posepairs import PairOptions, read_poses
from handeye_cli.stages.solve import pose_arrays
from tests import real_data


def _read(name: str, file: str, **options):
    folder = real_data.require(name)
    doc = read_poses(folder / file, provenance={}, options=PairOptions(**options))
    return pose_arrays(doc, name)


def _err(A: np.ndarray, B: np.ndarray) -> tuple[float, float]:
    return float(np.rad2deg(se3.rotation_distance(A[:3, :3], B[:3, :3]))), float(
        se3.translation_distance(A, B) * 1e3
    )


@pytest.mark.parametrize("solver", ["kronecker", "park", "daniilidis", "shah", "sylvester"])
def test_moveit_eye_to_hand_matches_the_published_camera_pose(solver):
    a = _read("moveit-calibration-e2h-poses", "pose_samples.json")
    r = solve(a.base_T_flange, a.cam_T_target, a.configuration, solver=solver)
    # published by moveit_calibration's unit test (handeye_solver_test.cpp)
    R = np.array([[0.3052, 0.7659, -0.5660], [0.9523, -0.2406, 0.1880], [0.0078, -0.5963, -0.8027]])
    rot, trans = _err(r.X, se3.make_T(se3.project_to_SO3(R), [0.659, -0.249, 0.830]))
    # the published rotation is printed as Euler angles to 3 decimals (0.06 deg each) and the unit test
    # accepts 1 % (Eigen isApprox); measured: 0.32 deg and 0.9-1.2 mm for every solver
    assert rot < 0.5 and trans < 2.0
    assert r.diagnostics["loop_trans_rms_mm"] < 6.0


def test_camodocal_eye_to_hand_agrees_with_opencv_park_on_noisy_pairs():
    """42 noisy pairs with rotations up to 175 deg; the published value came from a Ceres refinement.

    Measured: kronecker is 1 mm and 0.1 deg from OpenCV Park, 26 mm and 8 deg from the published
    flange_T_target (OpenCV Park: 26 mm, 7.8 deg), with a loop RMS of 4.0 deg and 6.7 mm.
    """
    a = _read("camodocal-jhu-artag", "TransformPairsInput.yml")
    folder = real_data.require("camodocal-jhu-artag")
    ref = real_data._opencv_matrices(folder / "CalibratedTransform.yml")["ArmTipToMarkerTagTransform"]
    r = solve(a.base_T_flange, a.cam_T_target, a.configuration, solver="kronecker")
    X_cv = opencv_hand_eye(a.base_T_flange, a.cam_T_target, a.configuration, "park")
    rot, trans = _err(r.X, X_cv)
    assert rot < 0.5 and trans < 5.0
    rot_ref, trans_ref = _err(r.Y, se3.make_T(se3.project_to_SO3(ref[:3, :3]), ref[:3, 3]))
    assert rot_ref < 10.0 and trans_ref < 40.0


def test_ethz_eye_in_hand_time_aligned_streams():
    """113 pairs: every 15th camera pose (30 Hz) with the robot stream (50 Hz) SLERP-interpolated at its stamp.

    No published result: OpenCV Park on the same pairs is the oracle. Measured: kronecker within
    0.9 mm and 0.05 deg of it, base_T_target constant to a loop RMS of 4.5 mm.
    """
    a = _read(
        "ethz-asl-robot-arm-sr300",
        "robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv",
        camera_poses=real_data.REAL_DATA
        / "ethz-asl-robot-arm-sr300"
        / "robot_arm_complete_bag_color_and_ir_target_ir.csv",
        camera_poses_are="target_T_cam",
        every=15,
    )
    assert len(a.indices) > 100
    r = solve(a.base_T_flange, a.cam_T_target, a.configuration, solver="kronecker")
    rot, trans = _err(r.X, opencv_hand_eye(a.base_T_flange, a.cam_T_target, a.configuration, "park"))
    assert rot < 0.3 and trans < 3.0
    assert r.diagnostics["loop_trans_rms_mm"] < 6.0 and r.diagnostics["loop_rot_rms_deg"] < 1.0
    # a wrong reading of the conventions does not fit: inverting the camera poses breaks the chain
    wrong = solve(a.base_T_flange, se3.invert_T(a.cam_T_target), a.configuration, solver="kronecker")
    assert wrong.diagnostics["loop_trans_rms_mm"] > 10 * r.diagnostics["loop_trans_rms_mm"]


def test_visp_images_through_our_detector_and_solver_match_the_published_eMc():
    """ViSP's tutorial data (GPL, read in place): 8 real 640x480 images of a 9x6-corner chessboard.

    Our detector (re-indexed to the board frame) and kronecker give flange_T_cam within 0.5 mm and
    0.1 deg of ViSP's published eMc; measured 0.14 mm and 0.06 deg, with a loop RMS of 0.60 deg and
    1.4 mm (ViSP reports mean residuals of 0.60 deg and 1.1 mm). Unscaled Andreff and Li (as OpenCV
    has them) are 41 and 53 mm off on these poses.
    """
    folder, published = real_data.visp_eih()
    detections = real_data.visp_board_detections(folder)
    assert all(det.reproj_rms_px < 1.5 for det in detections)  # a real lens, modelled without distortion
    C = [det.cam_T_target for det in detections]
    P = real_data.visp_flange_poses(folder)
    from handeye_cli.model import Configuration

    r = solve(P, np.stack(C), Configuration.eye_in_hand, solver="kronecker")
    rot, trans = _err(r.X, published["flange_T_cam"])
    assert rot < 0.1 and trans < 0.5, (rot, trans)
