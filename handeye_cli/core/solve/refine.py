"""Joint nonlinear refinement of X and Y with robot-pose corrections (handeye-math.md section 9).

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

The covariance of X and Y is the X-Y block of ``inv(J^T J)`` at the
solution (Gauss-Newton; with a robust loss, scipy's loss-weighted
Jacobian). Perturbations are on the left: ``R = exp(dr) R_hat``,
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


def _perturb(T0: np.ndarray, d: np.ndarray) -> np.ndarray:
    return se3.make_T(se3.matrix_from_rotvec(d[..., :3]) @ T0[..., :3, :3], T0[..., :3, 3] + d[..., 3:])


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
        1-sigma per axis of the camera pose (rotation in degrees, translation in mm).
    robot_sigma_deg, robot_sigma_mm : float
        1-sigma per axis of the reported robot pose (yaw only on 4-DOF).
    dof : {6, 4}
        Robot degrees of freedom; 4 restricts the corrections to x, y, z, yaw
        and needs ``constraint``.
    constraint : VerticalConstraint, optional
        4-DOF: the known height and its ``sigma_m`` (required).
    loss : {"linear", "soft_l1", "huber", "cauchy"}
        Robust loss on the whitened residuals (scipy ``least_squares``).
    f_scale : float
        Whitened residual at which a robust loss starts to bend.

    Returns
    -------
    RefineResult
        Refined X, Y, their covariance and the robot corrections.

    Raises
    ------
    InputError
        On a non-positive sigma, an unknown loss or dof, or a 4-DOF refinement
        without a height and its sigma.
    UnsolvableError
        When ``J^T J`` is singular at the solution.
    """
    from scipy.optimize import least_squares
    from scipy.sparse import lil_matrix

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
    }
    for name, value in sigmas.items():
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"{name}: expected a positive number, got {value}")
    P = np.asarray(base_T_flange, dtype=float)
    C_inv = se3.invert_T(np.asarray(cam_T_target, dtype=float))
    n = P.shape[0]
    k = 6 if dof == 6 else 4
    cam_sigma = np.repeat([np.radians(cam_sigma_deg), cam_sigma_mm / 1e3], 3)
    rob_sigma = np.repeat([np.radians(robot_sigma_deg), robot_sigma_mm / 1e3], 3)
    if dof == 4:
        rob_sigma = np.array([*rob_sigma[3:], rob_sigma[2]])  # [d_x, d_y, d_z, yaw]
        constraint = constraint or VerticalConstraint()
        if not constraint.given() or not constraint.sigma_m:
            raise InputError(
                "4-DOF refinement needs the height and its sigma (e.g. --target-height-sigma-mm)"
            )
        source = constraint.given()[0]
        height = float(getattr(constraint, source))

    def corrections(xi: np.ndarray) -> np.ndarray:
        if dof == 6:
            return xi
        return np.concatenate([np.zeros((n, 2)), xi[:, 3:4], xi[:, :3]], axis=1)  # [w | d]

    def residuals(p: np.ndarray) -> np.ndarray:
        X = _perturb(X0, p[:6])
        Y = _perturb(Y0, p[6:12])
        xi = p[12:].reshape(n, k)
        P_true = _perturb(P, corrections(xi))
        if configuration is Configuration.eye_to_hand:
            C_pred = se3.invert_T(X) @ P_true @ Y
        else:
            C_pred = se3.invert_T(X) @ se3.invert_T(P_true) @ Y
        parts = [(se3.log_se3(C_inv @ C_pred) / cam_sigma).ravel(), (xi / rob_sigma).ravel()]
        if dof == 4:
            if source == "target_height_m":
                predicted = (P[0, :3, :3] @ Y[:3, 3])[2]  # (R_P Y.t)_z, the same for every pose
            elif source == "target_z_in_base_m":
                predicted = Y[2, 3]
            else:
                predicted = X[2, 3]
            parts.append(np.array([(predicted - height) / constraint.sigma_m]))
        return np.concatenate(parts)

    n_res = 6 * n + k * n + (1 if dof == 4 else 0)
    sparsity = lil_matrix((n_res, 12 + k * n), dtype=int)
    for i in range(n):  # structure only: pose i's rows see X, Y and its own correction
        sparsity[6 * i : 6 * i + 6, :12] = 1
        sparsity[6 * i : 6 * i + 6, 12 + k * i : 12 + k * i + k] = 1
    sparsity[6 * n : 6 * n + k * n, 12:] = np.eye(k * n, dtype=int)
    if dof == 4:
        sparsity[n_res - 1, :12] = 1  # the height row sees X and Y
    res = least_squares(
        residuals,
        np.zeros(12 + k * n),
        jac_sparsity=sparsity,
        method="trf",
        loss=loss,
        f_scale=f_scale,
        x_scale="jac",
        ftol=1e-12,
        xtol=1e-12,
        gtol=1e-12,
    )
    J = res.jac.toarray()
    JtJ = J.T @ J
    s = np.linalg.svd(JtJ, compute_uv=False)
    if not s[-1] > 1e-14 * s[0]:
        raise UnsolvableError(
            "refine: J^T J is singular; a direction of X or Y is unobservable (4-DOF: give the height)"
        )
    cov = np.linalg.inv(JtJ)[:12, :12]
    sd = np.sqrt(np.diag(cov))
    X = _perturb(X0, res.x[:6])
    Y = _perturb(Y0, res.x[6:12])
    m = n_res - (12 + k * n)
    diagnostics = {
        "cost": float(res.cost),
        "nfev": int(res.nfev),
        "status": int(res.status),
        "chi2_per_dof": float(2 * res.cost / m) if m > 0 else float("nan"),
        "loss": loss,
        "dof": dof,
        "constraint": None
        if dof == 6
        else {"source": source, "value_m": height, "sigma_m": constraint.sigma_m},
    }
    return RefineResult(
        X=X,
        Y=Y,
        covariance=cov,
        sigma_X_deg=np.degrees(sd[:3]),
        sigma_X_mm=1e3 * sd[3:6],
        sigma_Y_deg=np.degrees(sd[6:9]),
        sigma_Y_mm=1e3 * sd[9:12],
        robot_corrections=corrections(res.x[12:].reshape(n, k)),
        diagnostics=diagnostics,
    )
