"""`make bench`: speed and accuracy claims, measured in this run, next to OpenCV.

Prints Markdown tables on stdout. Nothing here is asserted: the numbers are
the claim, and they are measured on the machine that prints them.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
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


def main() -> None:
    bench_startup()
    bench_render()


if __name__ == "__main__":
    main()
