"""Joint nonlinear refinement of X and Y with robot-pose corrections (docs/solvers.md#pose-pairs-only).

Maximum-likelihood estimate when both the robot and the camera are noisy,
without board corners (pose pairs only). Unknowns: X, Y and a small
correction of every robot pose, held by a Gaussian prior of the robot's
stated accuracy. Residuals, all whitened by their 1-sigma:

* camera: ``log(inv(C_i) C_pred_i)`` with the chain's prediction
  ``C_pred_i = inv(X) P'_i Y`` (eye-to-hand) or ``inv(X) inv(P'_i) Y``
  (eye-in-hand), ``[rotvec, translation]``, 6 per pose;
* robot prior: the correction of ``P'_i = [exp(w_i) R_Pi | t_Pi + d_i]``,
  6 per pose (``w_i``, ``d_i``); on a 4-DOF robot only ``d_i`` and the yaw
  ``w_i = (0, 0, psi_i)``, 4 per pose;
* 4-DOF only: the known height (section 4) with its own sigma, the only
  thing that fixes the unobservable direction.

The camera residual of pose i is whitened by its own covariance where the
pose set carries one (``cov_cam_T_target`` of PnP, over the same right
perturbation ``[rotvec, t]``), else by per-axis sigmas. With
``estimate_noise`` the scales are estimated from the residuals by
variance-component estimation (:mod:`handeye_cli.core.solve.variance`):
one factor on the given camera covariances (or the camera's rotation and
translation sigmas) and the robot's rotation and translation sigmas, so that
the refinement is the maximum-likelihood estimate of the errors-in-variables
model whatever the stated accuracies were.

The covariance of X and Y is the X-Y block of ``inv(J^T J)`` at the
solution (Gauss-Newton; with a robust loss, the Jacobian of the robustified
residual ``f sign(r) sqrt(rho((r / f)^2))``). Perturbations are on the left: ``R = exp(dr) R_hat``,
``t = t_hat + dt``, so the 1-sigma values are per base-frame (or
flange-frame) axis of X's and Y's left frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.solve.vertical import VerticalConstraint
from handeye_cli.errors import InputError, UnsolvableError
from handeye_cli.model import Configuration

LOSSES: tuple[str, ...] = ("linear", "soft_l1", "huber", "cauchy")


@dataclass(frozen=True, eq=False)
class RefineResult:
    """Outcome of :func:`refine`.

    Attributes
    ----------
    X, Y : ndarray, shape (4, 4)
        As in :class:`handeye_cli.core.solve.HandEyeResult`, metres.
    covariance : ndarray, shape (12, 12)
        Of ``[dr_X (rad), dt_X (m), dr_Y (rad), dt_Y (m)]``, left perturbations.
    sigma_X_deg, sigma_X_mm, sigma_Y_deg, sigma_Y_mm : ndarray, shape (3,)
        1-sigma per axis of the left frame of X and of Y.
    robot_corrections : ndarray, shape (N, 6)
        ``[w (rad), d (m)]`` per pose, in base; ``w = (0, 0, yaw)`` on 4-DOF.
    diagnostics : dict
        ``cost``, ``nfev``, ``chi2_per_dof``, ``loss``, ``dof``, ``status``,
        ``constraint`` (source and sigma on 4-DOF).
    noise : ComponentEstimate or None
        The variance components with ``estimate_noise`` (groups ``cam_scale``
        or ``cam_rad`` and ``cam_m``, ``robot_rad``, ``robot_m``), else None.
    """

    X: np.ndarray
    Y: np.ndarray
    covariance: np.ndarray
    sigma_X_deg: np.ndarray
    sigma_X_mm: np.ndarray
    sigma_Y_deg: np.ndarray
    sigma_Y_mm: np.ndarray
    robot_corrections: np.ndarray
    diagnostics: dict
    noise: object = None


#: Up to this many parameters the trust-region steps are solved densely (SVD): lsmr's inexact steps
#: took 12 s for 20 poses (132 parameters) here, the dense ones a fraction of it.
EXACT_MAX_PARAMETERS = 800
#: Smallest sigma taken from the data, as a fraction of the stated one (noise-free poses).
MIN_SIGMA_FRACTION = 1e-3


def _perturb(T0: np.ndarray, d: np.ndarray) -> np.ndarray:
    return se3.make_T(se3.matrix_from_rotvec(d[..., :3]) @ T0[..., :3, :3], T0[..., :3, 3] + d[..., 3:])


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


class PairProblem:
    """Parameters ``[X 6 | Y 6 | robot k per pose]``; rows ``[camera 6 per pose | robot k per pose | height]``."""

    def __init__(self, P, C, configuration, X0, Y0, dof, constraint):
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
            parts.append(np.array([(predicted - self.height) / self.constraint.sigma_m]))
        return np.concatenate(parts)

    def sparsity(self):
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

    def information(self, p, cam_white, rob_sigma, sparsity=None):
        """``J`` (sparse) of the whitened residual at ``p`` by finite differences, and ``J^T J`` (dense)."""
        from scipy.optimize._numdiff import approx_derivative

        J = approx_derivative(
            lambda q: self.residuals(q, cam_white, rob_sigma),
            p,
            sparsity=self.sparsity() if sparsity is None else sparsity,
            method="2-point",
        )
        return J, (J.T @ J).toarray()


#: The noise estimate has settled when X, Y move by less than this fraction of their sigma between rounds
#: and their sigmas change by less than this fraction.
SETTLED_FRACTION = 0.01


def _settled(previous, state) -> bool:
    (res0, cov0), (res1, cov1) = previous, state
    sd0, sd1 = np.sqrt(np.diag(cov0)[:12]), np.sqrt(np.diag(cov1)[:12])
    moved = np.max(np.abs(res1.x[:12] - res0.x[:12]) / sd1)
    return bool(moved < SETTLED_FRACTION and np.max(np.abs(sd1 / sd0 - 1.0)) < SETTLED_FRACTION)


def refine(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    X0: np.ndarray,
    Y0: np.ndarray,
    *,
    cam_sigma_deg: float,
    cam_sigma_mm: float,
    robot_sigma_deg: float,
    robot_sigma_mm: float,
    dof: int = 6,
    constraint: VerticalConstraint | None = None,
    loss: str = "linear",
    f_scale: float = 3.0,
    cam_covariances: np.ndarray | None = None,
    estimate_noise: bool = False,
) -> RefineResult:
    """Refine X and Y on the whitened robot-world residual with robot priors (section 9).

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose as reported, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per pose, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    X0, Y0 : ndarray, shape (4, 4)
        Start, e.g. from :func:`handeye_cli.core.solve.solve`.
    cam_sigma_deg, cam_sigma_mm : float
        1-sigma per axis of the camera pose (rotation in degrees, translation
        in mm); not used where ``cam_covariances`` are given.
    robot_sigma_deg, robot_sigma_mm : float
        1-sigma per axis of the reported robot pose (yaw only on 4-DOF).
    dof : {6, 4}
        Robot degrees of freedom; 4 restricts the corrections to x, y, z, yaw
        and needs ``constraint``.
    constraint : VerticalConstraint, optional
        4-DOF: the known height and its ``sigma_m`` (required).
    loss : {"linear", "soft_l1", "huber", "cauchy"}
        Robust loss on the whitened residuals.
    f_scale : float
        Whitened residual at which a robust loss starts to bend.
    cam_covariances : ndarray, shape (N, 6, 6), optional
        Covariance of each camera pose over the right perturbation
        ``[rotvec (rad), t (m)]`` (``cov_cam_T_target`` of PnP).
    estimate_noise : bool
        Estimate the camera's and the robot's noise from the residuals (see
        the module docstring); the given values are the start.

    Returns
    -------
    RefineResult
        Refined X, Y, their covariance, the robot corrections and the noise estimate.

    Raises
    ------
    InputError
        On a non-positive sigma, an unknown loss or dof, bad covariances, or a
        4-DOF refinement without a height and its sigma.
    UnsolvableError
        When ``J^T J`` is singular at the solution.
    """
    from handeye_cli.core.solve.variance import estimate_components, robust_residual, single_thread_blas

    configuration = Configuration(configuration)
    if loss not in LOSSES:
        raise InputError(f"loss: expected one of {', '.join(LOSSES)}, got {loss!r}")
    if dof not in (4, 6):
        raise InputError(f"dof: expected 4 or 6, got {dof!r}")
    sigmas = {
        "cam_sigma_deg": cam_sigma_deg,
        "cam_sigma_mm": cam_sigma_mm,
        "robot_sigma_deg": robot_sigma_deg,
        "robot_sigma_mm": robot_sigma_mm,
        "f_scale": f_scale,
    }
    for name, value in sigmas.items():
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"{name}: expected a positive number, got {value}")
    P = np.asarray(base_T_flange, dtype=float)
    n = P.shape[0]
    if dof == 4:
        constraint = constraint or VerticalConstraint()
        if not constraint.given() or not constraint.sigma_m:
            raise InputError("4-DOF refinement needs the height and its sigma (e.g. --constraint-sigma-mm)")
    problem = PairProblem(P, cam_T_target, configuration, X0, Y0, dof, constraint)
    per_pose = cam_covariances is not None
    W_given = whitening(cam_covariances, "cam_covariances") if per_pose else None
    if per_pose and W_given.shape[0] != n:
        raise InputError(f"cam_covariances: expected one per pose ({n}), got {W_given.shape[0]}")
    groups = problem.groups(per_pose)
    given = {"robot_rad": np.radians(robot_sigma_deg), "robot_m": robot_sigma_mm / 1e3}
    given.update(
        {"cam_scale": 1.0}
        if per_pose
        else {"cam_rad": np.radians(cam_sigma_deg), "cam_m": cam_sigma_mm / 1e3}
    )
    floors = {g: MIN_SIGMA_FRACTION * v for g, v in given.items()}

    def split(s: dict):
        if per_pose:
            W = W_given / s["cam_scale"]
        else:
            W = np.broadcast_to(np.diag(1.0 / np.repeat([s["cam_rad"], s["cam_m"]], 3)), (n, 6, 6))
        return W, problem.robot_sigma(s["robot_rad"], s["robot_m"])

    sparsity = problem.sparsity()
    current = {"x": np.zeros(problem.n_par)}

    def solve_once(s: dict):
        from scipy.optimize import least_squares

        W, rob_sigma = split(s)

        def fun(p):
            return robust_residual(problem.residuals(p, W, rob_sigma), loss, f_scale)

        if problem.n_par <= EXACT_MAX_PARAMETERS:
            from scipy.optimize._numdiff import approx_derivative

            # the sparse finite differences, then dense exact trust-region steps
            step = {
                "jac": lambda p: approx_derivative(fun, p, sparsity=sparsity).toarray(),
                "tr_solver": "exact",
            }
        else:
            step = {"jac_sparsity": sparsity, "tr_options": {"atol": 1e-12, "btol": 1e-12}}
        res = least_squares(
            fun, current["x"], method="trf", x_scale="jac", ftol=1e-12, xtol=1e-12, gtol=1e-12, **step
        )
        jac = res.jac if hasattr(res.jac, "toarray") else None
        current["x"] = res.x
        JtJ = res.jac.T @ res.jac
        JtJ = JtJ.toarray() if jac is not None else np.asarray(JtJ)
        eig = np.linalg.eigvalsh(JtJ)
        if not eig[0] > 1e-14 * eig[-1]:
            raise UnsolvableError(
                "refine: J^T J is singular; a direction of X or Y is unobservable (4-DOF: give the height)"
            )
        cov_full = np.linalg.inv(JtJ)
        return res.fun, res.jac, cov_full, (res, cov_full)

    with single_thread_blas():
        if estimate_noise:
            noise, (res, cov_full) = estimate_components(
                solve_once, groups, given, floors=floors, settled=_settled
            )
        else:
            noise = None
            _, _, _, (res, cov_full) = solve_once(given)
    cov = cov_full[:12, :12]
    sd = np.sqrt(np.diag(cov))
    X = _perturb(X0, res.x[:6])
    Y = _perturb(Y0, res.x[6:12])
    m = problem.n_res - problem.n_par
    diagnostics = {
        "cost": float(res.cost),
        "nfev": int(res.nfev),
        "status": int(res.status),
        "chi2_per_dof": float(2 * res.cost / m) if m > 0 else float("nan"),
        "loss": loss,
        "dof": dof,
        "constraint": None
        if dof == 6
        else {"source": problem.source, "value_m": problem.height, "sigma_m": constraint.sigma_m},
    }
    return RefineResult(
        X=X,
        Y=Y,
        covariance=cov,
        sigma_X_deg=np.degrees(sd[:3]),
        sigma_X_mm=1e3 * sd[3:6],
        sigma_Y_deg=np.degrees(sd[6:9]),
        sigma_Y_mm=1e3 * sd[9:12],
        robot_corrections=problem.corrections(res.x[12:].reshape(n, problem.k)),
        diagnostics=diagnostics,
        noise=noise,
    )
