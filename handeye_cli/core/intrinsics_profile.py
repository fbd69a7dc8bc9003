"""Profile-likelihood 1-sigma of the intrinsics along their weakest directions (docs/intrinsics.md).

For ``thin_prism`` a small tilt of the camera frame is nearly a gauge (``cx``, ``p1``, ``p2``,
``s1..s4`` absorb it to second order): the likelihood has a long, curved, nearly flat valley there,
along which OpenCV stops anywhere, so no curvature at the estimate describes the spread. Here the
valley is followed instead:

1. the weak directions: ``cov_lin = L L^T`` (whitened, column-scaled), the projection ``J L`` of a
   9 x 7 grid of rays over the observed corners' bounding box, its SVD ``U S V^T``; direction ``i`` is
   ``V_i``, a step ``g_i = L V_i`` moves the grid by one linearised sigma ``S_i`` along ``U_i``;
2. the profile: for ``t`` in ``PROFILE_T`` on both sides, ``SSE`` minimised over the intrinsics with
   ``V_i^T L^-1 (theta - theta_hat) = t`` and over every view pose (Levenberg-Marquardt on the
   whitened coordinates, each point warm-started from the previous), until ``Delta(t) = (SSE(t) -
   SSE_hat) / sigma^2`` exceeds ``PROFILE_STOP``; the path ``d(t) = theta(t) - theta_hat`` bends with
   the valley;
3. the covariance along direction ``i`` is the profile likelihood's second moment about the estimate,
   ``M_i = int d d^T exp(-Delta / 2) dt / int exp(-Delta / 2) dt`` (``Delta`` measured from the
   lowest point found, piecewise linear between the nodes), which is ``g_i g_i^T`` when the likelihood
   is Gaussian; the other directions keep the linearised covariance:
   ``cov = cov_lin - sum_i g_i g_i^T + sum_i M_i``.

``PROFILE_DIRECTIONS`` directions are profiled: the two of the tilt, then more while a direction's
profile variance exceeds its linearised one by ``PROFILE_CONTINUE`` (at most ``PROFILE_MAX_DIRECTIONS``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from handeye_cli.errors import UnsolvableError

if TYPE_CHECKING:
    from handeye_cli.core.intrinsics import IntrinsicsOptions, IntrinsicsResult, View

Array = np.ndarray[Any, Any]

PROFILE_T = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0)  # in linearised sigmas
PROFILE_STOP = 20.0  # Delta (sigma^2) beyond which a side's scan stops: exp(-10) of the peak
PROFILE_DIRECTIONS = 2
PROFILE_MAX_DIRECTIONS = 4
PROFILE_CONTINUE = 1.5
LM_MAX_ITER = 60
RAY_GRID = (9, 7)


@dataclass(frozen=True)
class Profile:
    """One direction's profile: nodes ``t`` (sorted, 0 included), ``delta`` (sigma^2, from the
    estimate), ``d`` (len(t), p) parameter displacements, ``g`` the linearised 1-sigma step,
    ``sigma_ratio`` the profile's sigma over the linearised one, ``truncated`` when a side never rose
    past ``PROFILE_STOP``."""

    t: np.ndarray
    delta: np.ndarray
    d: np.ndarray
    g: np.ndarray
    sigma_ratio: float
    truncated: bool


def whitening(cov: np.ndarray, rank: int) -> np.ndarray:
    """``L`` (p, rank) with ``L L^T = cov`` on its ``rank`` largest directions (column-scaled eigh)."""
    free = np.diag(cov) > 0
    sd = np.where(free, np.sqrt(np.where(free, np.diag(cov), 1.0)), 1.0)
    C = cov / np.outer(sd, sd)
    C[~free] = 0.0
    C[:, ~free] = 0.0
    w, V = np.linalg.eigh(0.5 * (C + C.T))
    w, V = w[::-1][:rank], V[:, ::-1][:, :rank]
    out: Array = (V * np.sqrt(np.maximum(w, 0.0))) * sd[:, None]
    return out


class _Problem:
    """SSE of every view over ``theta = theta0 + M eta`` and the view poses; Schur-complement LM."""

    def __init__(self, model: str, views: list[View]) -> None:
        self.model = model
        self.views = views

    def residuals(self, theta: Array, poses: Array, jacobians: bool) -> list[Any]:
        from handeye_cli.core.intrinsics import project

        K = np.array([[theta[0], 0.0, theta[2]], [0.0, theta[1], theta[3]], [0.0, 0.0, 1.0]])
        out: list[Any] = []
        for p, v in zip(poses, self.views, strict=True):
            uv, Jp, Ji = project(self.model, K, theta[4:], p[:3], p[3:], v.object_m)
            r = (uv - np.asarray(v.image_px, float)).ravel()
            out.append((r, Jp, Ji) if jacobians else r)
        return out

    def sse(self, theta: Array, poses: Array) -> float:
        return float(sum(r @ r for r in self.residuals(theta, poses, False)))

    def minimise(
        self, theta0: Array, M: Array, poses: Array, eta0: Array | None = None, max_iter: int = LM_MAX_ITER
    ) -> tuple[Array, Array, Array, float]:
        """LM over ``eta`` and the poses; returns ``(eta, theta, poses, sse)``."""
        m = M.shape[1]
        eta = np.zeros(m) if eta0 is None else np.array(eta0, float)
        theta = theta0 + M @ eta
        poses = np.array(poses, float)
        f = self.sse(theta, poses)
        lam = 1e-3
        for _ in range(max_iter):
            blocks = self.residuals(theta, poses, True)
            U = np.zeros((m, m))
            gq = np.zeros(m)
            Ws, Vs, gs = [], [], []
            for r, Jp, Ji in blocks:
                Jq = Ji @ M
                U += Jq.T @ Jq
                gq += Jq.T @ r
                Ws.append(Jq.T @ Jp)
                Vs.append(Jp.T @ Jp)
                gs.append(Jp.T @ r)
            W, V, G = np.stack(Ws), np.stack(Vs), np.stack(gs)  # (n, m, 6), (n, 6, 6), (n, 6)
            improved, gain = False, 0.0
            while lam < 1e10:
                Vd = V + lam * np.einsum("nii->ni", V)[:, :, None] * np.eye(6)
                X = np.linalg.solve(Vd, np.concatenate([W.transpose(0, 2, 1), G[:, :, None]], axis=2))
                S = U + lam * np.diag(np.diag(U)) - np.einsum("nmk,nkj->mj", W, X[:, :, :m])
                g = gq - np.einsum("nmk,nk->m", W, X[:, :, m])
                try:
                    de = -np.linalg.solve(S, g)
                except np.linalg.LinAlgError:
                    lam *= 10
                    continue
                dp = -(X[:, :, m] + np.einsum("nkm,m->nk", X[:, :, :m], de))
                eta2, poses2 = eta + de, poses + dp
                theta2 = theta0 + M @ eta2
                f2 = self.sse(theta2, poses2)
                if f2 < f:
                    gain = (f - f2) / f
                    eta, theta, poses, f = eta2, theta2, poses2, f2
                    lam = max(lam / 10, 1e-9)
                    improved = True
                    break
                lam *= 10
            if not improved or gain < 1e-12:
                break
        return eta, theta, poses, f


def grid_rays(result: IntrinsicsResult, views: list[View]) -> Array:
    """Rays (M, 3) of a ``RAY_GRID`` of pixels over the observed corners' bounding box (the estimate)."""
    import cv2

    uv = np.concatenate([np.asarray(v.image_px, float) for v in views])
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    g = np.stack(
        np.meshgrid(np.linspace(lo[0], hi[0], RAY_GRID[0]), np.linspace(lo[1], hi[1], RAY_GRID[1])), -1
    ).reshape(-1, 1, 2)
    if result.model == "equidistant":
        xy = cv2.fisheye.undistortPoints(g, result.K, result.dist).reshape(-1, 2)
    else:
        xy = cv2.undistortPoints(g, result.K, result.dist).reshape(-1, 2)
    return np.hstack([xy, np.ones((len(xy), 1))])


