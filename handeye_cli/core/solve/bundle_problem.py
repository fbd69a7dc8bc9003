"""Parameter layout, whitened residuals, sparsity and one solve of the corner bundle.

Split from :mod:`handeye_cli.core.solve.bundle` (docs/solvers.md#corner-bundle).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.chain import perturb as _perturb
from handeye_cli.core.lru import LRU
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve.bundle_normal import SINGULAR_RTOL
from handeye_cli.core.solve.bundle_views import MIN_CORNER_SIGMA_PX, Views, board_pose, chain, height_residual
from handeye_cli.core.solve.systematic import SystematicModel
from handeye_cli.core.solve.variance import robust_residual
from handeye_cli.core.solve.vertical import VerticalConstraint

#: ``(corner sigma per camera, robot sigma per correction, view sigma per correction)``.
Sigmas = tuple[np.ndarray, np.ndarray, np.ndarray]

__all__ = ["SINGULAR_RTOL", "STEP_SCALE_M", "Problem", "inverse_normal", "minimise", "pnp_starts"]
#: Change of a parameter that moves a corner by about the same amount: 1 mm (and 1 mm at the board's
#: distance for rotations). Sets ``x_scale``, so that a trust-region step is balanced across units.
STEP_SCALE_M = 1e-3


@dataclass(eq=False)
class Problem:
    """Parameter layout, residuals and sparsity of one bundle (docs/solvers.md#corner-bundle).

    Parameters ``[X 6 | Y 6 | rig 6 per camera K >= 1 | systematic | robot k per pose | view 6 per view]``;
    residual rows ``[corners of cam0 | cam1 | ... | robot priors | view priors | 4-DOF height]``.
    A view is one camera's image of the board at one frame; with ``view_errors`` its pose
    ``camK_T_target`` gets a correction ``e = [w | d]`` (rotation about the board's origin and
    translation, both in camera axes: ``R = exp(w) R0``, ``t = t0 + d``) held by a prior of the
    per-view pose sigma (docs/noise-estimation.md#per-view-pose-errors).
    """

    P: np.ndarray
    configuration: Configuration
    cameras: Sequence[CameraModel]
    data: list[Views]
    rig0: tuple[np.ndarray, ...]
    X0: np.ndarray
    Y0: np.ndarray
    model: SystematicModel
    basis: np.ndarray
    dof: int
    constraint: VerticalConstraint | None
    estimate_rig: bool
    view_errors: bool = False

    def __post_init__(self) -> None:
        self.n = self.P.shape[0]
        self.n_cam = len(self.cameras)
        self.k_dof = 6 if self.dof == 6 else 4
        self.n_rig = 6 * (self.n_cam - 1) if self.estimate_rig else 0
        self.n_sys = self.basis.shape[1]
        self.i_rig, self.i_sys = 12, 12 + self.n_rig
        self.i_rob = self.i_sys + self.n_sys
        self.i_view = self.i_rob + self.k_dof * self.n
        # views: per camera, the frames it saw (sorted) and each corner's view
        self.view_frames, self.corner_view, offset = [], [], 0
        for d in self.data:
            frames, inverse = np.unique(d.frame, return_inverse=True)
            self.view_frames.append(frames)
            self.corner_view.append(inverse)
            offset += len(frames)
        self.view_start = np.concatenate([[0], np.cumsum([len(f) for f in self.view_frames])]).astype(int)
        self.n_views = int(offset) if self.view_errors else 0
        self.n_par = self.i_view + 6 * self.n_views
        sizes = [2 * len(d.frame) for d in self.data]
        starts = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.corner_rows = [np.arange(starts[k], starts[k + 1]) for k in range(self.n_cam)]
        self.i_prior = int(starts[-1])
        self.i_vprior = self.i_prior + self.k_dof * self.n
        self.n_res = self.i_vprior + 6 * self.n_views + (1 if self.dof == 4 else 0)
        # the robust weight of each frame's robot prior (docs/noise-estimation.md#frames-the-chain-cannot-close)
        self.frame_weight = np.ones(self.n)
        self.seen = np.zeros(self.n, bool)
        for d in self.data:
            self.seen[d.frame] = True

    def groups(self) -> dict[str, np.ndarray]:
        """Residual rows of each variance component: corners per camera, robot rotation and translation,
        and with ``view_errors`` the views' pose rotation (``cam_rad``) and translation (``cam_m``)."""
        out = {
            f"corner_px.{c.camera_id}": rows for c, rows in zip(self.cameras, self.corner_rows, strict=True)
        }
        prior = self.i_prior + np.arange(self.k_dof * self.n).reshape(self.n, self.k_dof)
        if self.dof == 6:
            out["robot_rad"], out["robot_m"] = prior[:, :3].ravel(), prior[:, 3:].ravel()
        else:  # [d_x, d_y, d_z, yaw]
            out["robot_m"], out["robot_rad"] = prior[:, :3].ravel(), prior[:, 3].ravel()
        if self.n_views:
            vprior = self.i_vprior + np.arange(6 * self.n_views).reshape(self.n_views, 6)
            out["cam_rad"], out["cam_m"] = vprior[:, :3].ravel(), vprior[:, 3:].ravel()
        return out

    def robot_sigma(self, sigma_rad: float, sigma_m: float) -> np.ndarray:
        """Per-correction 1-sigma in the layout of one pose's corrections."""
        if self.dof == 6:
            return np.repeat([sigma_rad, sigma_m], 3)
        return np.array([sigma_m, sigma_m, sigma_m, sigma_rad])

    def corrections(self, xi: np.ndarray) -> np.ndarray:
        """``[w | d]`` (n, 6) from the per-pose parameters (4-DOF: ``[d | yaw]``)."""
        if self.dof == 6:
            return xi
        return np.concatenate([np.zeros((self.n, 2)), xi[:, 3:4], xi[:, :3]], axis=1)

    def unpack(
        self, p: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], np.ndarray, np.ndarray, np.ndarray]:
        X = _perturb(self.X0, p[:6])
        Y = _perturb(self.Y0, p[6:12])
        rig = [self.rig0[0]] + [
            _perturb(self.rig0[k], p[self.i_rig + 6 * (k - 1) : self.i_rig + 6 * k])
            if self.estimate_rig
            else self.rig0[k]
            for k in range(1, self.n_cam)
        ]
        s = self.basis @ p[self.i_sys : self.i_rob] if self.n_sys else np.zeros(self.model.size)
        xi = p[self.i_rob : self.i_view].reshape(self.n, self.k_dof)
        P_true = _perturb(self.model.true_poses(self.P, s), self.corrections(xi))
        return X, Y, rig, s, xi, P_true

    def view_corrections(self, p: np.ndarray) -> np.ndarray:
        """``[w | d]`` (n_views, 6) of every view's pose (none without ``view_errors``)."""
        return p[self.i_view :].reshape(self.n_views, 6)

    def view_poses(self, p: np.ndarray) -> list[np.ndarray]:
        """``camK_T_target`` (n_views_k, 4, 4) per camera, of the frames it saw, with the view corrections."""
        X, Y, rig, _, _, P_true = self.unpack(p)
        C0_pred = chain(X, Y, P_true, self.configuration)
        e = self.view_corrections(p)
        out = []
        for k, frames in enumerate(self.view_frames):
            C = se3.invert_T(rig[k]) @ C0_pred[frames]
            if self.n_views:
                C = _perturb(C, e[self.view_start[k] : self.view_start[k + 1]])
            out.append(C)
        return out

    def pixel_errors(self, p: np.ndarray) -> list[np.ndarray]:
        out = []
        for k, (d, C_views) in enumerate(zip(self.data, self.view_poses(p), strict=True)):
            C = C_views[self.corner_view[k]]  # camK_T_target per corner
            pts = np.einsum("nij,nj->ni", C[:, :3, :3], d.points) + C[:, :3, 3]
            out.append(self.cameras[k].project(pts) - d.uv)
        return out

    def residuals(
        self, p: np.ndarray, corner_sigma: np.ndarray, rob_sigma: np.ndarray, view_sigma: np.ndarray
    ) -> np.ndarray:
        """Whitened residual: corners by their camera's sigma, robot and view corrections by their prior's."""
        X, Y, _, _, xi, _ = self.unpack(p)
        parts = [(e / s).ravel() for e, s in zip(self.pixel_errors(p), corner_sigma, strict=True)]
        parts.append((np.sqrt(self.frame_weight)[:, None] * xi / rob_sigma).ravel())
        if self.n_views:
            parts.append((self.view_corrections(p) / view_sigma).ravel())
        if self.dof == 4:
            c = self.constraint
            assert c is not None and c.sigma_m is not None  # the bundle refuses a 4-DOF robot without them
            parts.append(np.array([height_residual(X, Y, self.P[0, :3, :3], c) / c.sigma_m]))
        return np.concatenate(parts)

    def row_weights_for(self, frame_weight: np.ndarray) -> np.ndarray:
        """Robust weight of every residual row (1 but on the robot priors of down-weighted frames)."""
        w = np.ones(self.n_res)
        w[self.i_prior : self.i_vprior] = np.repeat(frame_weight, self.k_dof)
        return w

    def robot_statistics(self, p: np.ndarray, cov_full: Any, rob_sigma: np.ndarray) -> np.ndarray:
        """Per frame, its robot correction as ``k`` independent standard normals under the model, (n, k).

        The deleted residual of frame i's robot prior: what the prior says (0) against what the corners
        and the other frames say the correction is, in the prior's sigmas. With ``e`` the whitened
        correction, ``w`` the frame's weight and ``M = D C D`` (``C`` its block of ``inv(J^T J)``,
        ``D = diag(1 / sigma)``), it is ``d = inv(I - w M) e`` of covariance ``V = I + M inv(I - w M)``
        (independent of ``w``: the weighted row deleted); on ``M``'s eigenvectors (``m_j``) the
        standardised components are ``e_j / sqrt((1 - w m_j)(1 - w m_j + m_j))``, ``e_j / sqrt(1 - m_j)``
        at ``w = 1``. NaN rows: frames without corners (their prior is all that holds them).
        """
        k = self.k_dof
        xi = p[self.i_rob : self.i_view].reshape(self.n, k)
        e = xi / rob_sigma
        out = np.full((self.n, k), np.nan)
        seen = np.flatnonzero(self.seen)
        if not seen.size:
            return out
        idx = self.i_rob + k * seen[:, None] + np.arange(k)  # (s, k)
        rows = np.broadcast_to(idx[:, :, None], (seen.size, k, k)).ravel()
        cols = np.broadcast_to(idx[:, None, :], (seen.size, k, k)).ravel()
        C = np.asarray(cov_full[rows, cols]).reshape(seen.size, k, k)  # each frame's block, one gather
        m, Q = np.linalg.eigh(C / np.outer(rob_sigma, rob_sigma))
        w = self.frame_weight[seen][:, None]
        denom = np.maximum((1.0 - w * m) * (1.0 - w * m + m), 1e-300)
        out[seen] = np.einsum("sji,sj->si", Q, e[seen]) / np.sqrt(denom)
        return out

    def local_blocks(self) -> list[np.ndarray]:
        """Per frame, the columns only its rows see: its robot correction and its views' corrections."""
        blocks = [list(self.i_rob + self.k_dof * i + np.arange(self.k_dof)) for i in range(self.n)]
        if self.n_views:
            for k, frames in enumerate(self.view_frames):
                for j, i in enumerate(frames):
                    v = self.view_start[k] + j
                    blocks[int(i)] += list(self.i_view + 6 * v + np.arange(6))
        return [np.array(b, dtype=int) for b in blocks]

    def sparsity(self) -> Any:
        """Corner rows see X, Y, the systematic directions, their camera's rig, frame's and view's correction."""
        from scipy.sparse import coo_matrix

        rows, cols = [], []
        shared = np.r_[0:12, self.i_sys : self.i_rob]
        for k, d in enumerate(self.data):
            r = self.corner_rows[k]
            f = np.repeat(d.frame, 2)
            own = list(shared)
            if self.estimate_rig and k:
                own += list(range(self.i_rig + 6 * (k - 1), self.i_rig + 6 * k))
            rows.append(np.repeat(r, len(own)))
            cols.append(np.tile(own, len(r)))
            rows.append(np.repeat(r, self.k_dof))
            cols.append((self.i_rob + self.k_dof * f[:, None] + np.arange(self.k_dof)).ravel())
            if self.n_views:
                v = self.view_start[k] + np.repeat(self.corner_view[k], 2)
                rows.append(np.repeat(r, 6))
                cols.append((self.i_view + 6 * v[:, None] + np.arange(6)).ravel())
        rows.append(self.i_prior + np.arange(self.k_dof * self.n))
        cols.append(self.i_rob + np.arange(self.k_dof * self.n))
        rows.append(self.i_vprior + np.arange(6 * self.n_views))
        cols.append(self.i_view + np.arange(6 * self.n_views))
        if self.dof == 4:
            rows.append(np.full(12, self.n_res - 1))
            cols.append(np.arange(12))
        rows_a, cols_a = np.concatenate(rows), np.concatenate(cols)
        sp = coo_matrix((np.ones(rows_a.size), (rows_a, cols_a)), shape=(self.n_res, self.n_par)).tocsr()
        sp.data[:] = 1
        return sp

    def x_scale(self, distance_m: float, rob_sigma: np.ndarray, view_sigma: np.ndarray) -> np.ndarray:
        return np.concatenate(
            [
                np.tile(np.repeat([STEP_SCALE_M / distance_m, STEP_SCALE_M], 3), 2 + self.n_rig // 6),
                np.full(
                    self.n_sys, STEP_SCALE_M
                ),  # a unit of z moves the stacked robot-world residual by 1 m
                np.tile(rob_sigma, self.n),
                np.tile(view_sigma, self.n_views),
            ]
        )

    def names(self) -> list[str]:
        axes = ("rx", "ry", "rz", "tx", "ty", "tz")
        names = [f"{u}.{a}" for u in ("X", "Y") for a in axes]
        if self.estimate_rig:
            names += [f"cam0_T_cam{k}.{a}" for k in range(1, self.n_cam) for a in axes]
        if self.n_sys:
            names += list(self.model.parameter_names)
        return names


def minimise(
    problem: Problem,
    x0: np.ndarray,
    sigmas: Sigmas,
    loss: str,
    f_scale: float,
    sparsity: Any,
    distance_m: float,
) -> Any:
    """One robust Gauss-Newton solve at fixed sigmas ``(corner, robot, view)``.

    Levenberg-Marquardt on the block-arrow normal equations with the analytic Jacobian
    (:mod:`handeye_cli.core.solve.bundle_lm`); ``sparsity`` is the Jacobian's pattern, which the
    returned ``jac`` (CSR) follows. The robust loss goes into the residual itself,
    ``r -> f sign(r) sqrt(rho((r / f)^2))``, whose squares sum to the robust cost exactly (scipy's own
    ``loss=`` would apply Triggs' correction, which zeroes the curvature of every residual beyond
    ``f_scale``).
    """
    from handeye_cli.core.solve.bundle_lm import levenberg_marquardt

    corner_sigma, rob_sigma, view_sigma = sigmas
    return levenberg_marquardt(
        problem,
        x0,
        (np.asarray(corner_sigma, dtype=float), np.asarray(rob_sigma, dtype=float), np.asarray(view_sigma)),
        loss,
        f_scale,
        problem.x_scale(distance_m, rob_sigma, view_sigma),
        ftol=1e-10,
        xtol=1e-10,
        gtol=1e-10,
    )


def minimise_scipy(
    problem: Problem,
    x0: np.ndarray,
    sigmas: Sigmas,
    loss: str,
    f_scale: float,
    sparsity: Any,
    distance_m: float,
) -> Any:
    """The same solve by scipy's ``least_squares`` (trf, finite differences on ``sparsity``): the reference
    the tests hold :func:`minimise` to."""
    from scipy.optimize import least_squares

    corner_sigma, rob_sigma, view_sigma = sigmas
    return least_squares(
        lambda p: robust_residual(problem.residuals(p, corner_sigma, rob_sigma, view_sigma), loss, f_scale),
        x0,
        jac_sparsity=sparsity,
        method="trf",
        x_scale=problem.x_scale(distance_m, rob_sigma, view_sigma),
        ftol=1e-10,
        xtol=1e-10,
        gtol=1e-10,
        # lsmr's default tolerances (1e-6) leave each step inexact: 4000 iterations measured on noisy data
        tr_options={"atol": 1e-12, "btol": 1e-12},
    )


def inverse_normal(problem: Problem, J: Any) -> Any:
    """``inv(J^T J)`` on the block-arrow pattern (:func:`~handeye_cli.core.solve.bundle_normal.arrow_inverse`),
    refusing a singular one."""
    from handeye_cli.core.solve.bundle_lm import arrow_covariance

    return arrow_covariance(problem, J)


def pnp_starts(
    views: Sequence[Sequence[tuple[np.ndarray, np.ndarray] | None]], cameras: Sequence[CameraModel], n: int
) -> tuple[list[list[np.ndarray | None]], float]:
    """PnP ``camK_T_target`` per frame and camera, and the pooled corner sigma of their residuals."""
    pnp: list[list[np.ndarray | None]] = [[None] * len(cameras) for _ in range(n)]
    sq_sum, n_coords, n_views = 0.0, 0, 0
    for i in range(n):
        for k, view in enumerate(views[i]):
            if view is None:
                continue
            T = _board_pose_cached(cameras[k], *view)
            pnp[i][k] = T
            r = cameras[k].project(se3.apply_T(T, view[0])) - view[1]
            sq_sum, n_coords, n_views = sq_sum + float(np.sum(r**2)), n_coords + r.size, n_views + 1
    # floored: exact (simulated) corners would otherwise whiten by zero and make J^T J singular
    sigma = max(float(np.sqrt(sq_sum / max(n_coords - 6 * n_views, 1))), MIN_CORNER_SIGMA_PX)
    return pnp, sigma


#: Views whose PnP pose is kept per process: a refit on a subset of frames (the frame jackknife) and a
#: re-solve of the same session meet the same views again.
PNP_CACHE_SIZE = 4096
_pnp_cache: LRU[np.ndarray] = LRU(PNP_CACHE_SIZE)


def _board_pose_cached(camera: CameraModel, points: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """:func:`board_pose`, remembered by the view's content (camera intrinsics, points, pixels)."""
    key = (
        camera.distortion_model,
        camera.K.tobytes(),
        camera.dist.tobytes(),
        np.ascontiguousarray(points, dtype=float).tobytes(),
        np.ascontiguousarray(uv, dtype=float).tobytes(),
    )
    T = _pnp_cache.get(key)
    if T is None:
        T = board_pose(camera, points, uv)
        _pnp_cache.put(key, T)
    return T.copy()


def pnp_pose_sigma(
    views: Sequence[Sequence[tuple[np.ndarray, np.ndarray] | None]],
    cameras: Sequence[CameraModel],
    pnp: Sequence[Sequence[np.ndarray | None]],
    corner_sigma: float,
) -> tuple[float, float]:
    """The median over views of the PnP pose's 1-sigma that corner noise alone gives, ``(rad, m)``.

    ``corner_sigma^2 inv(G^T G)`` with ``G`` the corners' Jacobian in the view correction ``[w | d]``
    (analytic, :func:`~handeye_cli.core.solve.bundle_jacobian.projection_jacobian`): the start of the
    per-view pose sigma's estimate, as large as the corners say a view's pose is good to.
    """
    from handeye_cli.core.solve.bundle_jacobian import projection_jacobian

    rad, m = [], []
    for i, row in enumerate(views):
        for k, view in enumerate(row):
            T = pnp[i][k]
            if view is None or T is None:
                continue
            rotated = view[0] @ T[:3, :3].T  # R p: d(exp(w) R p + t + d) = -[R p]_x dw + dd at 0
            _, D = projection_jacobian(cameras[k], rotated + T[:3, 3])
            G = np.concatenate([-D @ se3.skew(rotated), D], axis=2).reshape(-1, 6)
            cov = corner_sigma**2 * np.linalg.pinv(G.T @ G)
            rad.append(np.sqrt(np.mean(np.diag(cov)[:3])))
            m.append(np.sqrt(np.mean(np.diag(cov)[3:])))
    return float(np.median(rad)), float(np.median(m))
