"""Cramer-Rao bound of X and Y from pose pairs (issue 11; docs/solvers.md#cramer-rao-bound).

The errors-in-variables model of :mod:`handeye_cli.core.solve.refine`:
camera poses ``C_i`` with Gaussian noise (per-axis sigmas, or a 6x6
covariance per pose, over the right perturbation ``[rotvec, t]``), reported
robot poses ``P_i`` with Gaussian noise (``[w, d]`` in base; x, y, z, yaw on a
4-DOF robot), and on 4-DOF the height with its own sigma. The unknowns are X,
Y and the true robot poses (nuisance). The Fisher information is ``J^T J`` of
the whitened residual at the truth; the bound of X and Y is the X-Y block of
its inverse, so the nuisance poses are marginalised. No estimator of this
model can have a smaller covariance (unbiased, to first order).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.chain import perturb as _perturb
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve import axis_sigmas
from handeye_cli.core.solve.vertical import VerticalConstraint
from handeye_cli.errors import InputError, UnsolvableError


def whitening(cov: np.ndarray, where: str) -> np.ndarray:
    """``W`` (N, 6, 6) with ``W^T W = inv(cov)`` per pose: ``W r`` is a whitened residual."""
    cov = np.asarray(cov, dtype=float)
    if cov.ndim != 3 or cov.shape[1:] != (6, 6) or not np.all(np.isfinite(cov)):
        raise InputError(f"{where}: expected finite covariances of shape (N, 6, 6), got {cov.shape}")
    try:
        L = np.linalg.cholesky(0.5 * (cov + np.swapaxes(cov, 1, 2)))
    except np.linalg.LinAlgError:
        raise InputError(f"{where}: a covariance is not positive definite") from None
    return np.linalg.inv(L)


def camera_frame_covariance(
    cam_R: np.ndarray, rot_sigma_rad: np.ndarray, trans_sigma_m: np.ndarray
) -> np.ndarray:
    """Per-pose covariances (N, 6, 6) of the right perturbation of ``cam_T_target`` from per-axis sigmas
    in the camera frame.

    ``rot_sigma_rad``, ``trans_sigma_m`` (3,) are 1-sigmas about and along the camera's x, y, z (the
    ``camera_axes`` model of :mod:`handeye_cli.core.solve.refine_model`: tilt, tilt, roll; lateral,
    lateral, depth). A camera-frame covariance ``S`` of ``[omega, d]`` (``R' = exp(omega) R``,
    ``t' = t + d``) is ``R^T S R`` per block over the right perturbation; ``cam_R`` (N, 3, 3) are the
    rotations of ``cam_T_target``.
    """
    cam_R = np.asarray(cam_R, dtype=float)
    out = np.zeros((cam_R.shape[0], 6, 6))
    Rt = np.swapaxes(cam_R, 1, 2)
    for k, sigmas in ((0, rot_sigma_rad), (3, trans_sigma_m)):
        out[:, k : k + 3, k : k + 3] = Rt @ (np.square(np.asarray(sigmas, float))[:, None] * cam_R)
    return out


class PairProblem:
    """Parameters ``[X 6 | Y 6 | robot k per pose]``; rows ``[camera 6 per pose | robot k per pose | height]``."""

    def __init__(
        self,
        P: np.ndarray,
        C: np.ndarray,
        configuration: Configuration,
        X0: np.ndarray,
        Y0: np.ndarray,
        dof: int,
        constraint: VerticalConstraint | None,
    ) -> None:
        self.P = np.asarray(P, dtype=float)
        self.C_inv = se3.invert_T(np.asarray(C, dtype=float))
        self.configuration = Configuration(configuration)
        self.X0, self.Y0 = X0, Y0
        self.dof = dof
        self.n = self.P.shape[0]
        self.k = 6 if dof == 6 else 4
        self.constraint = constraint
        self.n_par = 12 + self.k * self.n
        self.n_res = 6 * self.n + self.k * self.n + (1 if dof == 4 else 0)
        if dof == 4:
            assert constraint is not None, "a 4-DOF problem needs the height (cramer_rao_bound checks it)"
            self.source = constraint.given()[0]
            self.height = float(getattr(constraint, self.source))

    def corrections(self, xi: np.ndarray) -> np.ndarray:
        if self.dof == 6:
            return xi
        return np.concatenate([np.zeros((self.n, 2)), xi[:, 3:4], xi[:, :3]], axis=1)  # [w | d]

    def robot_sigma(self, sigma_rad: float, sigma_m: float) -> np.ndarray:
        if self.dof == 6:
            return np.repeat([sigma_rad, sigma_m], 3)
        return np.array([sigma_m, sigma_m, sigma_m, sigma_rad])  # [d_x, d_y, d_z, yaw]

    def camera_errors(self, p: np.ndarray) -> np.ndarray:
        """``log(inv(C_i) C_pred_i)`` (N, 6), the right perturbation of PnP's covariance."""
        X, Y = _perturb(self.X0, p[:6]), _perturb(self.Y0, p[6:12])
        P_true = _perturb(self.P, self.corrections(p[12:].reshape(self.n, self.k)))
        if self.configuration is Configuration.eye_to_hand:
            C_pred = se3.invert_T(X) @ P_true @ Y
        else:
            C_pred = se3.invert_T(X) @ se3.invert_T(P_true) @ Y
        return se3.log_se3(self.C_inv @ C_pred)

    def residuals(self, p: np.ndarray, cam_white: np.ndarray, rob_sigma: np.ndarray) -> np.ndarray:
        """Whitened: ``W_i e_i`` per pose (``cam_white`` (N, 6, 6)), robot corrections, the height."""
        e = np.einsum("nij,nj->ni", cam_white, self.camera_errors(p))
        parts = [e.ravel(), (p[12:].reshape(self.n, self.k) / rob_sigma).ravel()]
        if self.dof == 4:
            Y = _perturb(self.Y0, p[6:12])
            if self.source == "target_height_m":
                predicted = (self.P[0, :3, :3] @ Y[:3, 3])[2]  # (R_P Y.t)_z, the same for every pose
            elif self.source == "target_z_in_base_m":
                predicted = Y[2, 3]
            else:
                predicted = _perturb(self.X0, p[:6])[2, 3]
            assert self.constraint is not None  # checked in __init__ for dof == 4
            parts.append(np.array([(predicted - self.height) / self.constraint.sigma_m]))
        return np.concatenate(parts)

    def sparsity(self) -> Any:  # a scipy.sparse csr_matrix (scipy ships no types)
        from scipy.sparse import coo_matrix

        n, k = self.n, self.k
        cam_rows = np.arange(6 * n).reshape(n, 6)
        rows = [np.repeat(cam_rows.ravel(), 12)]
        cols = [np.tile(np.arange(12), 6 * n)]
        rows.append(np.repeat(cam_rows.ravel(), k))  # pose i's rows see its own correction
        cols.append((12 + k * np.repeat(np.arange(n), 6)[:, None] + np.arange(k)).ravel())
        rows.append(6 * n + np.arange(k * n))
        cols.append(12 + np.arange(k * n))
        if self.dof == 4:
            rows.append(np.full(12, self.n_res - 1))  # the height row sees X and Y
            cols.append(np.arange(12))
        r, c = np.concatenate(rows), np.concatenate(cols)
        sp = coo_matrix((np.ones(r.size), (r, c)), shape=(self.n_res, self.n_par)).tocsr()
        sp.data[:] = 1
        return sp

    def groups(self, per_pose_covariance: bool) -> dict[str, np.ndarray]:
        n, k = self.n, self.k
        cam = np.arange(6 * n).reshape(n, 6)
        out = (
            {"cam_scale": cam.ravel()}
            if per_pose_covariance
            else {"cam_rad": cam[:, :3].ravel(), "cam_m": cam[:, 3:].ravel()}
        )
        prior = 6 * n + np.arange(k * n).reshape(n, k)
        if self.dof == 6:
            out["robot_rad"], out["robot_m"] = prior[:, :3].ravel(), prior[:, 3:].ravel()
        else:
            out["robot_m"], out["robot_rad"] = prior[:, :3].ravel(), prior[:, 3].ravel()
        return out

    def information(
        self, p: np.ndarray, cam_white: np.ndarray, rob_sigma: np.ndarray, sparsity: Any = None
    ) -> tuple[Any, np.ndarray]:
        """``J`` (sparse) of the whitened residual at ``p`` by finite differences, and ``J^T J`` (dense)."""
        from scipy.optimize._numdiff import approx_derivative

        J = approx_derivative(
            lambda q: self.residuals(q, cam_white, rob_sigma),
            p,
            sparsity=self.sparsity() if sparsity is None else sparsity,
            method="2-point",
        )
        return J, (J.T @ J).toarray()


def fisher_information(
    P: np.ndarray,
    C: np.ndarray,
    configuration: Configuration,
    X: np.ndarray,
    Y: np.ndarray,
    W: np.ndarray,
    robot_sigma_deg: float,
    robot_sigma_mm: float,
    dof: int,
    constraint: VerticalConstraint | None,
    full: bool = False,
) -> np.ndarray:
    """The bound ``inv(F)`` of X and Y (12, 12), with the robot poses marginalised.

    ``full=False``: ``F = sum_i J_i^T inv(S_i) J_i`` (+ the height row), ``S_i = Sigma_C,i + J_P,i Sigma_P J_P,i^T``
    with the analytic Jacobians of :func:`handeye_cli.core.solve.refine.linearise`: by Woodbury, exactly
    the Schur complement of the full information over X, Y and every robot pose at the truth (zero residual).
    ``full=True``: that full ``J^T J`` of :class:`PairProblem` by finite differences, inverted (the check).
    """
    from handeye_cli.core.solve.refine_model import linearise

    X, Y = np.asarray(X, float), np.asarray(Y, float)
    if full:
        problem = PairProblem(P, C, configuration, X, Y, dof, constraint)
        rob = problem.robot_sigma(np.radians(robot_sigma_deg), robot_sigma_mm / 1e3)
        _, F = problem.information(np.zeros(problem.n_par), W, rob)
    else:
        source = None
        if dof == 4:
            assert constraint is not None, "a 4-DOF bound needs the height (cramer_rao_bound checks it)"
            source = constraint.given()[0]
        lin = linearise(P, se3.invert_T(C), configuration, X, Y, dof, constraint, source)
        r, m = np.radians(robot_sigma_deg) ** 2, (robot_sigma_mm / 1e3) ** 2
        S_P = np.diag([r, r, r, m, m, m] if dof == 6 else [m, m, m, r])
        S = np.linalg.inv(np.swapaxes(W, 1, 2) @ W) + lin.J_P @ S_P @ np.swapaxes(lin.J_P, 1, 2)
        F = (np.swapaxes(lin.J, 1, 2) @ np.linalg.solve(S, lin.J)).sum(0)
        if dof == 4:
            assert lin.height_grad is not None  # linearise returns it for dof == 4
            F = F + np.outer(lin.height_grad, lin.height_grad)
    eig = np.linalg.eigvalsh(F)
    if not eig[0] > 1e-14 * eig[-1]:
        raise UnsolvableError(
            "Cramer-Rao bound: the Fisher information is singular (an unobservable direction)"
        )
    return np.linalg.inv(F)[:12, :12]


@dataclass(frozen=True, eq=False)
class Bound:
    """The Cramer-Rao bound of ``[dr_X (rad), dt_X (m), dr_Y (rad), dt_Y (m)]`` (left perturbations).

    Attributes
    ----------
    covariance : ndarray, shape (12, 12)
        Inverse Fisher information, X-Y block.
    sigma_X_deg, sigma_X_mm, sigma_Y_deg, sigma_Y_mm : ndarray, shape (3,)
        Its per-axis 1-sigma.
    rot_X_deg, trans_X_mm : float
        Expected norm of X's rotation and translation error at the bound,
        ``sqrt(trace)`` of each 3x3 block (the RMS error of an efficient estimator).
    """

    covariance: np.ndarray
    sigma_X_deg: np.ndarray
    sigma_X_mm: np.ndarray
    sigma_Y_deg: np.ndarray
    sigma_Y_mm: np.ndarray
    rot_X_deg: float
    trans_X_mm: float


def cramer_rao_bound(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    X: np.ndarray,
    Y: np.ndarray,
    *,
    robot_sigma_deg: float,
    robot_sigma_mm: float,
    cam_sigma_deg: float | None = None,
    cam_sigma_mm: float | None = None,
    cam_covariances: np.ndarray | None = None,
    dof: int = 6,
    constraint: VerticalConstraint | None = None,
) -> Bound:
    """CRLB of X and Y at the geometry given (true poses, or the estimate's for a plug-in bound).

    Parameters
    ----------
    base_T_flange, cam_T_target : ndarray, shape (N, 4, 4)
        The poses where the information is evaluated, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    X, Y : ndarray, shape (4, 4)
        Where the information is evaluated.
    robot_sigma_deg, robot_sigma_mm : float
        The robot's noise, 1-sigma per axis (yaw only on 4-DOF).
    cam_sigma_deg, cam_sigma_mm : float, optional
        The camera pose's noise per axis; or ``cam_covariances`` (N, 6, 6).
    dof : {6, 4}
        Robot degrees of freedom.
    constraint : VerticalConstraint, optional
        4-DOF: the height and its ``sigma_m`` (required).

    Returns
    -------
    Bound

    Raises
    ------
    InputError
        Missing or non-positive noise, a 4-DOF bound without the height's sigma.
    UnsolvableError
        Singular information: a direction of X or Y is not observable.
    """
    configuration = Configuration(configuration)
    P = np.asarray(base_T_flange, dtype=float)
    n = P.shape[0]
    for name, v in (("robot_sigma_deg", robot_sigma_deg), ("robot_sigma_mm", robot_sigma_mm)):
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{name}: expected a positive number, got {v}")
    if cam_covariances is not None:
        W = whitening(cam_covariances, "cam_covariances")
    elif cam_sigma_deg and cam_sigma_mm and cam_sigma_deg > 0 and cam_sigma_mm > 0:
        W = np.broadcast_to(
            np.diag(1.0 / np.repeat([np.radians(cam_sigma_deg), cam_sigma_mm / 1e3], 3)), (n, 6, 6)
        )
    else:
        raise InputError("cam_sigma_deg and cam_sigma_mm (positive), or cam_covariances, are needed")
    if dof == 4 and (constraint is None or not constraint.given() or not constraint.sigma_m):
        raise InputError(
            "a 4-DOF bound needs the height and its sigma (the height is unobservable from motion)"
        )
    cov = fisher_information(
        P, cam_T_target, configuration, X, Y, W, robot_sigma_deg, robot_sigma_mm, dof, constraint
    )
    return Bound(
        covariance=cov,
        **axis_sigmas(cov),
        rot_X_deg=float(np.degrees(np.sqrt(np.trace(cov[:3, :3])))),
        trans_X_mm=float(1e3 * np.sqrt(np.trace(cov[3:6, 3:6]))),
    )
