"""`handeye intrinsics` next to a plain ``cv2.calibrateCamera`` on the same corners, same run.

Prints a Markdown table: median wall time of our ``core.intrinsics.calibrate`` (plumb_bob,
default options: outlier views tested, 1-sigma from our covariance) and of OpenCV alone, their
ratio, and the largest relative difference of K and the coefficients (the oracle). Nothing is
asserted: the numbers are the claim (issue 14: ratio <= 1.5, agreement 1e-6).
"""

from __future__ import annotations

import numpy as np

from bench import _median_time  # bench.py puts the repository on sys.path


def bench_intrinsics(n_views_list=(20, 50), repeat: int = 5) -> None:
    import cv2

    from handeye_cli.core.intrinsics import IntrinsicsOptions, calibrate
    from tests.core.test_intrinsics import H, W, synth_views

    cv2.setNumThreads(1)
    print("| views | corners | ours [ms] | cv2.calibrateCamera [ms] | ratio | max rel. diff K, dist |")
    print("|---|---|---|---|---|---|")
    for n in n_views_list:
        views, _ = synth_views("plumb_bob", seed=0, n_views=n)
        obj = [v.object_m.astype(np.float32) for v in views]
        img = [v.image_px.astype(np.float32) for v in views]
        ours = _median_time(lambda vs=views: calibrate(vs, W, H, IntrinsicsOptions()), repeat)
        theirs = _median_time(lambda o=obj, i=img: cv2.calibrateCamera(o, i, (W, H), None, None), repeat)
        res = calibrate(views, W, H, IntrinsicsOptions())
        _, K, D, _, _ = cv2.calibrateCamera(obj, img, (W, H), None, None)
        a = np.concatenate([res.K.ravel(), res.dist])
        b = np.concatenate([K.ravel(), D.ravel()])
        nz = b != 0
        diff = float(np.max(np.abs(a[nz] - b[nz]) / np.abs(b[nz])))
        n_pts = sum(len(v.image_px) for v in views)
        print(f"| {n} | {n_pts} | {ours * 1e3:.1f} | {theirs * 1e3:.1f} | {ours / theirs:.2f} | {diff:.1e} |")


if __name__ == "__main__":
    bench_intrinsics()
