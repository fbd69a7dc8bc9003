"""Real recordings from public projects (../shared/real-data), as pose-pair tables.

Each loader turns one recording into the plain pose-pair table of
docs/pose-pairs.md, following the conventions its PROVENANCE.md states, so the
tests feed it through the same reader as a user's file. Nothing is copied
into the project: the files are read where they lie, and the tests skip
with a reason where ../shared is absent (a user's clone).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from handeye_cli.core import se3

REAL_DATA = Path(__file__).resolve().parents[2] / "shared" / "real-data"


def require(name: str) -> Path:
    """The folder of one recording, or skip the test saying why."""
    folder = REAL_DATA / name
    if not folder.is_dir():
        pytest.skip(f"real data {name!r} not found at {folder} (../shared is only in the team's checkout)")
    return folder


def _table(configuration: str, P: np.ndarray, C: np.ndarray, reference: dict | None = None) -> dict:
    doc = {
        "configuration": configuration,
        "pairs": [
            {"base_T_flange": p.tolist(), "cam_T_target": c.tolist()} for p, c in zip(P, C, strict=True)
        ],
    }
    if reference:
        doc["reference"] = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in reference.items()}
    return doc


def moveit_e2h() -> dict:
    """MoveIt calibration test data: 50 eye-to-hand pairs; `base_T_cam` published by its unit test."""
    folder = require("moveit-calibration-e2h-poses")
    samples = json.loads((folder / "pose_samples.json").read_text())
    P = np.array([s[0] for s in samples], dtype=float)  # eef_wrt_world = base_T_flange
    C = np.array([s[1] for s in samples], dtype=float)  # obj_wrt_sensor = cam_T_target
    R = np.array([[0.3052, 0.7659, -0.5660], [0.9523, -0.2406, 0.1880], [0.0078, -0.5963, -0.8027]])
    base_T_cam = se3.make_T(se3.project_to_SO3(R), [0.659, -0.249, 0.830])
    return _table("eye_to_hand", P, C, {"base_T_cam": base_T_cam, "source": "moveit_calibration unit test"})


def _opencv_matrices(path: Path) -> dict[str, np.ndarray]:
    import cv2

    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        root = fs.root()
        return {name: root.getNode(name).mat() for name in root.keys() if root.getNode(name).isMap()}
    finally:
        fs.release()


def camodocal_e2h() -> dict:
    """handeye_calib_camodocal example: 42 eye-to-hand pairs (AR tag on the arm tip), noisy."""
    folder = require("camodocal-jhu-artag")
    mats = _opencv_matrices(folder / "TransformPairsInput.yml")
    n = len([k for k in mats if k.startswith("T1_")])
    P = np.stack([mats[f"T1_{i}"] for i in range(n)])  # base_T_ee
    C = np.stack([mats[f"T2_{i}"] for i in range(n)])  # camera_T_marker
    ref = _opencv_matrices(folder / "CalibratedTransform.yml")["ArmTipToMarkerTagTransform"]
    flange_T_target = se3.make_T(se3.project_to_SO3(ref[:3, :3]), ref[:3, 3])
    return _table("eye_to_hand", P, C, {"flange_T_target": flange_T_target, "source": "camodocal + Ceres"})


def _csv_poses(path: Path) -> tuple[np.ndarray, np.ndarray]:
    rows = np.loadtxt(path, delimiter=",")
    return rows[:, 0], se3.make_T(se3.matrix_from_quat_xyzw(rows[:, 4:8]), rows[:, 1:4])


def ethz_eih(max_dt_s: float = 0.011, every: int = 15) -> dict:
    """ETHZ ASL robot arm + SR300: eye-in-hand streams, paired by nearest stamp.

    ``T_B_H`` (hand in base) is ``base_T_flange``; ``T_W_E`` (IR camera in the
    target frame) inverted is ``cam_T_target``.
    """
    folder = require("ethz-asl-robot-arm-sr300")
    t_robot, base_T_hand = _csv_poses(
        folder / "robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv"
    )
    t_cam, world_T_eye = _csv_poses(folder / "robot_arm_complete_bag_color_and_ir_target_ir.csv")
    j = np.clip(np.searchsorted(t_robot, t_cam), 1, len(t_robot) - 1)
    j = np.where(np.abs(t_robot[j - 1] - t_cam) < np.abs(t_robot[j] - t_cam), j - 1, j)
    keep = np.flatnonzero(np.abs(t_robot[j] - t_cam) < max_dt_s)[::every]
    return _table("eye_in_hand", base_T_hand[j[keep]], se3.invert_T(world_T_eye[keep]))


def visp_eih() -> tuple[Path, dict]:
    """ViSP tutorial data (GPL, read in place, never copied): 8 images and flange poses, eye-in-hand.

    Returns the folder and the published ``flange_T_cam`` (eMc).
    """
    folder = require("visp-eye-in-hand-2022")
    v = np.array(
        [-0.03609519439, -0.05872368236, 0.03030957892, -0.00260441258, 0.006713962092, 0.02055946911]
    )
    return folder, {"flange_T_cam": se3.make_T(se3.matrix_from_rotvec(v[3:]), v[:3])}


def visp_flange_poses(folder: Path) -> np.ndarray:
    """``fMe`` pose vectors [t (m), theta-u (rad)] as ``base_T_flange``."""
    import yaml

    out = []
    for i in range(1, 9):
        data = yaml.safe_load((folder / f"pose_fPe_{i}.yaml").read_text())["data"]
        v = np.array([row[0] for row in data], dtype=float)
        out.append(se3.make_T(se3.matrix_from_rotvec(v[3:]), v[:3]))
    return np.stack(out)


#: camera.xml of the ViSP set (PROVENANCE.md): px, py, u0, v0 as float32, no distortion, 640x480.
VISP_K = np.array(
    [[605.146728515625, 0, 325.53253173828125], [0, 604.79150390625, 244.95083618164062], [0, 0, 1]]
)


def visp_board_detections(folder: Path, normalise: bool = True) -> list:
    """Our detector on ViSP's 8 images: 9 x 6 inner corners = 10 x 7 squares of 26.2 mm
    (tutorial-calibration-extrinsic.dox), with camera.xml's intrinsics; one detection per image."""
    import cv2

    from handeye_cli.core.board import BoardSpec
    from handeye_cli.core.camera import CameraModel
    from handeye_cli.core.detect import detect_board, normalise_image

    camera = CameraModel(camera_id="cam0", width_px=640, height_px=480, K=VISP_K, dist=np.zeros(0),
                         distortion_model="none")  # fmt: skip
    board = BoardSpec(type="chessboard", squares_x=10, squares_y=7, square_mm=26.2, margin_mm=5.0)
    out = []
    for i in range(1, 9):
        image = cv2.imread(str(folder / f"image-{i}.png"), cv2.IMREAD_UNCHANGED)
        det = detect_board(normalise_image(image) if normalise else image, board, camera)
        assert det.ok, (i, det.reason)
        out.append(det)
    return out
