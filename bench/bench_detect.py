"""`handeye detect` against the bare loop labs write, on the same simulated chessboard images.

The bare loop is ``cv2.findChessboardCorners`` (default flags) + ``cv2.cornerSubPix`` (11x11,
30 iterations, 0.001) + ``cv2.solvePnP``, decoding included (the recording reader's
``frame.decode()``), one process, OpenCV held to one thread. ``handeye detect`` is the CLI,
start-up, decoding, re-indexing, refinement, PnP covariance and writing the artefact included,
with ``-j 1`` and ``-j 2``. Both are timed by wall clock and by CPU seconds (user + system: on a
shared machine the CPU time is the steadier figure); corner error is the RMS distance, px, of
the detected corners from the simulator's true projections (the bare loop's corners are given
their best-fitting grid order, which the bare loop itself does not know).

Usage: ``python bench/bench_detect.py [--n 200] [--work DIR]``; DIR keeps the rendered recording
(rendering 200 images at 1280x960 takes minutes) so a second run reuses it. Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
EXE = str(Path(sys.executable).with_name("handeye"))
BOARD = {"type": "chessboard", "squares_x": 8, "squares_y": 7, "square_mm": 30.0, "margin_mm": 20.0}


def make_recording(work: Path, n: int) -> tuple[Path, Path]:
    """``n`` simulated 1280x960 images of the chessboard (sample scenario eih_arm6_stereo, cam0 only)."""
    from handeye_cli.io.artefact import read_artefact
    from handeye_cli.io.yaml_codec import dump

    rec, truth = work / f"rec{n}.mcap", work / f"rec{n}.ground_truth.yaml"
    if rec.exists() and truth.exists():
        return rec, truth
    doc = read_artefact(ROOT / "sample_data/eih_arm6_stereo/scenario.yaml", "scenario")
    doc["robot"] = {**doc["robot"], "n_poses": n}
    doc["cameras"] = doc["cameras"][:1]
    doc["board"] = BOARD
    scen = work / f"scenario{n}.yaml"
    scen.write_bytes(dump(doc))
    subprocess.run(
        [EXE, "simulate", str(scen), "-o", str(rec), "--ground-truth", str(truth), "-q"], check=True
    )
    return rec, truth


def true_corners(truth_path: Path, camera, board) -> list[np.ndarray]:
    """Per frame, the true pixels of every board point, (N, 2), in point id order."""
    from handeye_cli.core.se3 import apply_T
    from handeye_cli.io.artefact import read_artefact
    from handeye_cli.model import pose_from_dict

    doc = read_artefact(truth_path, "ground_truth")
    obj = board.object_points()
    return [
        camera.project(apply_T(pose_from_dict(f["cam_T_target"]["cam0"], "cam_T_target"), obj))
        for f in doc["frames"]
    ]


def bare_loop(rec: Path, board) -> tuple[float, float, list[np.ndarray | None]]:
    """(wall s, CPU s, corners per frame or None) of the lab loop over the recording's images."""
    import cv2

    from handeye_cli.io.readers import open_recording

    cv2.setNumThreads(1)
    recording = open_recording(rec)
    cam = recording.cameras["cam0"]
    K, dist = np.asarray(cam.K), np.asarray(cam.dist)
    pattern = (board.squares_x - 1, board.squares_y - 1)
    obj = board.object_points().astype(np.float32)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
    frames = list(recording.image_frames())
    out: list[np.ndarray | None] = []
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for frame in frames:
        img = frame.decode()
        grey = img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
        found, corners = cv2.findChessboardCorners(grey, pattern, None)
        if not found:
            out.append(None)
            continue
        corners = cv2.cornerSubPix(grey, corners, (11, 11), (-1, -1), criteria)
        cv2.solvePnP(obj, corners, K, dist)
        out.append(corners.reshape(-1, 2).astype(float))
    return time.perf_counter() - wall0, time.process_time() - cpu0, out


def in_process(rec: Path, board) -> tuple[float, float, list]:
    """(wall s, CPU s, (corners, ids) per frame) of handeye's per-frame path alone: decode + detect_board."""
    import cv2

    from handeye_cli.core.detect import detect_board
    from handeye_cli.io.readers import open_recording

    cv2.setNumThreads(1)
    recording = open_recording(rec)
    cam = recording.cameras["cam0"]
    frames = list(recording.image_frames())
    out = []
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for frame in frames:
        det = detect_board(frame.decode(), board, cam)
        out.append((det.corners_px, det.point_ids) if det.ok else None)
    return time.perf_counter() - wall0, time.process_time() - cpu0, out


