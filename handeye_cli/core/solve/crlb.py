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

import numpy as np

from handeye_cli.core.solve.refine import PairProblem, whitening
from handeye_cli.core.solve.vertical import VerticalConstraint
from handeye_cli.errors import InputError, UnsolvableError
from handeye_cli.model import Configuration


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
    problem = PairProblem(
        P, cam_T_target, configuration, np.asarray(X, float), np.asarray(Y, float), dof, constraint
    )
    rob = problem.robot_sigma(np.radians(robot_sigma_deg), robot_sigma_mm / 1e3)
    _, F = problem.information(np.zeros(problem.n_par), W, rob)
    eig = np.linalg.eigvalsh(F)
    if not eig[0] > 1e-14 * eig[-1]:
        raise UnsolvableError(
            "Cramer-Rao bound: the Fisher information is singular (an unobservable direction)"
        )
    cov = np.linalg.inv(F)[:12, :12]
    sd = np.sqrt(np.diag(cov))
    return Bound(
        covariance=cov,
        sigma_X_deg=np.degrees(sd[:3]),
        sigma_X_mm=1e3 * sd[3:6],
        sigma_Y_deg=np.degrees(sd[6:9]),
        sigma_Y_mm=1e3 * sd[9:12],
        rot_X_deg=float(np.degrees(np.sqrt(np.trace(cov[:3, :3])))),
        trans_X_mm=float(1e3 * np.sqrt(np.trace(cov[3:6, 3:6]))),
    )
