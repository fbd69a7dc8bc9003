"""`handeye intrinsics` next to a plain ``cv2.calibrateCamera`` on the same corners, same run.

Prints a Markdown table: median wall and CPU time of our ``core.intrinsics.calibrate`` (plumb_bob,
default options: outlier views tested, 1-sigma from our covariance) and of OpenCV alone, their
ratios, and the largest relative difference of K and the coefficients (the oracle). The two calls
alternate, run by run, so that a load that comes and goes on a shared machine falls on both; the
CPU time (``time.process_time``, this process only) is what other processes cannot inflate.
Nothing is asserted: the numbers are the claim (issue 14: ratio <= 1.5, agreement 1e-6).
"""

from __future__ import annotations

import time

import numpy as np


def _interleaved(fns, repeat: int) -> list[tuple[float, float]]:
    """Median (wall s, CPU s) of each of ``fns``, called in turn ``repeat`` times."""
    wall = [[] for _ in fns]
    cpu = [[] for _ in fns]
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            wall[k].append(time.perf_counter() - t0)
            cpu[k].append(time.process_time() - c0)
    return [(float(np.median(w)), float(np.median(c))) for w, c in zip(wall, cpu, strict=True)]


def bench_intrinsics(n_views_list=(20, 100), repeat: int = 5) -> None:
    import cv2

    from handeye_cli.core.intrinsics import IntrinsicsOptions, calibrate
    from tests.core.test_intrinsics import H, W, synth_views

    cv2.setNumThreads(1)
    print(
        "| views | corners | ours wall [ms] | cv2 wall [ms] | ratio wall | ours CPU [ms] | cv2 CPU [ms] "
        "| ratio CPU | max rel. diff K, dist |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for n in n_views_list:
        views, _ = synth_views("plumb_bob", seed=0, n_views=n)
        obj = [v.object_m.astype(np.float32) for v in views]
        img = [v.image_px.astype(np.float32) for v in views]
        (ours_w, ours_c), (cv_w, cv_c) = _interleaved(
            [
                lambda vs=views: calibrate(vs, W, H, IntrinsicsOptions()),
                lambda o=obj, i=img: cv2.calibrateCamera(o, i, (W, H), None, None),
            ],
            repeat,
        )
        res = calibrate(views, W, H, IntrinsicsOptions())
        _, K, D, _, _ = cv2.calibrateCamera(obj, img, (W, H), None, None)
        a = np.concatenate([res.K.ravel(), res.dist])
        b = np.concatenate([K.ravel(), D.ravel()])
        nz = b != 0
        diff = float(np.max(np.abs(a[nz] - b[nz]) / np.abs(b[nz])))
        n_pts = sum(len(v.image_px) for v in views)
        print(
            f"| {n} | {n_pts} | {ours_w * 1e3:.1f} | {cv_w * 1e3:.1f} | {ours_w / cv_w:.2f} "
            f"| {ours_c * 1e3:.1f} | {cv_c * 1e3:.1f} | {ours_c / cv_c:.2f} | {diff:.1e} |"
        )


def bench_thin_prism_sigma(
    seeds=(200, 201, 202), methods=("linearised", "parametric_bootstrap", "profile")
) -> None:
    """CPU seconds of one thin_prism calibration (20 views, 1400 corners) per 1-sigma method, per seed,
    with the projection NEES / dof each gives (the test's central field; docs/intrinsics.md)."""
    import cv2

    from handeye_cli.core.intrinsics import IntrinsicsOptions, calibrate, projection_nees
    from tests.core.test_intrinsics import H, W, central_rays, synth_views

    cv2.setNumThreads(1)
    print("| seed | " + " | ".join(f"{m} CPU [s] | NEES/dof" for m in methods) + " |")
    print("|---" * (1 + 2 * len(methods)) + "|")
    for seed in seeds:
        views, truth = synth_views("thin_prism", seed)
        cells = []
        for m in methods:
            c0 = time.process_time()
            res = calibrate(
                views, W, H, IntrinsicsOptions(model="thin_prism", drop_outliers=False, sigma_method=m)
            )
            cpu = time.process_time() - c0
            e, dof = projection_nees(res, truth, central_rays("thin_prism"))
            cells += [f"{cpu:.2f}", f"{e / dof:.2f}"]
        print(f"| {seed} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":  # python bench/bench_intrinsics.py [thin_prism]: the repository root for ``tests``
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    if sys.argv[1:] == ["thin_prism"]:
        bench_thin_prism_sigma()
    else:
        bench_intrinsics()