def _second_moment(t: Array, delta: Array, d: Array) -> tuple[Array, float]:
    """``int d d^T w dt / int w dt`` and ``int t^2 w / int w``, ``w = exp(-(delta - min) / 2)``,
    ``delta`` and ``d`` piecewise linear between the nodes."""
    fine = np.concatenate([np.linspace(t[k], t[k + 1], 33)[:-1] for k in range(len(t) - 1)] + [t[-1:]])
    dl = np.interp(fine, t, delta)
    w = np.exp(-0.5 * (dl - dl.min()))
    D = np.stack([np.interp(fine, t, d[:, j]) for j in range(d.shape[1])], axis=1)
    wt = w * np.gradient(fine)  # trapezoid-like weights on the non-uniform grid
    wt /= wt.sum()
    return (D * wt[:, None]).T @ D, float(wt @ fine**2)


def profile_direction(
    problem: _Problem,
    theta_hat: Array,
    poses_hat: Array,
    f_hat: float,
    sigma2: float,
    L: Array,
    Vt: Array,
    i: int,
) -> Profile:
    v_i = Vt[i]
    M = L @ np.delete(Vt, i, axis=0).T
    nodes: list[tuple[float, float, Array]] = [(0.0, 0.0, np.zeros_like(theta_hat))]
    truncated = False
    for sign in (-1.0, 1.0):
        eta: Array | None = None
        poses = poses_hat
        rose = False
        for t in PROFILE_T:
            theta0 = theta_hat + L @ v_i * (sign * t)
            eta, theta, poses, f = problem.minimise(theta0, M, poses, eta)
            delta = (f - f_hat) / sigma2
            nodes.append((sign * t, delta, theta - theta_hat))
            if delta > PROFILE_STOP:
                rose = True
                break
        truncated |= not rose
    nodes.sort(key=lambda n: n[0])
    ts = np.array([n[0] for n in nodes])
    deltas = np.array([n[1] for n in nodes])
    d = np.stack([n[2] for n in nodes])
    _, var_t = _second_moment(ts, deltas, d)
    return Profile(t=ts, delta=deltas, d=d, g=L @ v_i, sigma_ratio=float(np.sqrt(var_t)), truncated=truncated)


