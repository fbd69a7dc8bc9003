"""Resampled 1-sigma of the intrinsics, for models whose linearised sigma is optimistic (docs/intrinsics.md).

``thin_prism``'s likelihood is far from quadratic along a tilt of the camera frame (cx, cy, p1, p2,
s1..s4 absorb it to second order), so ``sigma^2 S^-1`` understates the spread there. Here the views
are resampled and the calibration re-run on each set, warm-started from the full solution
(OpenCV's ``CALIB_USE_INTRINSIC_GUESS``, then the robust refinement for ``soft_l1``):

* ``jackknife``: every view left out once, ``cov_J = (n - 1) / n sum (t_i - t_mean)(t_i - t_mean)^T``;
* ``bootstrap``: ``BOOTSTRAP_REPLICATES`` draws of n views with replacement (``BOOTSTRAP_SEED``), their
  sample covariance.

With 16 parameters and 20 views the resampled covariance is poorly determined in its small
directions, where the linearised one is sound; the reported covariance is therefore the larger of
the two in every direction: ``L U max(Lambda, 1) U^T L^T``, where ``cov_lin = L L^T`` and
``U Lambda U^T = L^-1 cov_resampled L^-T`` (computed on the free parameters, column-scaled).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from handeye_cli.errors import UnsolvableError

if TYPE_CHECKING:
    from handeye_cli.core.intrinsics import IntrinsicsOptions, IntrinsicsResult, View

BOOTSTRAP_REPLICATES = 40
BOOTSTRAP_SEED = 0


def refit(
    views: list[View],
    size: tuple[int, int],
    opts: IntrinsicsOptions,
    K: np.ndarray,
    dist: np.ndarray,
    B: np.ndarray,
) -> np.ndarray:
    """The calibration of ``views`` started at ``(K, dist)``: parameters fx fy cx cy dist."""
    from handeye_cli.core.intrinsics import _robust_refine, opencv_calibrate

    _, K1, d1, rv, tv = opencv_calibrate(views, size, opts, guess=(K, dist))
    if opts.loss == "soft_l1":
        K1, d1, *_ = _robust_refine(opts, K1, d1, rv, tv, views, B)
    return np.concatenate([[K1[0, 0], K1[1, 1], K1[0, 2], K1[1, 2]], d1])


def replicates(
    views: list[View],
    size: tuple[int, int],
    opts: IntrinsicsOptions,
    K: np.ndarray,
    dist: np.ndarray,
    B: np.ndarray,
    method: str,
) -> np.ndarray:
    """(R, p) parameters of the resampled fits; a set OpenCV cannot calibrate is left out."""
    n = len(views)
    if method == "jackknife":
        sets = [[v for i, v in enumerate(views) if i != k] for k in range(n)]
    elif method == "bootstrap":
        rng = np.random.default_rng(BOOTSTRAP_SEED)
        sets = [[views[i] for i in rng.integers(0, n, n)] for _ in range(BOOTSTRAP_REPLICATES)]
    else:
        raise ValueError(method)
    out = []
    for s in sets:
        try:
            out.append(refit(s, size, opts, K, dist, B))
        except UnsolvableError:
            continue
    return np.array(out)


def resampled_covariance(reps: np.ndarray, method: str) -> np.ndarray:
    d = reps - reps.mean(axis=0)
    if method == "jackknife":
        out: np.ndarray = (len(reps) - 1) / len(reps) * d.T @ d
        return out
    boot: np.ndarray = d.T @ d / (len(reps) - 1)
    return boot


def larger_covariance(cov_lin: np.ndarray, cov_other: np.ndarray) -> np.ndarray:
    """The covariance at least as large as both in every direction, equal to ``cov_lin`` where it is larger.

    Only the parameters free in ``cov_lin`` (positive diagonal) are combined; the others stay zero.
    """
    free = np.diag(cov_lin) > 0
    out = np.zeros_like(cov_lin)
    A = cov_lin[np.ix_(free, free)]
    C = cov_other[np.ix_(free, free)]
    sd = np.sqrt(np.diag(A))
    A, C = A / np.outer(sd, sd), C / np.outer(sd, sd)
    w, V = np.linalg.eigh(A)
    w = np.maximum(w, 1e-15 * w.max())
    L, L_inv = V * np.sqrt(w), V / np.sqrt(w)
    M = L_inv.T @ C @ L_inv
    lam, U = np.linalg.eigh(0.5 * (M + M.T))
    G = L @ U
    out[np.ix_(free, free)] = (G * np.maximum(lam, 1.0)) @ G.T * np.outer(sd, sd)
    return out


def resampled_result(
    result: IntrinsicsResult, views: list[View], opts: IntrinsicsOptions, B: np.ndarray, method: str
) -> IntrinsicsResult:
    """``result`` with ``cov`` the larger of its linearised one and the ``method`` resampling's.

    Falls back to the linearised covariance (``sigma_method`` says so) when fewer than 3 resampled
    sets could be calibrated.
    """
    size = (result.width_px, result.height_px)
    reps = replicates(views, size, opts, result.K, result.dist, B, method)
    if len(reps) < 3:
        return dataclasses.replace(result, sigma_method=f"linearised ({method} failed)")
    cov = larger_covariance(result.cov, resampled_covariance(reps, method))
    return dataclasses.replace(result, cov=cov, cov_linearised=result.cov, sigma_method=method)
