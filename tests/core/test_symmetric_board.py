"""Half-turn-symmetric chessboards: per-frame readings decided over the session (core/symmetry.py).

Ground truth: a simulated eye-in-hand 4-DOF session whose yaw turns through 0-360 deg, rendered and
detected; every board type must give the true target frame in every frame, the symmetric chessboard
after ``resolve_half_turn``. Real data: ViSP's 8 images (an asymmetric 9x6-corner board, whose colours
give the reading), read as if the board were symmetric, must resolve back to the colours' reading.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from handeye_cli.core.board import BoardSpec
from handeye_cli.core.detect import Detection, detect_board
from handeye_cli.core.render import render_view
from handeye_cli.core.se3 import (
    Rx,
    Rz,
    apply_T,
    invert_T,
    make_T,
    matrix_from_rotvec,
    random_rotation,
    rotation_distance,
    translation_distance,
)
from handeye_cli.core.symmetry import canonical_reading, half_turned, resolve_half_turn
from handeye_cli.model import pose_to_dict
from handeye_cli.stages.detect import _resolve_half_turn
from tests import real_data
from tests.cameras import PINHOLE as CAMERA

SYMMETRIC = BoardSpec(type="chessboard", squares_x=9, squares_y=7, square_mm=25)  # 8 x 6 inner corners
BOARDS = {
    "chessboard_symmetric": SYMMETRIC,
    "chessboard": BoardSpec(type="chessboard", squares_x=8, squares_y=7, square_mm=25),
    "charuco": BoardSpec(
        type="charuco", squares_x=7, squares_y=5, square_mm=40, marker_mm=30, dictionary="DICT_5X5_100"
    ),
    "circles_asymmetric": BoardSpec(type="circles_asymmetric", squares_x=4, squares_y=11, square_mm=20),
    "aruco_grid": BoardSpec(
        type="aruco_grid", squares_x=5, squares_y=4, square_mm=45, marker_mm=36, dictionary="DICT_6X6_250"
    ),
    "aprilgrid": BoardSpec.from_dict(
        {"target_type": "aprilgrid", "tagCols": 6, "tagRows": 5, "tagSize": 0.03, "tagSpacing": 0.3}
    ),
    "aruco_marker": BoardSpec(
        type="aruco_marker",
        squares_x=1,
        squares_y=1,
        square_mm=120,
        marker_mm=120,
        dictionary="DICT_APRILTAG_36h11",
        first_marker_id=7,
    ),
}
# Worst pose error over the sweep's clean 640x480 renders at 0.45 m, measured 0.45 mm / 0.23 deg
# (the single marker, 4 corners; the chessboards 0.03 mm / 0.01 deg).
MAX_TRANS_MM = 1.0
MAX_ROT_DEG = 0.3


def yaw_session(board: BoardSpec, yaws_deg: np.ndarray, seed: int = 0):
    """Eye-in-hand 4-DOF: flange poses yawing over the board on the table, and the true cam_T_target."""
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = board.plate_extent_m()
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
    # board on the table, printed face up (target z into the table), origin near the base's x axis
    base_T_target = make_T(Rz(0.2) @ Rx(np.pi), np.array([0.6, 0.05, 0.0]) - Rz(0.2) @ Rx(np.pi) @ centre)
    flange_T_cam = make_T(Rx(0.15), [0.03, -0.02, 0.05])  # camera looking down, a little tilted
    P, C = [], []
    for yaw in np.radians(yaws_deg):
        R = Rz(yaw) @ Rx(np.pi)  # flange z down, yawing
        axis = R @ flange_T_cam[:3, :3] @ np.array([0.0, 0.0, 1.0])  # the camera's optical axis
        aim = apply_T(base_T_target, centre[None])[0] + np.array([*rng.uniform(-0.02, 0.02, 2), 0.0])
        P.append(make_T(R, aim - 0.45 * axis - R @ flange_T_cam[:3, 3]))  # the camera 0.45 m from aim
        C.append(invert_T(P[-1] @ flange_T_cam) @ base_T_target)  # P X C = Y
    return np.stack(P), np.stack(C)


def detections(board: BoardSpec, C: np.ndarray, seed: int = 1) -> list[Detection]:
    texture = board.render_texture(4.0)
    rng = np.random.default_rng(seed)
    return [detect_board(render_view(CAMERA, T, board, *texture, rng=rng), board, CAMERA) for T in C]


def resolved(dets: list[Detection], P: np.ndarray, board: BoardSpec) -> list[Detection]:
    """What stages/detect.py does: resolve_half_turn over the session, then turn the frames it says."""
    res = resolve_half_turn(np.stack([d.cam_T_target for d in dets]), P, "eye_in_hand")
    assert res.decided.all(), res.detail
    return [half_turned(d, board) if r else d for d, r in zip(dets, res.rotate, strict=True)]


def assert_truth(dets: list[Detection], C: np.ndarray, board: BoardSpec, yaws: np.ndarray) -> None:
    for det, T, yaw in zip(dets, C, yaws, strict=True):
        assert det.ok, f"yaw {yaw:.0f} deg: {det.reason}"
        trans_mm = 1000 * translation_distance(T, det.cam_T_target)
        rot_deg = np.degrees(rotation_distance(T[:3, :3], det.cam_T_target[:3, :3]))
        assert trans_mm < MAX_TRANS_MM and rot_deg < MAX_ROT_DEG, (yaw, trans_mm, rot_deg)
        truth_px = CAMERA.project(apply_T(T, board.object_points()[det.point_ids]))
        assert np.abs(det.corners_px - truth_px).max() < 1.0, yaw  # same ids at the same corners


def _sweep(name: str, yaws: np.ndarray) -> None:
    board = BOARDS[name]
    P, C = yaw_session(board, yaws)
    dets = detections(board, C)
    if board.half_turn_symmetric:
        assert all(d.half_turn_ambiguous for d in dets)
        # per image the reading is a convention that flips with the yaw: the session decides
        turned = [1000 * translation_distance(T, d.cam_T_target) > 10 for d, T in zip(dets, C, strict=True)]
        assert any(turned) and not all(turned)
        dets = resolved(dets, P, board)
    assert_truth(dets, C, board, yaws)


@pytest.mark.parametrize("name", list(BOARDS))
def test_yaw_turns_give_the_true_target_frame_for_every_board(name: str) -> None:
    # 45 deg steps: 8 views per board (the 90 deg pairs cannot decide, the others do)
    _sweep(name, np.arange(0.0, 360.0, 45.0))


@pytest.mark.slow
@pytest.mark.parametrize("name", list(BOARDS))
def test_full_yaw_sweep_in_15_deg_steps(name: str) -> None:
    _sweep(name, np.arange(0.0, 360.0, 15.0))


def test_symmetric_boards_are_accepted_and_square_ones_refused() -> None:
    assert SYMMETRIC.half_turn_symmetric
    assert not BOARDS["chessboard"].half_turn_symmetric and not BOARDS["charuco"].half_turn_symmetric
    F, perm = SYMMETRIC.half_turn_T(), SYMMETRIC.half_turn_permutation()
    np.testing.assert_allclose(
        apply_T(F, SYMMETRIC.object_points()), SYMMETRIC.object_points()[perm], atol=1e-15
    )
    from handeye_cli.errors import InputError

    with pytest.raises(InputError, match="quarter turn"):
        BoardSpec(type="chessboard", squares_x=8, squares_y=8, square_mm=25)


def test_half_turned_is_an_exact_relabelling() -> None:
    # Noise-free corners: the other reading reprojects exactly, twice turned is the identity.
    from handeye_cli.core.pnp import pose_from_corners

    T = make_T(matrix_from_rotvec([0.2, -0.3, 2.0]), [0.02, -0.01, 0.5])
    px = CAMERA.project(apply_T(T, SYMMETRIC.object_points()))
    det = pose_from_corners(px, SYMMETRIC.point_ids(), SYMMETRIC, CAMERA)
    other = half_turned(det, SYMMETRIC)
    np.testing.assert_allclose(
        CAMERA.project(apply_T(other.cam_T_target, SYMMETRIC.object_points()[other.point_ids])),
        other.corners_px,
        atol=1e-6,
    )
    back = half_turned(other, SYMMETRIC)
    np.testing.assert_allclose(back.cam_T_target, det.cam_T_target, atol=1e-12)
    np.testing.assert_allclose(back.cov_cam_T_target, det.cov_cam_T_target, rtol=1e-9, atol=1e-30)
    # the covariance follows the relabelling: re-fitting the turned corners gives the same one
    refit = pose_from_corners(other.corners_px, other.point_ids, SYMMETRIC, CAMERA)
    np.testing.assert_allclose(refit.cam_T_target, other.cam_T_target, atol=1e-9)
    assert canonical_reading(other, SYMMETRIC).cam_T_target[0, 0] >= 0


def _random_session(n: int, configuration: str, rng: np.random.Generator, noise_deg: float = 0.2):
    X = make_T(random_rotation(rng), rng.normal(0, 0.1, 3))
    Y = make_T(random_rotation(rng), rng.normal(0, 0.5, 3))
    P = np.stack([make_T(random_rotation(rng), rng.normal(0, 0.3, 3)) for _ in range(n)])
    if configuration == "eye_in_hand":
        C = np.stack([invert_T(p @ X) @ Y for p in P])
    else:
        C = np.stack([invert_T(X) @ p @ Y for p in P])
    noise = np.stack(
        [make_T(matrix_from_rotvec(rng.normal(0, np.radians(noise_deg), 3)), np.zeros(3)) for _ in P]
    )
    return P, C @ noise


@pytest.mark.parametrize("configuration", ["eye_in_hand", "eye_to_hand"])
def test_resolver_undoes_random_half_turns(configuration: str) -> None:
    rng = np.random.default_rng(7)
    P, C = _random_session(12, configuration, rng)
    F = SYMMETRIC.half_turn_T()
    applied = rng.uniform(size=len(C)) < 0.5
    res = resolve_half_turn(np.where(applied[:, None, None], C @ F, C), P, configuration)
    assert res.decided.all() and res.n_conflicts == 0
    relative = res.rotate ^ applied
    assert relative.all() or not relative.any()  # the readings agree, up to the one global half turn
    assert "12 of 12 frames decided" in res.detail


def test_resolver_says_when_it_cannot_decide() -> None:
    rng = np.random.default_rng(8)
    P, C = _random_session(1, "eye_in_hand", rng)
    res = resolve_half_turn(C, P, "eye_in_hand")
    assert not res.decided.any() and "undecided: 1 frame(s)" in res.detail
    # a 4-DOF robot that only turns by 90 deg: both readings fit every pair
    yaws = np.array([0.0, 90.0])
    P, C = yaw_session(SYMMETRIC, yaws)
    res = resolve_half_turn(C, P, "eye_in_hand")
    assert not res.decided.any() and "no pair of the 2 frames" in res.detail


def test_stage_records_the_corner_order_and_fails_undecided_frames() -> None:
    yaws = np.arange(0.0, 360.0, 60.0)
    P, C = yaw_session(SYMMETRIC, yaws)
    F = SYMMETRIC.half_turn_T()
    px = [CAMERA.project(apply_T(T, SYMMETRIC.object_points())) for T in C]
    frames = []
    for k, (p, T) in enumerate(zip(P, C, strict=True)):
        flip = k % 2 == 1
        ids = SYMMETRIC.point_ids() if not flip else np.argsort(SYMMETRIC.half_turn_permutation())
        frames.append(
            {
                "index": k,
                "camera_id": "cam0",
                "status": "ok",
                "corners_px": px[k][ids].tolist() if flip else px[k].tolist(),
                "point_ids": SYMMETRIC.point_ids().tolist(),
                "cam_T_target": pose_to_dict(T @ F if flip else T),
                "cov_cam_T_target": np.eye(6).tolist(),
                "reproj_rms_px": 0.1,
                "base_T_flange": pose_to_dict(p),
                "corner_order": "detected",
            }
        )
    frames.append(
        {
            "index": 6,
            "camera_id": "cam1",
            "status": "ok",
            "corners_px": [],
            "point_ids": [],
            "cam_T_target": pose_to_dict(C[0]),
            "cov_cam_T_target": np.eye(6).tolist(),
            "reproj_rms_px": 0.1,
            "base_T_flange": pose_to_dict(P[0]),
        }
    )
    _resolve_half_turn(frames, SYMMETRIC, "eye_in_hand")
    orders = [f["corner_order"] for f in frames[:6]]
    assert orders in (["detected", "rotated"] * 3, ["rotated", "detected"] * 3)
    from handeye_cli.model import pose_from_dict

    poses = [pose_from_dict(f["cam_T_target"], "T") for f in frames[:6]]
    truthlike = [1000 * translation_distance(T, c) < 1e-6 for T, c in zip(poses, C, strict=True)]
    assert all(truthlike) or not any(truthlike)
    for f, T in zip(frames[:6], poses, strict=True):  # corners and ids turned with the pose
        np.testing.assert_allclose(
            CAMERA.project(apply_T(T, SYMMETRIC.object_points()[f["point_ids"]])), f["corners_px"], atol=1e-6
        )
    # cam1 saw the board once: nothing to compare it with
    assert frames[6]["status"] == "failed" and frames[6]["reason"] == "ambiguous_orientation"
    assert frames[6]["corner_order"] == "undetermined" and "at least 2" in frames[6]["detail"]


def test_visp_real_images_resolve_to_the_colours_reading() -> None:
    """ViSP (GPL, read in place): its 10x7-square board is asymmetric, so the colours fix each reading.

    Turning a random half of the frames by a half turn (what a symmetric board's detector could return)
    and resolving from the robot's pose files must restore one consistent reading. Measured: all 8
    frames decided by 27 of the 28 pairs, noise 0.15 deg, no conflicts.
    """
    folder, _ = real_data.visp_eih()
    board = BoardSpec(type="chessboard", squares_x=10, squares_y=7, square_mm=26.2, margin_mm=5.0)
    C = [det.cam_T_target for det in real_data.visp_board_detections(folder, normalise=False)]
    C = np.stack(C)
    P = real_data.visp_flange_poses(folder)
    # the half turn of this 9x6-corner grid (a permutation of its points though not of its colours)
    xy = board.object_points()[:, :2]
    centre = (xy.min(axis=0) + xy.max(axis=0)) / 2
    F = np.diag([-1.0, -1.0, 1.0, 1.0])
    F[:2, 3] = 2 * centre
    rng = np.random.default_rng(3)
    for _ in range(5):
        applied = rng.uniform(size=8) < 0.5
        res = resolve_half_turn(np.where(applied[:, None, None], C @ F, C), P, "eye_in_hand")
        assert res.decided.all() and res.n_conflicts == 0, res.detail
        relative = res.rotate ^ applied
        assert relative.all() or not relative.any(), res.detail
        assert res.noise_deg < 0.5 and res.n_decisive_pairs >= 20


@pytest.mark.slow
def test_cli_simulate_and_detect_a_symmetric_board_under_full_yaw_turns(tmp_path) -> None:
    # End to end: a 4-DOF eye-to-hand session (sample scenario, one camera, 9x7 squares, yaw +-180
    # deg) simulated and detected by the CLI gives every frame the ground truth's pose.
    # Measured (seed 1): 8/8 frames, 3 detected + 5 rotated, worst 0.08 mm / 0.01 deg.
    import subprocess
    import sys

    import yaml

    from handeye_cli.model import pose_from_dict

    text = (
        Path(__file__).resolve().parents[2] / "sample_data" / "e2h_parallel4" / "scenario.yaml"
    ).read_text()
    text = text[: text.index("  - camera_id: cam1")] + text[text.index("board:") :]
    text = text.replace("squares_x: 8, squares_y: 7", "squares_x: 9, squares_y: 7")
    text = text.replace("[-0.1, -0.0875, -0.045]", "[-0.1125, -0.0875, -0.045]")
    text = text.replace("yaw_range_deg: [-60.0, 60.0]", "yaw_range_deg: [-180.0, 180.0]").replace(
        "n_poses: 15", "n_poses: 8"
    )
    (tmp_path / "sym.yaml").write_text(text)
    cli = [sys.executable, "-m", "handeye_cli"]
    subprocess.run(
        [*cli, "simulate", "sym.yaml", "-o", "sym.mcap", "--seed", "1", "-q"], cwd=tmp_path, check=True
    )
    subprocess.run([*cli, "detect", "sym.mcap", "-o", "det.yaml", "-j", "1", "-q"], cwd=tmp_path, check=True)
    det = yaml.safe_load((tmp_path / "det.yaml").read_text())
    truth = yaml.safe_load((tmp_path / "sym.ground_truth.yaml").read_text())
    orders = set()
    for f, g in zip(det["frames"], truth["frames"], strict=True):
        assert f["status"] == "ok"
        orders.add(f["corner_order"])
        T, G = pose_from_dict(f["cam_T_target"], "T"), pose_from_dict(g["cam_T_target"]["cam0"], "G")
        assert (
            1000 * translation_distance(T, G) < 0.5
            and np.degrees(rotation_distance(T[:3, :3], G[:3, :3])) < 0.1
        )
    assert orders == {"detected", "rotated"}
