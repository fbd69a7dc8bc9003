"""`make bench`: speed and accuracy claims, measured in this run, next to OpenCV.

Prints Markdown tables on stdout. Nothing here is asserted: the numbers are
the claim, and they are measured on the machine that prints them.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_startup() -> None:
    exe = Path(sys.executable).with_name("handeye")
    runs = [
        _median_time(lambda: subprocess.run([str(exe), "--help"], check=True, capture_output=True), repeat=7),
        _median_time(
            lambda: subprocess.run([str(exe), "--version"], check=True, capture_output=True), repeat=7
        ),
    ]
    probe = (
        "import sys, handeye_cli.cli.app; "
        "print(sorted(m for m in ('cv2', 'scipy', 'mcap', 'matplotlib') if m in sys.modules))"
    )
    heavy = subprocess.run(
        [sys.executable, "-c", probe], check=True, capture_output=True, text=True
    ).stdout.strip()
    print("## CLI start-up (median of 7 runs)\n")
    print("| command | time (ms) |\n|---|---|")
    print(f"| handeye --help | {runs[0] * 1e3:.0f} |")
    print(f"| handeye --version | {runs[1] * 1e3:.0f} |")
    print(f"\nheavy modules imported by the CLI at start-up: {heavy}\n")


def bench_render() -> None:
    from handeye_cli.convert import scenario_from_dict
    from handeye_cli.core import simulate as sim
    from handeye_cli.core.render import render_view
    from handeye_cli.io.artefact import read_artefact

    print("## Renderer (one frame, median of 3)\n")
    print("| camera | size (px) | time (s) |\n|---|---|---|")
    doc = read_artefact(ROOT / "sample_data/e2h_parallel4/scenario.yaml", "scenario")
    sc = scenario_from_dict(doc, "scenario.yaml")
    ses = sim.simulate_session(sc, np.random.default_rng(0))
    texture, texture_T = sc.board.render_texture(px_per_mm=8.0)
    frame = ses.frames[0]
    for cam in sc.cameras:
        rng = np.random.default_rng(0)
        bits = 16 if cam.camera_id == "cam1" else 8
        t = _median_time(
            lambda cam=cam, rng=rng, bits=bits: render_view(
                cam, frame.cam_T_target[cam.camera_id], sc.board, texture, texture_T, rng=rng, bit_depth=bits
            ),
            repeat=3,
        )
        print(f"| {cam.camera_id} | {cam.width_px}x{cam.height_px} | {t:.2f} |")
    print()


def _poses(scenario: str, n: int, seed: int, covariances: bool = False):
    """Pose-level session from a sample scenario with ``n`` poses: (pose arrays, truth X, Y, constraints).

    ``covariances``: the arrays carry cam0's PnP covariance per pose (a simulated pose set has none).
    """
    from handeye_cli.io.artefact import read_artefact
    from handeye_cli.stages import simulate as sim_stage
    from handeye_cli.stages.solve import merged_constraints, pose_arrays

    doc = read_artefact(ROOT / "sample_data" / scenario / "scenario.yaml", "scenario")
    doc["robot"] = {**doc["robot"], "n_poses": n}
    sess = sim_stage.run(doc, source=scenario, seed=seed)
    ps = sim_stage.poseset_doc(sess, {})
    a = pose_arrays(ps, scenario)
    sc = sess.session.scenario
    if covariances:
        a = replace(a, cov_cam_T_target=_pnp_covariances(ps, sc, a.indices))
    return a, sc.X, sc.Y, merged_constraints(ps, None)[0]


def _pnp_covariances(ps: dict, scenario, indices) -> np.ndarray:
    """cam0's PnP covariance per pose as `detect` writes it (core/pnp.py pose_from_corners), (N, 6, 6)."""
    from handeye_cli.core.pnp import pose_from_corners

    camera = next(c for c in scenario.cameras if c.camera_id == "cam0")
    frames = {f["index"]: f for f in ps["frames"]}
    out = []
    for i in indices:
        obs = next(o for o in frames[i]["observations"] if o["camera_id"] == "cam0")
        det = pose_from_corners(
            np.array(obs["corners_px"]), np.array(obs["point_ids"]), scenario.board, camera
        )
        out.append(det.cov_cam_T_target)
    return np.array(out)


