"""The real sets of ../shared/real-data that `make validate` runs, with their references.

Each entry says how the set is read (the CLI arguments, nothing converted), which
transform it is compared on, and the numbers its PROVENANCE.md gives: the
published result where there is one, and OpenCV's answer on the same data
(a sanity check, not a source reference). The numbers are copied from the
PROVENANCE.md files or read from the source's own result file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from handeye_cli.core import se3

X_NAME = {"eye_in_hand": "flange_T_cam", "eye_to_hand": "base_T_cam"}


@dataclass(frozen=True)
class Reference:
    """A transform to compare with: full (``T``) or translation only (``t_m``)."""

    label: str
    t_m: np.ndarray
    R: np.ndarray | None = None
    note: str = ""


@dataclass(frozen=True)
class RealSet:
    """One recording: how the CLI reads it and what it is compared with."""

    name: str  # folder in real-data
    title: str
    configuration: str
    compared: str  # the transform compared with the references (a key of the calibration)
    filter_input: tuple[str, ...] = ()  # pose-pair files, relative to the folder (no detect step)
    pair_flags: tuple[str, ...] = ()  # flags the file cannot say; paths relative to the folder
    board: dict | None = None  # board spec written for `detect` (images sets)
    cv: str = "loo"
    refit: str = "linearised"  # `evaluate --refit`: exact where the folds' own solves are the check
    published: Reference | None = None
    sanity: tuple[Reference, ...] = field(default_factory=tuple)
    notes: tuple[str, ...] = ()


def _T_from_theta_u(v: list[float]) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(v, dtype=float)
    return v[:3], se3.matrix_from_rotvec(v[3:])


def _camodocal_published(folder: Path) -> Reference | None:
    """camodocal's own result file, `ArmTipToMarkerTagTransform` (ee_link -> ar_marker_0)."""
    import cv2

    path = folder / "CalibratedTransform.yml"
    if not path.is_file():
        return None
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        M = fs.getNode("ArmTipToMarkerTagTransform").mat()
    finally:
        fs.release()
    return Reference(
        "published (camodocal + Ceres, CalibratedTransform.yml)",
        M[:3, 3].copy(),
        se3.project_to_SO3(M[:3, :3]),
        "README: 'not a perfect one with errors of 5 mm over a motion of 1 m'",
    )


