"""`handeye detect` against the bare loop labs write, on the same simulated chessboard images.

The bare loop is ``cv2.findChessboardCorners`` (default flags) + ``cv2.cornerSubPix`` (11x11,
30 iterations, 0.001) + ``cv2.solvePnP``, decoding included (the recording reader's
``frame.decode()``), OpenCV held to one thread, on 1 process and on 2 (each the loop over half the
frames, started together). ``handeye detect`` is the CLI, start-up, reading, decoding,
re-indexing, refinement, PnP covariance and writing the artefact included, with ``-j 1`` and
``-j 2``. Everything is timed by wall clock and by CPU seconds (user + system, the CLI's workers
included: this process becomes the child subreaper on Linux, so the fork server and its workers
are waited for here; on a shared machine the CPU time is the steadier figure). Corner error is
the RMS distance, px, of the detected corners from the simulator's true projections (the bare
loop's corners are given their best-fitting grid order, which the bare loop itself does not know).

The bare loop gets its frames already read out of the MCAP; a lab's script does not. So the same
JPEG files are also written as a lab's folder (``images/``, ``poses/`` 4x4 text files,
``camera.yaml``), and the lab script (``cv2.imread`` + the bare loop) runs on it as its own process,
start-up, imports and file reading timed, against ``handeye detect FOLDER``: the like-for-like
comparison of what a user runs from the shell.

Usage: ``python bench/bench_detect.py [--n 200] [--work DIR]``; DIR keeps the rendered recording
(rendering 200 images at 1280x960 takes minutes) so a second run reuses it. Prints Markdown.
"""

from __future__ import annotations

import argparse
import ctypes
import json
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


