"""Camera intrinsics from views of a planar board (docs/intrinsics.md).

OpenCV estimates (``cv2.calibrateCamera`` for the pinhole models, ``cv2.fisheye.calibrate`` for
``equidistant``); on top of it:

* outlier views: per-view reprojection RMS, a view is dropped when its RMS exceeds
  ``median + 3.5 * 1.4826 * MAD`` of the views' RMS (Iglewicz and Hoaglin's modified z-score
  cut), and the calibration is run again on the others (the threshold is returned, to print);
* a robust loss (``soft_l1``): OpenCV's estimate refined by ``scipy.optimize.least_squares`` at
  a scale of ``1.4826 * MAD`` of its residuals, so that a few bad corners do not pull the fit;
* the 1-sigma of every parameter: the Gauss-Newton covariance of the intrinsics, with the view
  poses eliminated by their Schur complement, scaled by the corner noise estimated from the
  residuals (``sigma^2 = SSE / (2 N - n_parameters)``); for ``thin_prism``, whose likelihood has a
  long flat valley along a tilt of the camera frame, at least the spread of a parametric bootstrap
  of cold refits (``intrinsics_resample.py``; ``SIGMA_AUTO``), or on request the profile likelihood
  along the weakest directions (``intrinsics_profile.py``).

Numpy in, numpy out; OpenCV and SciPy are imported inside the functions. Pixels with centres at
integers (``camera.py``), metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from handeye_cli.errors import InputError, UnsolvableError

#: Distortion coefficients per model, OpenCV order.
COEFF_NAMES = {
    "plumb_bob": ("k1", "k2", "p1", "p2", "k3"),
    "rational_polynomial": ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"),
    "thin_prism": ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4"),
    "equidistant": ("k1", "k2", "k3", "k4"),
}
MODELS = tuple(COEFF_NAMES)
#: Modified z-score above which a view is an outlier (Iglewicz and Hoaglin, 1993).
OUTLIER_Z = 3.5
MAD_TO_SIGMA = 1.4826  # MAD of a Gaussian times this is its standard deviation
MIN_VIEWS = 3
SIGMA_METHODS = ("linearised", "parametric_bootstrap", "profile", "jackknife", "bootstrap")
#: Models whose linearised sigma is optimistic, and the method "auto" gives them (docs/intrinsics.md).
SIGMA_AUTO = {"thin_prism": "parametric_bootstrap"}


@dataclass(frozen=True, kw_only=True)
class IntrinsicsOptions:
    """What to estimate and how."""

    model: str = "plumb_bob"
    fix_principal_point: bool = False  # at the image centre ((w - 1) / 2, (h - 1) / 2)
    fix_aspect_ratio: bool = False  # fx = fy
    fix: tuple[str, ...] = ()  # coefficient names held at zero, e.g. ("k3",); p1/p2 and s1..s4 go together
    loss: str = "linear"  # or "soft_l1"
    drop_outliers: bool = True
    #: "auto" (SIGMA_AUTO's method for its models, else linearised), or one of SIGMA_METHODS
    sigma_method: str = "auto"

    def __post_init__(self) -> None:
        if self.model not in COEFF_NAMES:
            raise InputError(f"distortion model {self.model!r}: expected one of {', '.join(MODELS)}")
        unknown = [n for n in self.fix if n not in COEFF_NAMES[self.model]]
        if unknown:
            raise InputError(
                f"--fix {', '.join(unknown)}: not a coefficient of {self.model} "
                f"({', '.join(COEFF_NAMES[self.model])})"
            )
        if self.sigma_method not in ("auto", *SIGMA_METHODS):
            raise InputError(
                f"sigma method {self.sigma_method!r}: expected auto or {', '.join(SIGMA_METHODS)}"
            )
        if self.loss not in ("linear", "soft_l1"):
            raise InputError(f"loss {self.loss!r}: expected linear or soft_l1")
        if self.model == "equidistant" and self.fix_aspect_ratio:
            raise InputError("--fix-aspect-ratio: cv2.fisheye cannot hold fx = fy; drop it for equidistant")


@dataclass(frozen=True, kw_only=True)
class View:
    """One image's board points: ``object_m`` (N, 3) in the target frame, ``image_px`` (N, 2)."""

    name: str
    object_m: np.ndarray
    image_px: np.ndarray


