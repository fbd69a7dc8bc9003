"""Run `filter`'s stage on a large simulated pose set; used by test_filter_scale.py in a limited subprocess.

Usage: python -m tests.core.filter_scale_run N [MAX_POSES|-] [MEMORY_LIMIT_MB]

Prints one JSON line: frames kept, outliers found, the pairs used, wall and CPU time of the stage, and peak memory.
"""

from __future__ import annotations

import json
import resource
import sys
import time


def main() -> None:
    n = int(sys.argv[1])
    max_poses = int(sys.argv[2]) if len(sys.argv) > 2 and sys.argv[2] != "-" else None
    if len(sys.argv) > 3:
        limit = int(sys.argv[3]) * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    import numpy as np

    from handeye_cli.core import se3
    from handeye_cli.core.filter.pairs import motion_pairs
    from handeye_cli.io.views import PoseSet
    from handeye_cli.model import Configuration, pose_to_dict, schema_id
    from handeye_cli.stages.filter import FilterOptions, run
    from tests.core.synth import make_scene

    cfg = Configuration.eye_in_hand
    sc = make_scene(
        np.random.default_rng(1), cfg, n=n, cam_rot_noise_deg=0.05, cam_trans_noise_mm=0.2,
        robot_rot_noise_deg=0.01, robot_trans_noise_mm=0.05,
    )  # fmt: skip
    P, C = sc.base_T_flange, sc.cam_T_target.copy()
    bad = np.arange(7, n, max(n // 20, 1))[:20]  # 20 frames with a 3 deg, 8 mm error in the board pose
    C[bad] = C[bad] @ se3.exp_se3(np.array([0.04, 0.0, 0.03, 0.008, 0.0, 0.0]))
    doc = {
        "schema": schema_id("poseset"),
        "configuration": cfg.value,
        "frames": [
            {
                "index": i,
                "stamp_ns": i,
                "base_T_flange": pose_to_dict(P[i]),
                "observations": [{"camera_id": "cam0", "cam_T_target": pose_to_dict(C[i])}],
            }
            for i in range(n)
        ],
    }
    t0, c0 = time.perf_counter(), time.process_time()
    # the pose set decoded inside the timing, as the stage decoded it before it took the view
    out = run(PoseSet.from_doc(doc, "scale"), options=FilterOptions(max_poses=max_poses), provenance={}).raw
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    outliers = sorted(d["index"] for d in out["dropped"] if d["reason"] == "outlier")
    print(
        json.dumps(
            {
                "n": n,
                "kept": len(out["frames"]),
                "outliers": outliers,
                "injected": bad.tolist(),
                "pairs": int(motion_pairs(P, cfg).shape[0]),
                "seconds": wall,
                "cpu_seconds": cpu,
                "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            }
        )
    )


if __name__ == "__main__":
    main()
