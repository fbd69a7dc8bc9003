"""Resampled 1-sigma of the intrinsics, for models whose linearised sigma is optimistic (docs/intrinsics.md).

``thin_prism``'s likelihood is far from quadratic along a tilt of the camera frame (cx, cy, p1, p2,
s1..s4 absorb it to second order), so ``sigma^2 S^-1`` understates the spread there. Here the
calibration is re-run on resampled data:

* ``parametric_bootstrap`` (``thin_prism``'s default): ``n_free`` replicates (one per free intrinsic,
  so that they span every free direction) of the corners the estimate predicts (its intrinsics and view
  poses) plus Gaussian noise at the estimated corner noise (``PARAMETRIC_SEED``), each calibrated *from
  scratch* by the same procedure as the estimate (OpenCV's own initialisation, our stop, the robust
  refinement for ``soft_l1``); their second moment about the estimate,
  ``sum (t_b - t_hat)(t_b - t_hat)^T / B``, bias included, widens the linearised covariance where it is
  wider than B draws of the linearised one could be (``spiked_covariance``). Started from scratch, a
  refit stops where OpenCV's descent along the valley stops, as the estimate itself did: this is the
  spread of the estimator, which no curvature at the estimate and no refit started at it shows;
* ``jackknife``: every view left out once, ``cov_J = (n - 1) / n sum (t_i - t_mean)(t_i - t_mean)^T``;
* ``bootstrap``: ``BOOTSTRAP_REPLICATES`` draws of n views with replacement (``BOOTSTRAP_SEED``), their
  sample covariance.

The jackknife and bootstrap fits are warm-started from the full solution (OpenCV's
``CALIB_USE_INTRINSIC_GUESS``, then the robust refinement for ``soft_l1``). With 16 parameters and 20
views a resampled covariance is poorly determined in its small directions, where the linearised one
is sound; for these two the reported covariance is the larger of the two in every direction:
``L U max(Lambda, 1) U^T L^T``, where ``cov_lin = L L^T`` and ``U Lambda U^T = L^-1 cov_resampled L^-T``
(computed on the free parameters, column-scaled).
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
PARAMETRIC_SEED = 0


def refit(
    views: list[View],
    size: tuple[int, int],
    opts: IntrinsicsOptions,
    K: np.ndarray,
    dist: np.ndarray,
    B: np.ndarray,
    warm: bool = True,
) -> np.ndarray:
    """The calibration of ``views`` started at ``(K, dist)`` (from scratch, as the estimate was, when not
    ``warm``): parameters fx fy cx cy dist."""
    from handeye_cli.core.intrinsics import _robust_refine, opencv_calibrate

    _, K1, d1, rv, tv = opencv_calibrate(views, size, opts, guess=(K, dist) if warm else None)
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


def simulated_views(result: IntrinsicsResult, views: list[View], rng: np.random.Generator) -> list[View]:
    """``views`` with the corners the estimate predicts (its intrinsics and view poses) plus Gaussian
    noise of the estimated corner noise (per coordinate)."""
    from handeye_cli.core.intrinsics import View, project

    out = []
    for rv, tv, v in zip(result.rvecs, result.tvecs, views, strict=True):
        uv = project(result.model, result.K, result.dist, rv, tv, v.object_m)[0]
        noisy = uv + rng.normal(0.0, result.corner_sigma_px, uv.shape)
        out.append(View(name=v.name, object_m=v.object_m, image_px=noisy))
    return out


def parametric_replicates(
    result: IntrinsicsResult, views: list[View], opts: IntrinsicsOptions, B: np.ndarray, n: int
) -> np.ndarray:
    """(R, p) parameters of ``n`` cold calibrations of simulated views (``simulated_views``); a set
    OpenCV cannot calibrate is left out."""
    size = (result.width_px, result.height_px)
    rng = np.random.default_rng(PARAMETRIC_SEED)
    out = []
    for _ in range(n):
        sim = simulated_views(result, views, rng)
        try:
            out.append(refit(sim, size, opts, result.K, result.dist, B, warm=False))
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


def _whitened(
    cov_lin: np.ndarray, cov_other: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(free, sd, G, lam)``: on the free parameters (positive diagonal of ``cov_lin``), column-scaled by
    ``sd``, ``cov_lin = G G^T`` and ``cov_other = G diag(lam) G^T`` (``lam`` ascending)."""
    free = np.diag(cov_lin) > 0
    A = cov_lin[np.ix_(free, free)]
    C = cov_other[np.ix_(free, free)]
    sd = np.sqrt(np.diag(A))
    A, C = A / np.outer(sd, sd), C / np.outer(sd, sd)
    w, V = np.linalg.eigh(A)
    w = np.maximum(w, 1e-15 * w.max())
    L, L_inv = V * np.sqrt(w), V / np.sqrt(w)
    M = L_inv.T @ C @ L_inv
    lam, U = np.linalg.eigh(0.5 * (M + M.T))
    return free, sd, L @ U, lam


