"""`handeye detect` on folders as labs write them: no stamps, ViSP and Doosan sessions, frame sources."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from handeye_cli.core import se3
from handeye_cli.io.artefact import read_artefact
from handeye_cli.model import pose_from_dict
from tests.cli.conftest import run_cli
from tests.real_data import require, visp_flange_poses

CHESSBOARD = {"type": "chessboard", "squares_x": 9, "squares_y": 6, "square_mm": 20.0}


def chessboard_image(squares=(9, 6), px=24, margin=40) -> np.ndarray:
    """A fronto-parallel chessboard, slightly blurred (OpenCV finds its inner corners)."""
    h, w = squares[1] * px + 2 * margin, squares[0] * px + 2 * margin
    img = np.full((h, w), 255, np.uint8)
    for j in range(squares[1]):
        for i in range(squares[0]):
            if (i + j) % 2 == 0:
                img[margin + j * px : margin + (j + 1) * px, margin + i * px : margin + (i + 1) * px] = 0
    return cv2.GaussianBlur(img, (3, 3), 0.8)


def unstamped_folder(tmp_path: Path, stamps: bool) -> Path:
    """Three images of a board and three robot poses 100 mm apart; stamped 1 s apart, or not at all."""
    folder = tmp_path / "session"
    img = chessboard_image()
    (folder / "images").mkdir(parents=True)
    for n in range(3):
        cv2.imwrite(str(folder / "images" / f"img{n}.png"), img)
    h, w = img.shape
    K = [[400.0, 0, w / 2], [0, 400.0, h / 2], [0, 0, 1]]
    np.savez(folder / "intrinsics.npz", K=np.array(K), D=np.zeros(5))
    poses = []
    for n in range(3):
        entry: dict = {
            "base_T_flange": {"translation_m": [0.4 + 0.1 * n, 0.0, 0.5], "quat_xyzw": [1, 0, 0, 0]}
        }
        if stamps:
            entry["stamp_ns"] = n * 1_000_000_000
        poses.append(entry)
    (folder / "poses.yaml").write_text(yaml.safe_dump({"poses": poses}))
    (tmp_path / "board.yaml").write_text(yaml.safe_dump(CHESSBOARD))
    return folder


def detect(folder: Path, board: Path, out: Path, *extra: str):
    args = ["detect", str(folder), "--board", str(board), "--configuration", "eye_in_hand", "-o", str(out)]
    return run_cli([*args, "-j", "1", *extra])


def test_a_folder_without_stamps_is_static_with_timing_unknown(tmp_path):
    out = tmp_path / "det.yaml"
    result = detect(unstamped_folder(tmp_path, stamps=False), tmp_path / "board.yaml", out)
    assert result.exit_code == 0, result.stderr
    det = read_artefact(out, "detections")  # schema-valid with the new fields
    frames = det["frames"]
    assert [f["status"] for f in frames] == ["ok"] * 3
    assert all(f["moving"] is False and f["timing"] == "unknown" for f in frames)
    assert [f["source"] for f in frames] == [
        {"file": f"images/img{n}.png", "robot_pose": f"poses.yaml [{n}]"} for n in range(3)
    ]
    assert "no time stamps: static, timing unknown" in result.stderr
    # the same poses, stamped 1 s apart: 100 mm/s between them, so every frame was taken moving
    out2 = tmp_path / "det2.yaml"
    stamped = detect(unstamped_folder(tmp_path / "b", stamps=True), tmp_path / "b" / "board.yaml", out2)
    assert stamped.exit_code == 0, stamped.stderr
    frames = read_artefact(out2, "detections")["frames"]
    assert all(f["moving"] is True and "timing" not in f for f in frames)
    assert [f["source"] for f in frames] == [{"file": f"images/img{n}.png"} for n in range(3)]
    # and no clock offset can be estimated from invented stamps
    refused = detect(
        unstamped_folder(tmp_path / "c", stamps=False),
        tmp_path / "c" / "board.yaml",
        tmp_path / "det3.yaml",
        "--estimate-time-offset",
    )
    assert refused.exit_code == 2 and "drop --estimate-time-offset" in refused.stderr


def test_visp_session_through_the_cli(tmp_path):
    folder = require("visp-eye-in-hand-2022")
    board = tmp_path / "board.yaml"  # 9x6 inner corners, 26.2 mm (PROVENANCE.md)
    board.write_text(
        yaml.safe_dump({"type": "chessboard", "squares_x": 10, "squares_y": 7, "square_mm": 26.2})
    )
    out = tmp_path / "det.yaml"
    result = detect(folder, board, out)
    assert result.exit_code == 0, result.stderr
    frames = read_artefact(out, "detections")["frames"]
    expected = visp_flange_poses(folder)
    assert len(frames) == 8
    for i, f in enumerate(frames, start=1):
        assert f["source"] == {"file": f"image-{i}.png", "robot_pose": f"pose_fPe_{i}.yaml"}
        assert f["moving"] is False and f["timing"] == "unknown"
        np.testing.assert_allclose(pose_from_dict(f["base_T_flange"], "P"), expected[i - 1], atol=1e-12)


@pytest.mark.slow
def test_doosan_session_through_the_cli(tmp_path):
    """25 s: 29 colour 1280x720 images; detection quality is tested elsewhere (overlays)."""
    folder = require("doosan-charuco-eye-in-hand")
    board = tmp_path / "board.yaml"  # PROVENANCE.md: ChArUco 7x5 squares, 30 mm, 22 mm markers, DICT_4X4_50
    spec = {"type": "charuco", "squares_x": 7, "squares_y": 5, "square_mm": 30.0, "marker_mm": 22.0}
    board.write_text(yaml.safe_dump({**spec, "dictionary": "DICT_4X4_50"}))
    out = tmp_path / "det.yaml"
    result = detect(folder, board, out)
    assert "robot translations read as mm" in result.stderr
    assert result.exit_code == 0, result.stderr
    frames = read_artefact(out, "detections")["frames"]
    assert len(frames) == 29
    for f in frames:
        name = f["source"]["file"]
        number = name[len("images/img_") : -len(".png")]
        assert f["source"] == {"file": f"images/img_{number}.png", "robot_pose": f"poses/pose_{number}.txt"}
        assert f["moving"] is False and f["timing"] == "unknown"
        stored = np.loadtxt(folder / f["source"]["robot_pose"])
        P = pose_from_dict(f["base_T_flange"], "P")
        np.testing.assert_allclose(P[:3, 3], stored[:3, 3] / 1e3, rtol=0, atol=1e-9)
        assert np.rad2deg(se3.rotation_distance(P[:3, :3], stored[:3, :3])) < 1e-3