@dataclass(kw_only=True)
class IntrinsicsResult:
    """A calibrated camera, its uncertainty and what was dropped."""

    model: str
    width_px: int
    height_px: int
    K: np.ndarray  # (3, 3)
    dist: np.ndarray  # (n,), COEFF_NAMES[model] order
    param_names: tuple[str, ...]  # fx fy cx cy then the coefficients
    cov: np.ndarray  # (p, p) over param_names; zero rows for fixed parameters
    corner_sigma_px: float  # per-coordinate corner noise from the residuals
    rms_px: float  # RMS reprojection distance over the kept views' points
    views: list[str]  # kept views
    view_rms_px: np.ndarray  # per kept view
    rvecs: np.ndarray  # (V, 3) target in cam, per kept view
    tvecs: np.ndarray  # (V, 3), m
    dropped: list[tuple[str, float]] = field(default_factory=list)  # (view, RMS px)
    outlier_threshold_px: float = float("inf")
    loss: str = "linear"
    robust_scale_px: float | None = None
    n_points: int = 0
    sigma_method: str = "linearised"  # how cov was obtained (intrinsics_resample.py)
    cov_linearised: np.ndarray | None = None  # the Gauss-Newton covariance, when cov is another
    profiles: list[Any] = field(default_factory=list)  # intrinsics_profile.Profile per profiled direction
    n_replicates: int = 0  # resampled calibrations behind cov (intrinsics_resample.py)

    @property
    def params(self) -> np.ndarray:
        return np.concatenate([[self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]], self.dist])

    @property
    def sigma(self) -> dict[str, float]:
        """1-sigma of every parameter (0 for a fixed one), px for fx fy cx cy."""
        return {
            n: float(np.sqrt(max(v, 0.0))) for n, v in zip(self.param_names, np.diag(self.cov), strict=True)
        }


def _flags(opts: IntrinsicsOptions) -> int:
    import cv2

    if opts.model == "equidistant":
        flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
        if opts.fix_principal_point:
            flags |= cv2.fisheye.CALIB_FIX_PRINCIPAL_POINT
        for k in opts.fix:
            flags |= getattr(cv2.fisheye, f"CALIB_FIX_{k.upper()}")
        return flags
    flags = 0
    if opts.model in ("rational_polynomial", "thin_prism"):
        flags |= cv2.CALIB_RATIONAL_MODEL
    if opts.model == "thin_prism":
        flags |= cv2.CALIB_THIN_PRISM_MODEL
    if opts.fix_principal_point:
        flags |= cv2.CALIB_FIX_PRINCIPAL_POINT
    if opts.fix_aspect_ratio:
        flags |= cv2.CALIB_FIX_ASPECT_RATIO
    for k in opts.fix:
        if k in ("p1", "p2"):
            flags |= cv2.CALIB_ZERO_TANGENT_DIST
        elif k.startswith("s"):
            flags |= cv2.CALIB_FIX_S1_S2_S3_S4
        else:
            flags |= getattr(cv2, f"CALIB_FIX_{k.upper()}")
    return flags


def fixed_coefficients(opts: IntrinsicsOptions) -> set[str]:
    """The coefficients held (``--fix``, with the ones OpenCV holds together)."""
    out = set(opts.fix)
    if {"p1", "p2"} & out:
        out |= {"p1", "p2"}
    if any(k.startswith("s") for k in out):
        out |= {"s1", "s2", "s3", "s4"}
    return out


def _n_dist_cv(model: str) -> int:
    return {"plumb_bob": 5, "rational_polynomial": 8, "thin_prism": 12, "equidistant": 4}[model]