def real_sets(real_data: Path) -> list[RealSet]:
    """Every set, in the order of docs/validation.md."""
    visp_t, visp_R = _T_from_theta_u(
        [-0.03609519439, -0.05872368236, 0.03030957892, -0.00260441258, 0.006713962092, 0.02055946911]
    )
    visp_park_t, visp_park_R = _T_from_theta_u([-0.0360, -0.05865, 0.03026, -0.00236, 0.00658, 0.02021])
    moveit_R = se3.project_to_SO3(
        np.array([[0.3052, 0.7659, -0.5660], [0.9523, -0.2406, 0.1880], [0.0078, -0.5963, -0.8027]])
    )
    doosan_park_R = se3.project_to_SO3(
        np.array(
            [[-0.01469, 0.99948, -0.02867], [-0.99985, -0.01493, -0.00822], [-0.00865, 0.02855, 0.99956]]
        )
    )
    doosan_pub_R = se3.project_to_SO3(
        np.array(
            [
                [0.053316, 0.998049, -0.032491],
                [-0.998464, 0.052791, -0.016811],
                [-0.015063, 0.033337, 0.999331],
            ]
        )
    )
    return [
        RealSet(
            name="visp-eye-in-hand-2022",
            title="ViSP tutorial, eye-in-hand, 8 images (chessboard 9x6 inner corners, 26.2 mm)",
            configuration="eye_in_hand",
            compared="flange_T_cam",
            board={"type": "chessboard", "squares_x": 10, "squares_y": 7, "square_mm": 26.2},
            published=Reference("published eMc (ViSP tutorial output)", visp_t, visp_R),
            sanity=(Reference("PROVENANCE: OpenCV PARK on its own detections", visp_park_t, visp_park_R),),
            refit="exact",  # 8 folds: each re-solved, since the linearised folds hide their spread here
            notes=("10x7 squares (9x6 inner corners) is symmetric under a half turn.",),
        ),
        RealSet(
            name="doosan-charuco-eye-in-hand",
            title="Doosan A0509 + RealSense, eye-in-hand, 29 images with burned-in overlays (ChArUco 7x5)",
            configuration="eye_in_hand",
            compared="flange_T_cam",
            board={
                "type": "charuco",
                "squares_x": 7,
                "squares_y": 5,
                "square_mm": 30.0,
                "marker_mm": 22.0,
                "dictionary": "DICT_4X4_50",
            },
            published=Reference(
                "published handeye_T_tool_cam.txt (NOT a reference)",
                np.array([80.0, -15.0, -45.0]) / 1e3,
                doosan_pub_R,
                "OpenCV 4.7 TSAI rotation (unstable) with a ruler translation; PROVENANCE: do not score on it",
            ),
            sanity=(
                Reference(
                    "PROVENANCE: consistent solution, OpenCV PARK on 20 re-detected images",
                    np.array([-17.411, 32.157, -11.219]) / 1e3,
                    doosan_park_R,
                    "chain spread 1.70 mm / 0.56 deg; leave-one-out moves it by <= 0.54 mm / 0.10 deg",
                ),
            ),
            notes=("The robot poses are in mm; detect finds the unit and says so.",),
        ),
        RealSet(
            name="moveit-calibration-e2h-poses",
            title="MoveIt calibration unit-test data, eye-to-hand, 50 pose pairs (pose_samples.json)",
            configuration="eye_to_hand",
            compared="base_T_cam",
            filter_input=("pose_samples.json",),
            published=Reference(
                "published (moveit_calibration unit test, Euler angles to 3 decimals)",
                np.array([0.659, -0.249, 0.830]),
                moveit_R,
            ),
            sanity=(
                Reference("PROVENANCE: OpenCV TSAI/PARK/DANIILIDIS", np.array([0.6595, -0.2500, 0.8304])),
            ),
        ),
        RealSet(
            name="camodocal-jhu-artag",
            title="handeye_calib_camodocal example, eye-to-hand, 42 noisy pose pairs (OpenCV FileStorage YAML)",
            configuration="eye_to_hand",
            compared="flange_T_target",
            filter_input=("TransformPairsInput.yml",),
            published=_camodocal_published(real_data / "camodocal-jhu-artag"),
            sanity=(
                Reference(
                    "PROVENANCE: OpenCV PARK (all 42 pairs)",
                    np.array([0.0117, 0.1026, -0.0025]),
                    None,
                    "how PROVENANCE formed this flange_T_target from Park's base_T_cam is not stated",
                ),
            ),
            notes=("The published transform is the marker on the arm tip (flange_T_target).",),
        ),
        RealSet(
            name="ethz-asl-robot-arm-sr300",
            title="ETH-ASL robot arm + SR300, eye-in-hand, two time-stamped pose streams (no images)",
            configuration="eye_in_hand",
            compared="flange_T_cam",
            filter_input=("robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv",),
            pair_flags=(
                "--camera-poses",
                "@robot_arm_complete_bag_color_and_ir_target_ir.csv",
                "--camera-poses-are",
                "target_T_cam",
            ),
            sanity=(
                Reference(
                    "PROVENANCE: OpenCV PARK, nearest stamps, every 15th camera pose (113 pairs)",
                    np.array([0.0006, -0.0160, 0.0043]),
                    None,
                    "one subset's answer; other subsets of these streams spread by 1 to 5 mm",
                ),
            ),
            notes=(
                "No published result. The camera stream's direction (target_T_cam) is not in the file: "
                "the flag says it. Evaluate's default leave-one-out uses linearised refits of the pose-pair "
                "refinement (docs/evaluate.md), about a second over these ~390 pairs.",
                "The distance to the reference is the data's, not a fault (docs/evaluate.md#eth-asl): the "
                "reference is one subset (every 15th camera pose) of the streams. The same subset through "
                "our pairing gives t = (0.31, -15.65, 3.40) mm with kronecker --no-refine, (0.46, -15.29, "
                "3.89) mm with park: 1.0 and 0.8 mm from it; the default's 386 motion-spread pairs give "
                "(-0.34, -14.73, 3.14) mm, 2.0 mm from it (1.9 times its reported 1-sigma, 1.05 mm). The "
                "streams also carry a clock offset of about +15 to +20 ms (loop RMS 3.6 mm there, 4.6 mm "
                "at 0 ms; --time-offset-ms), which alone moves X by 2 to 3 mm.",
            ),
        ),
    ]


def reference_of(s: RealSet) -> Reference | None:
    """The reference a set is scored on: the published result, unless PROVENANCE says it is not one."""
    if s.published is not None and "NOT a reference" not in s.published.label:
        return s.published
    full = [r for r in s.sanity if r.R is not None]
    return full[0] if full else (s.sanity[0] if s.sanity else None)