def _assemble(
    cov_lin: np.ndarray, free: np.ndarray, sd: np.ndarray, G: np.ndarray, ell: np.ndarray
) -> np.ndarray:
    out = np.zeros_like(cov_lin)
    out[np.ix_(free, free)] = (G * ell) @ G.T * np.outer(sd, sd)
    return out


def larger_covariance(cov_lin: np.ndarray, cov_other: np.ndarray) -> np.ndarray:
    """The covariance at least as large as both in every direction, equal to ``cov_lin`` where it is larger.

    Only the parameters free in ``cov_lin`` (positive diagonal) are combined; the others stay zero.
    """
    free, sd, G, lam = _whitened(cov_lin, cov_other)
    return _assemble(cov_lin, free, sd, G, np.maximum(lam, 1.0))


def spiked_covariance(cov_lin: np.ndarray, moment: np.ndarray, n: int) -> np.ndarray:
    """``cov_lin`` widened where ``moment``, the second moment of ``n`` replicates, is wider than ``n``
    draws from ``cov_lin`` itself could make it.

    In the coordinates where ``cov_lin`` is the identity (p free parameters), the eigenvalues ``lam`` of
    the replicates' second moment would spread up to the Marchenko-Pastur edge ``(1 + sqrt(g))^2``,
    ``g = p / n``, if ``cov_lin`` were right (4 for n = p); an eigenvalue beyond it is a direction where
    the spread is wider (a "spike" ``ell``), and ``lam`` overstates it, ``lam = ell + g ell / (ell - 1)``
    (Baik, Ben Arous and Peche 2005; Paul 2007), which is inverted here. The other directions keep
    ``cov_lin`` (eigenvalue 1). Only the parameters free in ``cov_lin`` are combined.
    """
    free, sd, G, lam = _whitened(cov_lin, moment)
    g = len(lam) / n
    b = lam + 1.0 - g
    spike = 0.5 * (b + np.sqrt(np.maximum(b * b - 4.0 * lam, 0.0)))
    ell = np.where(lam > (1.0 + np.sqrt(g)) ** 2, np.maximum(spike, 1.0), 1.0)
    return _assemble(cov_lin, free, sd, G, ell)


def resampled_result(
    result: IntrinsicsResult, views: list[View], opts: IntrinsicsOptions, B: np.ndarray, method: str
) -> IntrinsicsResult:
    """``result`` with ``cov`` the larger of its linearised one and the ``method`` resampling's.

    Falls back to the linearised covariance (``sigma_method`` says so) when fewer than 3 resampled
    sets could be calibrated.
    """
    size = (result.width_px, result.height_px)
    if method == "parametric_bootstrap":
        reps = parametric_replicates(result, views, opts, B, B.shape[1])
    else:
        reps = replicates(views, size, opts, result.K, result.dist, B, method)
    if len(reps) < 3:
        return dataclasses.replace(result, sigma_method=f"linearised ({method} failed)")
    if method == "parametric_bootstrap":
        d = reps - result.params
        moment = d.T @ d / len(reps)  # about the estimate: its bias is part of its error
        cov = spiked_covariance(result.cov, moment, len(reps))
    else:
        cov = larger_covariance(result.cov, resampled_covariance(reps, method))
    return dataclasses.replace(
        result, cov=cov, cov_linearised=result.cov, sigma_method=method, n_replicates=len(reps)
    )
