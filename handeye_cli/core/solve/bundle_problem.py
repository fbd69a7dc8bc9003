"""Parameter layout, whitened residuals, sparsity and one solve of the corner bundle.

Split from :mod:`handeye_cli.core.solve.bundle` (docs/solvers.md#corner-bundle).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.solve.bundle_views import MIN_CORNER_SIGMA_PX, Views, board_pose, chain, height_residual
from handeye_cli.core.solve.refine import _perturb
from handeye_cli.core.solve.variance import robust_residual
from handeye_cli.core.solve.vertical import VerticalConstraint
from handeye_cli.errors import UnsolvableError
from handeye_cli.model import Configuration

#: ``J^T J`` whose smallest eigenvalue is below this fraction of the largest is singular.
SINGULAR_RTOL = 1e-14
#: Change of a parameter that moves a corner by about the same amount: 1 mm (and 1 mm at the board's
#: distance for rotations). Sets ``x_scale``, so that a trust-region step is balanced across units.
STEP_SCALE_M = 1e-3


@dataclass(eq=False)
class Problem:
    """Parameter layout, residuals and sparsity of one bundle (docs/solvers.md#corner-bundle).

    Parameters ``[X 6 | Y 6 | rig 6 per camera K >= 1 | systematic | robot k per pose]``;
    residual rows ``[corners of cam0 | cam1 | ... | robot priors | 4-DOF height]``.
    """

    P: np.ndarray
    configuration: Configuration
    cameras: Sequence[CameraModel]
    data: list[Views]
    rig0: tuple[np.ndarray, ...]
    X0: np.ndarray
    Y0: np.ndarray
    model: object
    basis: np.ndarray
    dof: int
    constraint: VerticalConstraint | None
    estimate_rig: bool

    def __post_init__(self) -> None:
        self.n = self.P.shape[0]
        self.n_cam = len(self.cameras)
        self.k_dof = 6 if self.dof == 6 else 4
        self.n_rig = 6 * (self.n_cam - 1) if self.estimate_rig else 0
        self.n_sys = self.basis.shape[1]
        self.i_rig, self.i_sys = 12, 12 + self.n_rig
        self.i_rob = self.i_sys + self.n_sys
        self.n_par = self.i_rob + self.k_dof * self.n
        sizes = [2 * len(d.frame) for d in self.data]
        starts = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.corner_rows = [np.arange(starts[k], starts[k + 1]) for k in range(self.n_cam)]
        self.i_prior = int(starts[-1])
        self.n_res = self.i_prior + self.k_dof * self.n + (1 if self.dof == 4 else 0)

    def groups(self) -> dict[str, np.ndarray]:
        """Residual rows of each variance component: corners per camera, robot rotation and translation."""
        out = {
            f"corner_px.{c.camera_id}": rows for c, rows in zip(self.cameras, self.corner_rows, strict=True)
        }
        prior = self.i_prior + np.arange(self.k_dof * self.n).reshape(self.n, self.k_dof)
        if self.dof == 6:
            out["robot_rad"], out["robot_m"] = prior[:, :3].ravel(), prior[:, 3:].ravel()
        else:  # [d_x, d_y, d_z, yaw]
            out["robot_m"], out["robot_rad"] = prior[:, :3].ravel(), prior[:, 3].ravel()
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

    def unpack(self, p: np.ndarray):
        X = _perturb(self.X0, p[:6])
        Y = _perturb(self.Y0, p[6:12])
        rig = [self.rig0[0]] + [
            _perturb(self.rig0[k], p[self.i_rig + 6 * (k - 1) : self.i_rig + 6 * k])
            if self.estimate_rig
            else self.rig0[k]
            for k in range(1, self.n_cam)
        ]
        s = self.basis @ p[self.i_sys : self.i_rob] if self.n_sys else np.zeros(self.model.size)
        xi = p[self.i_rob :].reshape(self.n, self.k_dof)
        P_true = _perturb(self.model.true_poses(self.P, s), self.corrections(xi))
        return X, Y, rig, s, xi, P_true

    def pixel_errors(self, p: np.ndarray) -> list[np.ndarray]:
        X, Y, rig, _, _, P_true = self.unpack(p)
        C0_pred = chain(X, Y, P_true, self.configuration)
        out = []
        for k, d in enumerate(self.data):
            C = (se3.invert_T(rig[k]) @ C0_pred)[d.frame]  # camK_T_target per corner
            pts = np.einsum("nij,nj->ni", C[:, :3, :3], d.points) + C[:, :3, 3]
            out.append(self.cameras[k].project(pts) - d.uv)
        return out

    def residuals(self, p: np.ndarray, corner_sigma: np.ndarray, rob_sigma: np.ndarray) -> np.ndarray:
        """Whitened residual: corners by their camera's sigma, robot corrections by the prior's."""
        X, Y, _, _, xi, _ = self.unpack(p)
        parts = [(e / s).ravel() for e, s in zip(self.pixel_errors(p), corner_sigma, strict=True)]
        parts.append((xi / rob_sigma).ravel())
        if self.dof == 4:
            c = self.constraint
            parts.append(np.array([height_residual(X, Y, self.P[0, :3, :3], c) / c.sigma_m]))
        return np.concatenate(parts)

    def sparsity(self):
        """Corner rows see X, Y, the systematic directions, their camera's rig and frame's correction."""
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
        rows.append(self.i_prior + np.arange(self.k_dof * self.n))
        cols.append(self.i_rob + np.arange(self.k_dof * self.n))
        if self.dof == 4:
            rows.append(np.full(12, self.n_res - 1))
            cols.append(np.arange(12))
        rows_a, cols_a = np.concatenate(rows), np.concatenate(cols)
        sp = coo_matrix((np.ones(rows_a.size), (rows_a, cols_a)), shape=(self.n_res, self.n_par)).tocsr()
        sp.data[:] = 1
        return sp

    def x_scale(self, distance_m: float, rob_sigma: np.ndarray) -> np.ndarray:
        return np.concatenate(
            [
                np.tile(np.repeat([STEP_SCALE_M / distance_m, STEP_SCALE_M], 3), 2 + self.n_rig // 6),
                np.full(
                    self.n_sys, STEP_SCALE_M
                ),  # a unit of z moves the stacked robot-world residual by 1 m
                np.tile(rob_sigma, self.n),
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


def minimise(problem: Problem, x0, corner_sigma, rob_sigma, loss, f_scale, sparsity, distance_m):
    """One robust Gauss-Newton solve at fixed sigmas."""
    from scipy.optimize import least_squares

    # The robust loss goes into the residual itself, r -> f sign(r) sqrt(rho((r / f)^2)), whose squares
    # sum to the robust cost exactly, and scipy runs plain Gauss-Newton on it. scipy's own loss= applies
    # Triggs' correction, which zeroes the curvature of every residual beyond f_scale (huber, cauchy);
    # its lsmr trust-region steps then crawl (thousands of iterations measured here).
    return least_squares(
        lambda p: robust_residual(problem.residuals(p, corner_sigma, rob_sigma), loss, f_scale),
        x0,
        jac_sparsity=sparsity,
        method="trf",
        x_scale=problem.x_scale(distance_m, rob_sigma),
        ftol=1e-10,
        xtol=1e-10,
        gtol=1e-10,
        # lsmr's default tolerances (1e-6) leave each step inexact: 4000 iterations measured on noisy data
        tr_options={"atol": 1e-12, "btol": 1e-12},
    )


def inverse_normal(J) -> np.ndarray:
    """``inv(J^T J)``, refusing a singular one."""
    JtJ = (J.T @ J).toarray()
    eig = np.linalg.eigvalsh(JtJ)
    if not eig[0] > SINGULAR_RTOL * eig[-1]:
        raise UnsolvableError(
            "bundle: J^T J is singular; a direction of X or Y is unobservable "
            "(4-DOF: give the height; rig: every camera must see the board)"
        )
    return np.linalg.inv(JtJ)


def pnp_starts(views, cameras, n):
    """PnP ``camK_T_target`` per frame and camera, and the pooled corner sigma of their residuals."""
    pnp: list[list[np.ndarray | None]] = [[None] * len(cameras) for _ in range(n)]
    sq_sum, n_coords, n_views = 0.0, 0, 0
    for i in range(n):
        for k, view in enumerate(views[i]):
            if view is None:
                continue
            T = board_pose(cameras[k], *view)
            pnp[i][k] = T
            r = cameras[k].project(se3.apply_T(T, view[0])) - view[1]
            sq_sum, n_coords, n_views = sq_sum + float(np.sum(r**2)), n_coords + r.size, n_views + 1
    # floored: exact (simulated) corners would otherwise whiten by zero and make J^T J singular
    sigma = max(float(np.sqrt(sq_sum / max(n_coords - 6 * n_views, 1))), MIN_CORNER_SIGMA_PX)
    return pnp, sigma