def make_folder(rec: Path, truth_path: Path, work: Path) -> Path:
    """The recording's JPEG files as a lab's folder: ``images/img_NNNN.jpg``, ``poses/pose_NNNN.txt`` (4x4
    base_T_flange, m, as ``np.savetxt`` writes) and ``camera.yaml`` (OpenCV FileStorage intrinsics), once."""
    import cv2

    from handeye_cli.io.artefact import read_artefact
    from handeye_cli.io.readers import open_recording
    from handeye_cli.model import pose_from_dict

    folder = work / f"folder{rec.stem}"
    if (folder / "camera.yaml").exists():
        return folder
    (folder / "images").mkdir(parents=True, exist_ok=True)
    (folder / "poses").mkdir(exist_ok=True)
    recording = open_recording(rec)
    frames = [f for f in recording.image_frames() if f.camera_id == "cam0"]
    truth = read_artefact(truth_path, "ground_truth")["frames"]
    for k, (frame, t) in enumerate(zip(frames, truth, strict=True)):
        (folder / "images" / f"img_{k:04d}.jpg").write_bytes(bytes(memoryview(frame.data).cast("B")))
        np.savetxt(
            folder / "poses" / f"pose_{k:04d}.txt", pose_from_dict(t["base_T_flange"], "base_T_flange")
        )
    cam = recording.cameras["cam0"]
    fs = cv2.FileStorage(str(folder / "camera.tmp.yaml"), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", cam.width_px)
    fs.write("image_height", cam.height_px)
    fs.write("camera_matrix", np.asarray(cam.K))
    fs.write("distortion_coefficients", np.asarray(cam.dist).reshape(1, -1))
    fs.release()
    (folder / "camera.tmp.yaml").rename(folder / "camera.yaml")
    return folder


LAB = "lab script on the folder of JPEG files (own process: start-up, imports and reading included),"
FOLDER_CLI = "handeye detect FOLDER (the same JPEG files; CLI, start-up included)"
#: The lab script on a folder, as its own process: start-up, imports and reading the files timed too.
LAB_SCRIPT = """
import glob, sys, time
t0 = time.perf_counter()
import cv2, numpy as np
cv2.setNumThreads(1)
folder, k, m = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
fs = cv2.FileStorage(folder + "/camera.yaml", cv2.FILE_STORAGE_READ)
K, dist = fs.getNode("camera_matrix").mat(), fs.getNode("distortion_coefficients").mat()
sx, sy, sq = (int(v) for v in sys.argv[4:7])
pattern = (sx - 1, sy - 1)
obj = np.zeros((pattern[0] * pattern[1], 3), np.float32)
obj[:, :2] = np.mgrid[0 : pattern[0], 0 : pattern[1]].T.reshape(-1, 2) * sq / 1000.0
criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
found = 0
for name in sorted(glob.glob(folder + "/images/*.jpg"))[k::m]:
    grey = cv2.imread(name, cv2.IMREAD_GRAYSCALE)
    ok, corners = cv2.findChessboardCorners(grey, pattern, None)
    if ok:
        corners = cv2.cornerSubPix(grey, corners, (11, 11), (-1, -1), criteria)
        cv2.solvePnP(obj, corners, K, dist)
        found += 1
print(found)
"""


def lab_script(folder: Path, jobs: int) -> tuple[float, float]:
    """(wall s, CPU s) of the lab script on the folder, ``jobs`` processes at once, start-up included."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    spec = [str(BOARD["squares_x"]), str(BOARD["squares_y"]), str(int(BOARD["square_mm"]))]
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", LAB_SCRIPT, str(folder), str(k), str(jobs), *spec],
            stdout=subprocess.DEVNULL,
        )
        for k in range(jobs)
    ]
    for proc in procs:
        proc.wait()
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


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


def bare_loop(rec: Path, board, part: tuple[int, int] = (0, 1), go=None) -> tuple[float, float, list]:
    """(wall s, CPU s, corners per frame or None) of the lab loop over the recording's images.

    ``part = (k, m)``: only frames ``k, k + m, ...``; ``go``: called after reading, before timing.
    """
    import cv2

    from handeye_cli.io.readers import open_recording

    cv2.setNumThreads(1)
    recording = open_recording(rec)
    cam = recording.cameras["cam0"]
    K, dist = np.asarray(cam.K), np.asarray(cam.dist)
    pattern = (board.squares_x - 1, board.squares_y - 1)
    obj = board.object_points().astype(np.float32)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
    frames = list(recording.image_frames())[part[0] :: part[1]]
    if go is not None:
        go()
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


def bare_loop_processes(rec: Path, jobs: int) -> tuple[float, float, list]:
    """The bare loop on ``jobs`` processes (``--bare-part``), each over every ``jobs``-th frame.

    Each reads its frames, says so, and waits for the word to go; the wall time runs from that
    word to the last one's end, the CPU time is the sum of the loops'.
    """
    procs = [
        subprocess.Popen(
            [sys.executable, __file__, "--bare-part", f"{k}/{jobs}", "--recording", str(rec)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        for k in range(jobs)
    ]
    for proc in procs:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
    t0 = time.perf_counter()
    for proc in procs:
        assert proc.stdin is not None
        proc.stdin.write("go\n")
        proc.stdin.flush()
    results = [json.loads(proc.communicate()[0]) for proc in procs]
    wall = time.perf_counter() - t0
    corners: list = [None] * sum(len(r["corners"]) for r in results)
    for k, r in enumerate(results):
        corners[k::jobs] = [None if c is None else np.asarray(c) for c in r["corners"]]
    return wall, sum(r["cpu"] for r in results), corners


def _bare_part(spec: str, rec: Path) -> None:
    """Child of ``bare_loop_processes``: its share of the loop, reported as JSON on stdout."""
    from handeye_cli.convert import board_from_dict

    k, m = (int(x) for x in spec.split("/"))

    def go() -> None:
        print("ready", flush=True)
        sys.stdin.readline()

    wall, cpu, corners = bare_loop(rec, board_from_dict(BOARD), (k, m), go)
    out = [None if c is None else c.tolist() for c in corners]
    print(json.dumps({"wall": wall, "cpu": cpu, "corners": out}))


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


def _become_subreaper() -> bool:
    """Adopt orphaned descendants (Linux ``PR_SET_CHILD_SUBREAPER``), so their CPU time reaches us."""
    try:
        return ctypes.CDLL(None, use_errno=True).prctl(36, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _children() -> set[int]:
    """Our child processes' ids (Linux ``/proc``; empty elsewhere)."""
    pids: set[int] = set()
    for listing in Path("/proc/self/task").glob("*/children"):
        pids.update(int(pid) for pid in listing.read_text().split())
    return pids


def _reap_orphans(known: set[int]) -> None:
    """Wait for the descendants adopted since ``known`` was taken (the CLI's fork server, which
    waited for its workers), so that their CPU time reaches ``RUSAGE_CHILDREN``; others stay."""
    for pid in _children() - known:
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass


def run_cli(rec: Path, board_yaml: Path, out: Path, jobs: int, extra: list[str] = ()) -> tuple[float, float]:
    """(wall s, CPU s of the CLI and its workers) of one ``handeye detect`` run, start-up included."""
    known = _children()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    args = [
        EXE,
        "detect",
        str(rec),
        "--board",
        str(board_yaml),
        "-o",
        str(out),
        "-j",
        str(jobs),
        "-q",
        *extra,
    ]
    subprocess.run(args, check=True)
    wall = time.perf_counter() - t0
    _reap_orphans(known)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def corner_error(found: list[tuple[np.ndarray, np.ndarray] | None], truth: list[np.ndarray]) -> tuple:
    """(frames found, RMS px over all their corners) of (corners, ids) per frame against the truth."""
    sq = [np.sum((c - truth[k][ids]) ** 2, axis=1) for k, f in enumerate(found) if f for c, ids in [f]]
    return len(sq), float(np.sqrt(np.mean(np.concatenate(sq)))) if sq else float("nan")


def _measure(
    rec: Path, truth_path: Path, board, board_yaml: Path, work: Path, truth, best_order, finders: dict
) -> list:
    """One round of every measurement: rows (name, processes, wall s, CPU s, found, RMS px)."""
    from handeye_cli.io.artefact import read_artefact

    rows = []
    wall, cpu, corners = bare_loop(rec, board)
    rows.append(("bare loop, 1 process", 1, wall, cpu, *corner_error(best_order(corners), truth)))
    wall, cpu, corners = bare_loop_processes(rec, 2)
    rows.append(("bare loop, 2 processes", 2, wall, cpu, *corner_error(best_order(corners), truth)))
    wall, cpu, found = in_process(rec, board)
    name = "handeye per-frame path in-process (decode + detect_board), 1 process"
    rows.append((name, 1, wall, cpu, *corner_error(found, truth)))
    folder = make_folder(rec, truth_path, work)
    for jobs in (1, 2):
        wall, cpu = lab_script(folder, jobs)
        rows.append(
            (f"{LAB} {jobs} process{'es' if jobs > 1 else ''}", jobs, wall, cpu, len(truth), float("nan"))
        )
    for jobs in (1, 2):
        out = work / f"det_folder{jobs}.yaml"
        wall, cpu = run_cli(folder, board_yaml, out, jobs, ["--configuration", "eye_in_hand"])
        found = _found(read_artefact(out, "detections")["frames"])
        rows.append((f"{FOLDER_CLI} -j {jobs}", jobs, wall, cpu, *corner_error(found, truth)))
    for jobs in (1, 2):
        out = work / f"det{jobs}.yaml"
        wall, cpu = run_cli(rec, board_yaml, out, jobs)
        frames = read_artefact(out, "detections")["frames"]
        found = _found(frames)
        rows.append(
            (
                f"handeye detect -j {jobs} (CLI, start-up included)",
                jobs,
                wall,
                cpu,
                *corner_error(found, truth),
            )
        )
        if jobs == 1:
            finders.clear()
            for f in frames:
                finders[f.get("finder", "-")] = finders.get(f.get("finder", "-"), 0) + 1
    return rows


def _found(frames: list[dict]) -> list:
    """(corners, ids) per detections frame, None where the board was not found."""
    return [
        (np.asarray(f["corners_px"]), np.asarray(f["point_ids"])) if f["status"] == "ok" else None
        for f in frames
    ]


def _keep_least(best: list, new: list) -> list:
    """Per row, the least wall and the least CPU time over the rounds (the least disturbed by other load)."""
    if not best:
        return new
    return [(*b[:2], min(b[2], r[2]), min(b[3], r[3]), *r[4:]) for b, r in zip(best, new, strict=True)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200)
    parser.add_argument("--work", type=Path, default=None)
    parser.add_argument("--repeat", type=int, default=1, help="rounds; each row keeps its least times")
    parser.add_argument("--bare-part", default=None, help=argparse.SUPPRESS)  # k/m: a child's share
    parser.add_argument("--recording", type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.bare_part:
        _bare_part(args.bare_part, args.recording)
        return
    from handeye_cli.convert import board_from_dict
    from handeye_cli.core.reindex import _grid_symmetries
    from handeye_cli.io.readers import open_recording
    from handeye_cli.io.yaml_codec import dump

    counted = _become_subreaper()
    board = board_from_dict(BOARD)
    perms = _grid_symmetries(board.object_points()[:, :2])
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        rec, truth_path = make_recording(work, args.n)
        truth = true_corners(truth_path, open_recording(rec).cameras["cam0"], board)
        board_yaml = work / "board.yaml"
        board_yaml.write_bytes(dump(BOARD))

        def best_order(corners: list) -> list:
            # the bare loop does not know the target frame: give it its best grid order
            return [
                None
                if c is None
                else min(((c, p) for p in perms), key=lambda cp: np.sum((cp[0] - truth[k][cp[1]]) ** 2))
                for k, c in enumerate(corners)
            ]

        rows: list[tuple] = []
        finders: dict[str, int] = {}
        for _ in range(args.repeat):
            rows = _keep_least(
                rows, _measure(rec, truth_path, board, board_yaml, work, truth, best_order, finders)
            )
    n = args.n
    if not counted:
        rows = [
            (*row[:3], float("nan"), *row[4:]) if row[0].startswith("handeye detect") else row for row in rows
        ]
    rounds = f", least of {args.repeat} rounds" if args.repeat > 1 else ""
    print(
        f"## detect: {n} simulated chessboard images, 1280x960, {os.cpu_count()} cores (same run{rounds})\n"
    )
    print("| what | wall (s) | frames/s | CPU (s) | frames per CPU-s | found | corner RMS vs truth (px) |")
    print("|---|---|---|---|---|---|---|")
    for name, _, wall, cpu, n_found, err in rows:
        err_text = "-" if err != err else f"{err:.4f}"  # the lab script's corners are not kept
        print(
            f"| {name} | {wall:.2f} | {n / wall:.1f} | {cpu:.2f} | {n / cpu:.1f} | {n_found}/{n} | {err_text} |"
        )
    bare = {jobs: (wall, cpu) for name, jobs, wall, cpu, *_ in rows if name.startswith("bare")}
    lab = {jobs: (wall, cpu) for name, jobs, wall, cpu, *_ in rows if name.startswith(LAB)}
    print()
    for name, jobs, wall, cpu, *_ in rows:
        if name.startswith(("bare", LAB)):
            continue
        base_wall, base_cpu = (lab if name.startswith(FOLDER_CLI) else bare)[jobs]
        against = "lab script" if name.startswith(FOLDER_CLI) else "bare loop"
        print(
            f"- {name}: {base_cpu / cpu:.2f}x the {against}'s throughput per CPU-second, "
            f"{base_wall / wall:.2f}x by wall clock ({against} on {jobs} process{'es' if jobs > 1 else ''})"
        )
    by_name = {name: (wall, cpu) for name, _, wall, cpu, *_ in rows}
    j1, j2 = (
        by_name["handeye detect -j 1 (CLI, start-up included)"],
        by_name["handeye detect -j 2 (CLI, start-up included)"],
    )
    print(
        f"- 2 processes against 1, by wall clock: handeye detect {j1[0] / j2[0]:.2f}x, bare loop "
        f"{bare[1][0] / bare[2][0]:.2f}x (what the machine gave); CPU-s -j 2 / -j 1: {j2[1] / j1[1]:.2f}"
    )
    print(
        f"- finders used by handeye detect -j 1: {', '.join(f'{k} {v}' for k, v in sorted(finders.items()))}"
    )
    if not counted:
        print("- CPU of the CLI's workers not counted: no child subreaper on this system")


if __name__ == "__main__":
    main()