def _err(A: np.ndarray, B: np.ndarray) -> tuple[float, float]:
    from handeye_cli.core import se3

    return float(np.rad2deg(se3.rotation_distance(A[:3, :3], B[:3, :3]))), float(
        se3.translation_distance(A, B) * 1e3
    )


def bench_solvers() -> None:
    from handeye_cli.core.solve import solve
    from handeye_cli.core.solve.opencv import opencv_hand_eye

    methods = ("tsai", "park", "horaud", "andreff", "daniilidis")
    print("## Linear solvers, 6-DOF eye-in-hand (sample scenario eih_arm6_stereo, 0.3 px corners,")
    print("## 0.2 mm / 0.02 deg robot noise), per call, same pose pairs for both\n")
    print(
        "| poses | method | handeye (ms) | OpenCV (ms) | ratio | handeye X error (deg / mm) | OpenCV X error (deg / mm) |"
    )
    print("|---|---|---|---|---|---|---|")
    for n in (10, 20, 50, 200):
        a, X_true, _, _ = _poses("eih_arm6_stereo", n, seed=n)
        P, C, cfg = a.base_T_flange, a.cam_T_target, a.configuration
        repeat = 20 if n <= 50 else 5
        for m in ("kronecker", *methods):
            t_ours = _median_time(lambda m=m, P=P, C=C, cfg=cfg: solve(P, C, cfg, solver=m), repeat)
            X = solve(P, C, cfg, solver=m).X
            ours = "{:.3f} / {:.2f}".format(*_err(X, X_true))
            # OpenCV has no Kronecker solver: our default is set against OpenCV's default (Tsai)
            cv_method = "tsai" if m == "kronecker" else m
            label = "kronecker (vs OpenCV tsai)" if m == "kronecker" else m
            t_cv = _median_time(lambda c=cv_method, P=P, C=C, cfg=cfg: opencv_hand_eye(P, C, cfg, c), repeat)
            theirs = "{:.3f} / {:.2f}".format(*_err(opencv_hand_eye(P, C, cfg, cv_method), X_true))
            ms = f"{t_ours * 1e3:.2f} | {t_cv * 1e3:.2f} | {t_ours / t_cv:.2f}"
            print(f"| {n} | {label} | {ms} | {ours} | {theirs} |")
    print()


def bench_4dof() -> None:
    from handeye_cli.core.solve import VerticalConstraint, solve
    from handeye_cli.core.solve.opencv import opencv_hand_eye

    print("## 4-DOF eye-to-hand (sample scenario e2h_parallel4, 15 poses): error of base_T_cam\n")
    print("| method | rotation error (deg) | translation error (mm) | z error (mm) |")
    print("|---|---|---|---|")
    a, X_true, _, constraints = _poses("e2h_parallel4", 15, seed=0)
    P, C, cfg = a.base_T_flange, a.cam_T_target, a.configuration
    X = solve(P, C, cfg, constraints=VerticalConstraint(**constraints)).X
    rot, trans = _err(X, X_true)
    print(
        f"| handeye kronecker + vertical correction | {rot:.3f} | {trans:.2f} | {1e3 * (X[2, 3] - X_true[2, 3]):.2f} |"
    )
    for m in ("tsai", "park", "horaud", "andreff", "daniilidis"):
        try:
            Xo = opencv_hand_eye(P, C, cfg, m)
        except Exception as err:  # OpenCV throws on some degenerate inputs: that is the finding
            print(f"| OpenCV {m} | raised: {type(err).__name__} | | |")
            continue
        if not np.all(np.isfinite(Xo)):
            print(f"| OpenCV {m} | NaN | NaN | NaN |")
            continue
        rot, trans = _err(Xo, X_true)
        print(f"| OpenCV {m} | {rot:.3f} | {trans:.2f} | {1e3 * (Xo[2, 3] - X_true[2, 3]):.2f} |")
    print()