def opencv_calibrate(
    views: list[View],
    size: tuple[int, int],
    opts: IntrinsicsOptions,
    guess: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """OpenCV's calibration of ``views``: ``(rms, K, dist, rvecs (V,3), tvecs (V,3))``.

    ``guess`` ``(K, dist)`` starts OpenCV there (``CALIB_USE_INTRINSIC_GUESS``; held parameters
    keep the guess's value), as the resampled fits of ``intrinsics_resample.py`` do.
    """
    import cv2

    obj = [np.asarray(v.object_m, dtype=np.float64).reshape(-1, 1, 3) for v in views]
    img = [np.asarray(v.image_px, dtype=np.float64).reshape(-1, 1, 2) for v in views]
    flags = _flags(opts)
    K0 = np.eye(3)
    D0 = np.zeros(_n_dist_cv(opts.model))
    if guess is not None:
        K0, D0 = np.array(guess[0], dtype=float), np.array(guess[1], dtype=float)
        fisheye = opts.model == "equidistant"
        flags |= cv2.fisheye.CALIB_USE_INTRINSIC_GUESS if fisheye else cv2.CALIB_USE_INTRINSIC_GUESS
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    try:
        if opts.model == "equidistant":
            rms, K, D, rv, tv = cv2.fisheye.calibrate(obj, img, size, K0, D0, flags=flags, criteria=criteria)
        else:
            rms, K, D, rv, tv = cv2.calibrateCamera(
                [o.astype(np.float32) for o in obj],
                [i.astype(np.float32) for i in img],
                size,
                K0,
                D0,
                flags=flags,
                criteria=criteria,
            )
    except cv2.error as err:
        raise UnsolvableError(
            f"OpenCV cannot calibrate these views ({' '.join(str(err).split())[-160:]})"
        ) from err
    dist = np.asarray(D, dtype=float).ravel()[: _n_dist_cv(opts.model)]
    return (
        float(rms),
        np.asarray(K, dtype=float),
        dist,
        np.asarray(rv, dtype=float).reshape(-1, 3),
        np.asarray(tv, dtype=float).reshape(-1, 3),
    )


def project(
    model: str, K: np.ndarray, dist: np.ndarray, rvec: Any, tvec: Any, object_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixels (N, 2), d(pixels)/d(pose) (2N, 6: rvec, tvec) and d(pixels)/d(fx fy cx cy dist) (2N, 4+n)."""
    import cv2

    obj = np.asarray(object_m, dtype=np.float64).reshape(-1, 1, 3)
    rvec = np.asarray(rvec, dtype=np.float64).reshape(3, 1)
    tvec = np.asarray(tvec, dtype=np.float64).reshape(3, 1)
    if model == "equidistant":
        uv, J = cv2.fisheye.projectPoints(obj, rvec, tvec, np.asarray(K, float), np.asarray(dist, float))
        # columns: f (2), c (2), k (4), rvec (3), tvec (3), alpha (1)
        return uv.reshape(-1, 2), J[:, 8:14], J[:, 0:8]
    n = len(dist)
    D = np.zeros(max(n, 4) if n != 12 else 12)
    D[:n] = dist
    uv, J = cv2.projectPoints(obj, rvec, tvec, np.asarray(K, float), D)
    # columns: rvec (3), tvec (3), f (2), c (2), dist (len(D))
    return uv.reshape(-1, 2), J[:, 0:6], J[:, 6 : 10 + n]


def _free_map(opts: IntrinsicsOptions, K: np.ndarray) -> np.ndarray:
    """B (p, q): full intrinsics perturbation = B @ free perturbation."""
    names = ("fx", "fy", "cx", "cy", *COEFF_NAMES[opts.model])
    fixed = fixed_coefficients(opts)
    if opts.fix_principal_point:
        fixed |= {"cx", "cy"}
    cols = []
    for i, n in enumerate(names):
        if n in fixed or (opts.fix_aspect_ratio and n == "fx"):
            continue
        col = np.zeros(len(names))
        col[i] = 1.0
        if opts.fix_aspect_ratio and n == "fy":
            col[0] = K[0, 0] / K[1, 1]
        cols.append(col)
    return np.stack(cols, axis=1)


def _normal_blocks(
    model: str,
    K: np.ndarray,
    dist: np.ndarray,
    rvecs: np.ndarray,
    tvecs: np.ndarray,
    views: list[View],
    B: np.ndarray,
    weights: list[np.ndarray] | None = None,
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Schur-reduced information of the free intrinsics, and the residuals of every view.

    ``S = sum_k U_k - W_k V_k^-1 W_k^T`` with ``U = Jq^T Jq``, ``W = Jq^T Jp``, ``V = Jp^T Jp`` per
    view; the products and the 6x6 solves run batched over the views (by point count), which is
    most of the cost beside OpenCV's own calibration (bench/bench_intrinsics.py).
    """
    q = B.shape[1]
    residuals = []
    n_rows = [2 * len(v.image_px) for v in views]
    Jq_all = np.empty((sum(n_rows), q))
    Jp_all = np.empty((sum(n_rows), 6))
    start = 0
    for k, v in enumerate(views):
        uv, Jp, Ji = project(model, K, dist, rvecs[k], tvecs[k], v.object_m)
        residuals.append((np.asarray(v.image_px, float) - uv).ravel())
        rows = slice(start, start + n_rows[k])
        np.matmul(Ji, B, out=Jq_all[rows])
        Jp_all[rows] = Jp
        if weights is not None:
            w = np.sqrt(weights[k])[:, None]
            Jq_all[rows] *= w
            Jp_all[rows] *= w
        start += n_rows[k]
    S = Jq_all.T @ Jq_all  # sum of the U_k
    by_count: dict[int, list[int]] = {}
    for k, n in enumerate(n_rows):
        by_count.setdefault(n, []).append(k)
    offsets = np.cumsum([0, *n_rows])
    for n, ks in by_count.items():
        idx = (offsets[ks][:, None] + np.arange(n)).ravel()
        Jq = Jq_all[idx].reshape(len(ks), n, q)
        Jp = Jp_all[idx].reshape(len(ks), n, 6)
        W = Jq.transpose(0, 2, 1) @ Jp  # (V, q, 6)
        X = np.linalg.solve(Jp.transpose(0, 2, 1) @ Jp, W.transpose(0, 2, 1))  # V^-1 W^T, (V, 6, q)
        S -= W.transpose(1, 0, 2).reshape(q, -1) @ X.reshape(-1, q)
    return S, residuals


def _per_view_rms(residuals: list[np.ndarray]) -> np.ndarray:
    return np.array([np.sqrt(np.mean(r.reshape(-1, 2) ** 2) * 2) for r in residuals])


def outlier_threshold(view_rms_px: np.ndarray) -> float:
    """``median + OUTLIER_Z * 1.4826 * MAD`` of the per-view RMS, px (inf when MAD is 0)."""
    med = float(np.median(view_rms_px))
    mad = float(np.median(np.abs(view_rms_px - med)))
    return med + OUTLIER_Z * MAD_TO_SIGMA * mad if mad > 0 else float("inf")


def calibrate(
    views: list[View], width_px: int, height_px: int, opts: IntrinsicsOptions | None = None
) -> IntrinsicsResult:
    """Calibrate one camera from its views (module docstring).

    Raises
    ------
    UnsolvableError
        Fewer than ``MIN_VIEWS`` views, too few points for the parameters, or OpenCV failing.
    """
    opts = opts or IntrinsicsOptions()
    views = [v for v in views if len(v.image_px) >= 4]
    if len(views) < MIN_VIEWS:
        raise UnsolvableError(f"{len(views)} views with the board; intrinsics need at least {MIN_VIEWS}")
    size = (int(width_px), int(height_px))
    dropped: list[tuple[str, float]] = []
    threshold = float("inf")
    kept = list(views)
    while True:
        _, K, dist, rv, tv = opencv_calibrate(kept, size, opts)
        B = _free_map(opts, K)
        S, residuals = _normal_blocks(opts.model, K, dist, rv, tv, kept, B)
        per_view = _per_view_rms(residuals)
        if not opts.drop_outliers or len(kept) <= MIN_VIEWS + 1:
            break
        threshold = outlier_threshold(per_view)
        bad = per_view > threshold
        if not bad.any() or len(kept) - bad.sum() < MIN_VIEWS:
            break
        dropped += [(v.name, float(e)) for v, e, b in zip(kept, per_view, bad, strict=True) if b]
        kept = [v for v, b in zip(kept, bad, strict=True) if not b]
    scale = None
    weights = None
    if opts.loss == "soft_l1":
        K, dist, rv, tv, scale, weights = _robust_refine(opts, K, dist, rv, tv, kept, B)
        S, residuals = _normal_blocks(opts.model, K, dist, rv, tv, kept, B, weights)
        per_view = _per_view_rms(residuals)
    r_all = np.concatenate(residuals)
    n_free = B.shape[1] + 6 * len(kept)
    dof = r_all.size - n_free
    if dof <= 0:
        raise UnsolvableError(f"{r_all.size // 2} points cannot fix {n_free} parameters")
    w_all = np.concatenate(weights) if weights is not None else 1.0
    sigma2 = float(np.sum(w_all * r_all**2) / dof)
    try:
        cov_free = sigma2 * np.linalg.inv(S)
    except np.linalg.LinAlgError as err:
        raise UnsolvableError("the views do not determine the intrinsics (singular information)") from err
    result = IntrinsicsResult(
        model=opts.model,
        width_px=size[0],
        height_px=size[1],
        K=K,
        dist=dist,
        param_names=("fx", "fy", "cx", "cy", *COEFF_NAMES[opts.model]),
        cov=B @ cov_free @ B.T,
        corner_sigma_px=float(np.sqrt(sigma2)),
        rms_px=float(np.sqrt(np.mean(r_all**2) * 2)),
        views=[v.name for v in kept],
        view_rms_px=per_view,
        rvecs=rv,
        tvecs=tv,
        dropped=dropped,
        outlier_threshold_px=threshold,
        loss=opts.loss,
        robust_scale_px=scale,
        n_points=r_all.size // 2,
    )
    method = SIGMA_AUTO.get(opts.model, "linearised") if opts.sigma_method == "auto" else opts.sigma_method
    if method == "profile":
        from handeye_cli.core.intrinsics_profile import profiled_result

        result = profiled_result(result, kept, opts)
    elif method != "linearised":
        from handeye_cli.core.intrinsics_resample import resampled_result

        result = resampled_result(result, kept, opts, B, method)
    return result


def _robust_refine(
    opts: IntrinsicsOptions,
    K: np.ndarray,
    dist: np.ndarray,
    rv: np.ndarray,
    tv: np.ndarray,
    views: list[View],
    B: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, list[np.ndarray]]:
    """soft_l1 refinement of OpenCV's estimate; returns the IRLS weights at the solution too."""
    from scipy.optimize import least_squares

    base = np.concatenate([[K[0, 0], K[1, 1], K[0, 2], K[1, 2]], dist])
    q = B.shape[1]

    def unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        theta = base + B @ x[:q]
        Kx = np.array([[theta[0], 0, theta[2]], [0, theta[1], theta[3]], [0, 0, 1.0]])
        poses = x[q:].reshape(-1, 6)
        return Kx, theta[4:], poses

    def fun(x: np.ndarray) -> np.ndarray:
        Kx, d, poses = unpack(x)
        return np.concatenate(
            [
                (project(opts.model, Kx, d, p[:3], p[3:], v.object_m)[0] - v.image_px).ravel()
                for p, v in zip(poses, views, strict=True)
            ]
        )

    def jac(x: np.ndarray) -> np.ndarray:
        Kx, d, poses = unpack(x)
        rows = []
        n_v = len(views)
        for k, (p, v) in enumerate(zip(poses, views, strict=True)):
            _, Jp, Ji = project(opts.model, Kx, d, p[:3], p[3:], v.object_m)
            block = np.zeros((Jp.shape[0], q + 6 * n_v))
            block[:, :q] = Ji @ B
            block[:, q + 6 * k : q + 6 * k + 6] = Jp
            rows.append(block)
        return np.vstack(rows)

    x0 = np.concatenate([np.zeros(q), np.hstack([rv, tv]).ravel()])
    r0 = fun(x0)
    scale = MAD_TO_SIGMA * float(np.median(np.abs(r0 - np.median(r0))))
    scale = scale if scale > 0 else 1e-3
    sol = least_squares(fun, x0, jac=jac, loss="soft_l1", f_scale=scale, x_scale="jac", method="trf")
    Kx, d, poses = unpack(sol.x)
    r = sol.fun
    z = (r / scale) ** 2
    w = 1.0 / np.sqrt(1.0 + z)  # soft_l1: rho'(z)
    weights, start = [], 0
    for v in views:
        n = 2 * len(v.image_px)
        weights.append(w[start : start + n])
        start += n
    return Kx, np.asarray(d, float), poses[:, :3], poses[:, 3:], scale, weights


def nees(result: IntrinsicsResult, truth: np.ndarray) -> tuple[float, int]:
    """Normalised estimation error squared of the free parameters against ``truth`` (fx fy cx cy dist)."""
    e = result.params - np.asarray(truth, float)
    free = np.diag(result.cov) > 0
    C = result.cov[np.ix_(free, free)]
    ef = e[free]
    return float(ef @ np.linalg.solve(C, ef)), int(free.sum())


#: Projection directions fixed to better than this fraction of the corner noise are left out of the
#: projection NEES: their linearised sigma is numerically zero (below 1e-3 px) and their error is the
#: linearisation's, not the noise's (docs/intrinsics.md).
NEES_MIN_SIGMA = 0.01


def projection_nees(
    result: IntrinsicsResult, truth: np.ndarray, rays: np.ndarray, min_sigma_px: float | None = None
) -> tuple[float, int]:
    """NEES of the projection of ``rays`` (M, 3) in the camera frame, against the true intrinsics.

    For over-parametrised models (``rational_polynomial``, ``thin_prism``) the coefficients lie
    on a near-flat ridge (numerator and denominator of the radial factor trade off), so the
    parameter NEES says nothing; what the estimate must get right is where each ray lands. The
    error of the M pixels has covariance ``J cov J^T = (J L)(J L)^T`` (``cov = L L^T``), of rank at
    most the free parameters; the NEES is taken on the directions of ``J L``'s SVD whose sigma
    exceeds ``min_sigma_px`` (default ``NEES_MIN_SIGMA`` x the corner noise); their count is the dof.
    Working on ``J L``, not on the eigenvalues of ``J cov J^T``, keeps the rank at most the
    parameters' (rounding noise there added up to 68 spurious dof on thin_prism).
    """
    from handeye_cli.core.intrinsics_profile import whitening

    zero = np.zeros(3)
    t = np.asarray(truth, float)
    Kt = np.array([[t[0], 0, t[2]], [0, t[1], t[3]], [0, 0, 1.0]])
    uv_true, _, _ = project(result.model, Kt, t[4:], zero, zero, rays)
    uv_est, _, J = project(result.model, result.K, result.dist, zero, zero, rays)
    e = (uv_est - uv_true).ravel()
    L = whitening(result.cov, int(np.sum(np.diag(result.cov) > 0)))
    U, sv, _ = np.linalg.svd(J @ L, full_matrices=False)
    floor = NEES_MIN_SIGMA * result.corner_sigma_px if min_sigma_px is None else min_sigma_px
    keep = sv > max(floor, 1e-9 * sv[0])
    z = U[:, keep].T @ e / sv[keep]
    return float(z @ z), int(keep.sum())