def profiled_result(result: IntrinsicsResult, views: list[View], opts: IntrinsicsOptions) -> IntrinsicsResult:
    """``result`` with ``cov`` from the profile likelihood along its weakest directions (module doc)."""
    problem = _Problem(result.model, views)
    theta_hat = result.params
    poses_hat = np.hstack([result.rvecs, result.tvecs])
    sigma2 = result.corner_sigma_px**2
    f_hat = problem.sse(theta_hat, poses_hat)
    rank = int(np.sum(np.diag(result.cov) > 0)) - (1 if opts.fix_aspect_ratio else 0)
    if rank < 1:
        return dataclasses.replace(result, sigma_method="linearised (nothing to profile)")
    L = whitening(result.cov, rank)
    from handeye_cli.core.intrinsics import project

    zero = np.zeros(3)
    try:
        _, _, J = project(result.model, result.K, result.dist, zero, zero, grid_rays(result, views))
    except Exception as err:  # cv2.error from an unprojection that does not converge
        raise UnsolvableError(f"no rays to profile the intrinsics along ({err})") from err
    _, _, Vt = np.linalg.svd(J @ L, full_matrices=False)
    cov = result.cov.copy()
    profiles: list[Profile] = []
    for i in range(min(PROFILE_MAX_DIRECTIONS, len(Vt))):
        if i >= PROFILE_DIRECTIONS and profiles[-1].sigma_ratio < PROFILE_CONTINUE:
            break
        prof = profile_direction(problem, theta_hat, poses_hat, f_hat, sigma2, L, Vt, i)
        Mi, _ = _second_moment(prof.t, prof.delta, prof.d)
        cov += Mi - np.outer(prof.g, prof.g)
        profiles.append(prof)
    cov = 0.5 * (cov + cov.T)
    return dataclasses.replace(
        result, cov=cov, cov_linearised=result.cov, sigma_method="profile", profiles=profiles
    )