def bench_detect() -> None:
    import tempfile

    import cv2

    from handeye_cli.io.artefact import read_artefact
    from handeye_cli.io.readers import open_recording
    from handeye_cli.io.yaml_codec import dump

    n = 20
    doc = read_artefact(ROOT / "sample_data/eih_arm6_stereo/scenario.yaml", "scenario")
    doc["robot"] = {**doc["robot"], "n_poses": n}
    doc["cameras"] = doc["cameras"][:1]  # one 1280x960 camera
    doc["board"] = {
        "type": "chessboard",
        "squares_x": 8,
        "squares_y": 7,
        "square_mm": 30.0,
        "margin_mm": 20.0,
    }
    exe = str(Path(sys.executable).with_name("handeye"))
    with tempfile.TemporaryDirectory() as tmp:
        scen, rec = Path(tmp) / "scenario.yaml", Path(tmp) / "rec.mcap"
        scen.write_bytes(dump(doc))
        subprocess.run([exe, "simulate", str(scen), "-o", str(rec), "-q"], check=True)
        rows = []
        for jobs in (1, os.cpu_count() or 1):
            out = Path(tmp) / f"det{jobs}.yaml"
            # in a child of its own, so that its peak memory is the detect run's alone
            probe = (
                "import resource, subprocess, sys, time; t0 = time.perf_counter(); "
                "subprocess.run(sys.argv[1:], check=True); "
                "print(time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
            )
            args = [
                sys.executable,
                "-c",
                probe,
                exe,
                "detect",
                str(rec),
                "-o",
                str(out),
                "-j",
                str(jobs),
                "-q",
            ]
            seconds, peak_kb = subprocess.run(args, check=True, capture_output=True, text=True).stdout.split()
            rows.append((f"handeye detect -j {jobs}", float(seconds), int(peak_kb) / 1024))
        recording = open_recording(rec)
        cam = recording.cameras["cam0"]
        frames = [f.decode() for f in recording.image_frames()]
        obj = np.array([[(i + 1) * 0.03, (j + 1) * 0.03, 0.0] for j in range(6) for i in range(7)])
        t0 = time.perf_counter()
        for img in frames:
            found, corners = cv2.findChessboardCornersSB(img, (7, 6))
            if found:
                cv2.solvePnP(obj, corners, np.asarray(cam.K), np.asarray(cam.dist))
        plain = time.perf_counter() - t0
    print(f"## detect: {n} chessboard images, 1280x960 (one run each; handeye includes start-up, decoding,")
    print("## board re-indexing, corner refinement, PnP covariance and writing the artefact)\n")
    print("| what | time (s) | frames/s | peak memory (MB, largest process) |\n|---|---|---|---|")
    for name, t, mb in rows:
        print(f"| {name} | {t:.2f} | {n / t:.1f} | {mb:.0f} |")
    print(
        f"| plain loop: findChessboardCornersSB + solvePnP, decoded, 1 process | {plain:.2f} | {n / plain:.1f} | - |"
    )
    print()


def main() -> None:
    from bench_batch import bench_batch
    from bench_crlb import bench_crlb
    from bench_evaluate import bench_evaluate
    from bench_intrinsics import bench_intrinsics
    from bench_large import bench_large
    from plan_bench import bench_plan

    bench_startup()
    bench_solvers()
    bench_4dof()
    bench_crlb()  # every family's error / Cramer-Rao bound, pose noise and PnP noise; BENCH_CRLB_SEEDS
    bench_plan()
    bench_large()
    bench_evaluate()
    print("## intrinsics: ours against cv2.calibrateCamera on the same corners (plumb_bob)\n")
    bench_intrinsics()
    print()
    bench_detect()
    from bench_detect import main as bench_detect_200  # 200 frames against the bare OpenCV loop

    bench_detect_200()
    bench_render()
    # 1,000 sessions is the size; BENCH_BATCH_SESSIONS sets it (each session is solve + evaluate)
    bench_batch(int(os.environ.get("BENCH_BATCH_SESSIONS", "1000")))


if __name__ == "__main__":
    main()
