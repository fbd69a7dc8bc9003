"""Empirical-Bayes shrinkage of the pose-pair refinement's per-axis camera sigmas (``camera_axes``).

Ten poses estimate the camera's tilt, roll, lateral and depth sigmas (and the robot's two) poorly, and
weights from noisy sigmas cost X's accuracy: on isotropic noise the four-sigma model was 1.14x the
Cramer-Rao bound in rotation at 10 poses (per-seed statistic, 100 seeds) where one rotation and one
translation sigma give 1.07x. Each pair (tilt / roll, lateral / depth) is therefore shrunk toward its
common value by as much as the data allow (docs/solvers.md#how-the-bound-is-benchmarked): fully when
the split is of the order of its own sampling error, hardly when it is clear (PnP's depth 5x lateral).
"""

from __future__ import annotations

import numpy as np

#: The ``camera_axes`` components shrunk toward their pair's common value (:func:`shrink_camera_axes`).
SHRINK_PAIRS = (("cam_rad_tilt", "cam_rad_roll"), ("cam_m_lateral", "cam_m_depth"))


def split_variance(r_a: float, r_b: float) -> float:
    """Sampling variance of ``log s_a^2 - log s_b^2`` for two variance estimates of redundancies ``r_a``,
    ``r_b``: each ``log(chi2_r / r)``, of variance the trigamma of ``r / 2``, ``2 / r + 2 / r^2`` to
    second order."""
    return 2.0 / r_a + 2.0 / r_a**2 + 2.0 / r_b + 2.0 / r_b**2


def shrink_camera_axes(
    theta: dict[str, float],
    redundancy: dict[str, float],
    estimated: dict[str, bool],
    floors: dict[str, float],
) -> dict[str, float]:
    """Each pair of per-axis camera sigmas (tilt / roll, lateral / depth) shrunk toward their common value
    by the amount the data support (empirical Bayes).

    In log variance ``l_g = log theta_g^2`` the pair's split ``d = l_a - l_b`` has sampling variance
    ``v`` (:func:`split_variance`). A normal prior on the true split, its variance estimated from the
    pair itself, ``tau^2 = max(0, d^2 - v)``, keeps the posterior-mean fraction ``tau^2 / (tau^2 + v)`` of
    each component's distance (in log variance) to the pair's redundancy-weighted mean: isotropic noise
    (``d^2`` of the order of ``v``) is pooled, a split the data show clearly is kept. A pair with a
    component the data do not check keeps its values. Called on every update of the components, so the
    fixed point is the shrunk one.
    """
    out = dict(theta)
    for a, b in SHRINK_PAIRS:
        if a not in theta or b not in theta or not (estimated.get(a) and estimated.get(b)):
            continue
        r_a, r_b = redundancy[a], redundancy[b]
        la, lb = 2.0 * np.log(theta[a]), 2.0 * np.log(theta[b])
        d2 = (la - lb) ** 2
        keep = max(0.0, d2 - split_variance(r_a, r_b)) / d2 if d2 > 0 else 0.0
        mean = (r_a * la + r_b * lb) / (r_a + r_b)
        for g, lg in ((a, la), (b, lb)):
            out[g] = max(float(np.exp(0.5 * (mean + keep * (lg - mean)))), floors[g])
    return out