def run_cli(rec: Path, board_yaml: Path, out: Path, jobs: int) -> tuple[float, float]:
    """(wall s, CPU s of the CLI and its workers) of one ``handeye detect`` run, start-up included."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    args = [EXE, "detect", str(rec), "--board", str(board_yaml), "-o", str(out), "-j", str(jobs), "-q"]
    subprocess.run(args, check=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def corner_error(found: list[tuple[np.ndarray, np.ndarray] | None], truth: list[np.ndarray]) -> tuple:
    """(frames found, RMS px over all their corners) of (corners, ids) per frame against the truth."""
    sq = [np.sum((c - truth[k][ids]) ** 2, axis=1) for k, f in enumerate(found) if f for c, ids in [f]]
    return len(sq), float(np.sqrt(np.mean(np.concatenate(sq)))) if sq else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200)
    parser.add_argument("--work", type=Path, default=None)
    args = parser.parse_args()
    from handeye_cli.convert import board_from_dict
    from handeye_cli.core.reindex import _grid_symmetries
    from handeye_cli.io.artefact import read_artefact
    from handeye_cli.io.readers import open_recording
    from handeye_cli.io.yaml_codec import dump

    board = board_from_dict(BOARD)
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        rec, truth_path = make_recording(work, args.n)
        truth = true_corners(truth_path, open_recording(rec).cameras["cam0"], board)
        board_yaml = work / "board.yaml"
        board_yaml.write_bytes(dump(BOARD))
        rows = []
        wall, cpu, corners = bare_loop(rec, board)
        # the bare loop does not know the target frame: give it its best grid order
        perms = _grid_symmetries(board.object_points()[:, :2])
        bare = [
            None
            if c is None
            else min(((c, p) for p in perms), key=lambda cp: np.sum((cp[0] - truth[k][cp[1]]) ** 2))
            for k, c in enumerate(corners)
        ]
        rows.append(
            (
                "bare loop (classic + cornerSubPix + solvePnP), 1 process",
                wall,
                cpu,
                *corner_error(bare, truth),
            )
        )
        wall, cpu, found = in_process(rec, board)
        name = "handeye per-frame path in-process (decode + detect_board), 1 process"
        rows.append((name, wall, cpu, *corner_error(found, truth)))
        finders: dict[str, int] = {}
        for jobs in (1, 2):
            out = work / f"det{jobs}.yaml"
            wall, cpu = run_cli(rec, board_yaml, out, jobs)
            frames = read_artefact(out, "detections")["frames"]
            found = [
                (np.asarray(f["corners_px"]), np.asarray(f["point_ids"])) if f["status"] == "ok" else None
                for f in frames
            ]
            rows.append(
                (f"handeye detect -j {jobs} (CLI, start-up included)", wall, cpu, *corner_error(found, truth))
            )
            if jobs == 1:
                for f in frames:
                    finders[f.get("finder", "-")] = finders.get(f.get("finder", "-"), 0) + 1
    n = args.n
    print(f"## detect: {n} simulated chessboard images, 1280x960, {os.cpu_count()} cores (same run)\n")
    print("| what | wall (s) | frames/s | CPU (s) | frames per CPU-s | found | corner RMS vs truth (px) |")
    print("|---|---|---|---|---|---|---|")
    for name, wall, cpu, n_found, err in rows:
        if "-j 2" in name:  # its workers are children of the forkserver, which nobody waits for
            print(f"| {name} | {wall:.2f} | {n / wall:.1f} | n/a | n/a | {n_found}/{n} | {err:.4f} |")
            continue
        print(
            f"| {name} | {wall:.2f} | {n / wall:.1f} | {cpu:.2f} | {n / cpu:.1f} | {n_found}/{n} | {err:.4f} |"
        )
    base_wall, base_cpu = rows[0][1], rows[0][2]
    print()
    for name, wall, cpu, *_ in rows[1:]:
        per_cpu = "" if "-j 2" in name else f", {base_cpu / cpu:.2f}x per CPU-second"
        print(f"- {name}: throughput {base_wall / wall:.2f}x the bare loop's by wall clock{per_cpu}")
    print(
        f"- finders used by handeye detect -j 1: {', '.join(f'{k} {v}' for k, v in sorted(finders.items()))}"
    )


if __name__ == "__main__":
    main()
