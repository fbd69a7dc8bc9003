"""Linearised refits of a refined calibration on subsets of its poses (docs/errors.md#linearised-refits).

Used by the cross-validation and the error-against-poses curve of `evaluate`.
The pose-pair refinement eliminates the robot corrections itself (in each
pose's residual covariance): its blocks come from its final Jacobian
(:func:`pair_blocks`); the corner bundle's are formed here (:func:`pose_blocks`).

A refinement (:mod:`handeye_cli.core.solve.bundle` on the corners,
:mod:`handeye_cli.core.solve.refine` on the pose pairs) minimises
``sum_i |r_i(theta, xi_i)|^2 + |r_c(theta)|^2`` over ``theta`` (X and Y, 12
left perturbations ``R = exp(dr) R0``, ``t = t0 + dt``) and a robot correction
``xi_i`` per pose that only pose ``i``'s residuals see; ``r_c`` is the 4-DOF
height prior, in every subset. Re-solving on a subset ``T`` of the poses from
scratch costs a whole refinement per subset. Here instead, once, at the full
solution:

* each ``xi_i`` is set to its optimum given ``theta`` (a few Gauss-Newton
  steps, pose by pose) and pose ``i``'s normal equations ``[A_i B_i]^T [A_i B_i]``,
  ``[A_i B_i]^T r_i`` are built (Jacobians by central differences);
* ``xi_i`` is eliminated (Schur complement): ``S_i = A^T A - A^T B (B^T B)^-1 B^T A``,
  ``g_i = A^T r - A^T B (B^T B)^-1 B^T r``.

The refit on ``T`` is then one Gauss-Newton step from the full solution,
``delta_T = -(S_c + sum_T S_i)^-1 (g_c + sum_T g_i)``. Leave-one-out is ``T`` =
all but one pose: ``-(H - S_i)^-1 (g_all - g_i)`` with ``g_all = 0`` at the
optimum, the influence of pose ``i``. It is exact for a linear model and
first-order accurate otherwise; the exact refits stay available (``handeye
evaluate --refit exact``). A calibration that is not the optimum of this
model (one from elsewhere, or perturbed) has ``g_all != 0``: the steps still
lead to each subset's optimum, not back to the calibration, so a wrong
calibration shows in its folds as it does with exact refits; the caller
first moves the linearisation point to the optimum (:func:`subset_steps` of
all poses) when that step is not small.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from handeye_cli.core import chain, se3
from handeye_cli.core.evaluate import corner_sets, corners_in_camera
from handeye_cli.core.names import Configuration

#: Central-difference step of the Jacobians (rad for rotations, m for translations).
FD_STEP = 1e-6
#: Gauss-Newton steps that put each robot correction at its optimum given X and Y.
XI_ITERATIONS = 3
#: A subset's information matrix whose smallest eigenvalue is below this fraction of its largest is singular.
SINGULAR_RTOL = 1e-12

#: Residuals of all poses, whitened, from X, Y and the corrected robot poses ``(N, 4, 4)``.
ResidualFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class PoseBlocks:
    """Each pose's share of the normal equations of ``theta`` at the full solution.

    Attributes
    ----------
    information : ndarray, shape (N, 12, 12)
        ``S_i``, robot correction eliminated.
    gradient : ndarray, shape (N, 12)
        ``g_i``, robot correction eliminated.
    prior_information : ndarray, shape (12, 12)
        ``S_c`` of the terms every subset keeps (the 4-DOF height); zeros without.
    prior_gradient : ndarray, shape (12,)
        ``g_c``.
    """

    information: np.ndarray
    gradient: np.ndarray
    prior_information: np.ndarray
    prior_gradient: np.ndarray


def perturb_left(T: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``[exp(d[:3]) R | t + d[3:]]`` for ``T`` (..., 4, 4) and ``d`` (..., 6), metres and radians."""
    T, d = np.asarray(T, dtype=float), np.asarray(d, dtype=float)
    return se3.make_T(se3.matrix_from_rotvec(d[..., :3]) @ T[..., :3, :3], T[..., :3, 3] + d[..., 3:])


def robot_correction(xi: np.ndarray, dof: int) -> np.ndarray:
    """The ``[w | d]`` (N, 6) of the refinements' robot correction parameters.

    6-DOF: ``xi`` is ``[w | d]`` already; 4-DOF: ``xi = [d_x, d_y, d_z, yaw]``
    and ``w = (0, 0, yaw)`` (the layout of ``refine`` and ``bundle_adjust``).
    """
    xi = np.asarray(xi, dtype=float)
    if dof == 6:
        return xi
    return np.concatenate([np.zeros((len(xi), 2)), xi[:, 3:4], xi[:, :3]], axis=1)


def robot_sigma(robot_sigma_mm: float, robot_sigma_deg: float, dof: int) -> np.ndarray:
    """1-sigma of each robot correction parameter (rad, m), in the layout of :func:`robot_correction`."""
    s = np.repeat([np.radians(robot_sigma_deg), robot_sigma_mm / 1e3], 3)
    return s if dof == 6 else np.array([*s[3:], s[2]])


def corner_residuals(
    views: list[list[tuple[Any, ...]]],
    configuration: Configuration,
    corner_sigma_px: float | Mapping[str, float],
) -> tuple[ResidualFn, np.ndarray]:
    """The whitened reprojection residual of every corner, as ``bundle_adjust`` forms it.

    Parameters
    ----------
    views : list of list of tuple
        Per pose: ``(camera, cam0_T_cam, points_in_target (M, 3), corners_px (M, 2))``
        of each camera that saw the board (the rig fixed).
    configuration : Configuration
    corner_sigma_px : float or mapping
        1-sigma per image axis of a corner, px; or per ``camera_id`` (each
        camera's own, as variance-component estimation gives them).

    Returns
    -------
    residual_fn : callable
        ``(X, Y, P_true (N, 4, 4)) -> (R,)`` pixel errors over ``corner_sigma_px``.
    row_pose : ndarray, shape (R,)
        The pose of each residual row.
    """
    sets = corner_sets(views)
    sigmas = [
        float(
            corner_sigma_px[c.camera.camera_id] if isinstance(corner_sigma_px, Mapping) else corner_sigma_px
        )
        for c in sets
    ]

    def residual_fn(X: np.ndarray, Y: np.ndarray, P_true: np.ndarray) -> np.ndarray:
        C0 = chain.cam_T_target(configuration, X, Y, P_true)
        parts = [
            ((c.camera.project(corners_in_camera(c, C0)) - c.corners_px) / sigma).ravel()
            for c, sigma in zip(sets, sigmas, strict=True)
        ]
        return np.concatenate(parts) if parts else np.zeros(0)

    row_pose = np.concatenate([np.repeat(c.pose, 2) for c in sets]) if sets else np.zeros(0, int)
    return residual_fn, row_pose


def pose_pair_residuals(
    cam_T_target: np.ndarray, configuration: Configuration, cam_sigma_deg: float, cam_sigma_mm: float
) -> tuple[ResidualFn, np.ndarray]:
    """The whitened camera-pose residual ``log(inv(C_i) C_pred_i)`` of ``refine``, 6 rows per pose."""
    C_inv = se3.invert_T(np.asarray(cam_T_target, dtype=float))
    sigma = np.repeat([np.radians(cam_sigma_deg), cam_sigma_mm / 1e3], 3)

    def residual_fn(X: np.ndarray, Y: np.ndarray, P_true: np.ndarray) -> np.ndarray:
        result: np.ndarray = (
            se3.log_se3(C_inv @ chain.cam_T_target(configuration, X, Y, P_true)) / sigma
        ).ravel()
        return result

    return residual_fn, np.repeat(np.arange(len(C_inv)), 6)


def height_prior(
    source: str, height_m: float, sigma_m: float, base_T_flange0: np.ndarray
) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The 4-DOF height residual (docs/four-dof.md#in-the-refinement), whitened: ``(predicted - given) / sigma``.

    Parameters
    ----------
    source : {"target_height_m", "target_z_in_base_m", "camera_z_on_flange_m"}
        Which height was given: ``(R_P Y.t)_z`` (any pose, all share base z), ``Y.t_z`` or ``X.t_z``.
    height_m, sigma_m : float
        The given height and its 1-sigma, metres.
    base_T_flange0 : ndarray, shape (4, 4)
        A reported robot pose (its rotation for ``target_height_m``).
    """
    R_P0 = np.asarray(base_T_flange0, dtype=float)[:3, :3]
    heights: dict[str, Callable[[np.ndarray, np.ndarray], float]] = {
        "target_height_m": lambda X, Y: R_P0[2] @ Y[:3, 3],
        "target_z_in_base_m": lambda X, Y: Y[2, 3],
        "camera_z_on_flange_m": lambda X, Y: X[2, 3],
    }
    predicted = heights[source]
    return lambda X, Y: np.array([(predicted(X, Y) - height_m) / sigma_m])


def _theta_jacobian(
    fn: Callable[[np.ndarray, np.ndarray], np.ndarray], X: np.ndarray, Y: np.ndarray
) -> np.ndarray:
    """Central-difference Jacobian of ``fn(X, Y)`` over the 12 left perturbations of X and Y."""
    cols = []
    for c in range(12):
        d = np.zeros(6)
        d[c % 6] = FD_STEP
        if c < 6:
            plus, minus = fn(perturb_left(X, d), Y), fn(perturb_left(X, -d), Y)
        else:
            plus, minus = fn(X, perturb_left(Y, d)), fn(X, perturb_left(Y, -d))
        cols.append((plus - minus) / (2 * FD_STEP))
    return np.stack(cols, axis=-1)


def _per_pose_sums(
    J: np.ndarray, r: np.ndarray, row_pose: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """``sum J^T J`` and ``sum J^T r`` over each pose's rows: (N, m, m) and (N, m)."""
    m = J.shape[1]
    M = np.zeros((n, m, m))
    v = np.zeros((n, m))
    np.add.at(M, row_pose, J[:, :, None] * J[:, None, :])
    np.add.at(v, row_pose, J * r[:, None])
    return M, v


def pose_blocks(
    residual_fn: ResidualFn,
    row_pose: np.ndarray,
    X: np.ndarray,
    Y: np.ndarray,
    base_T_flange: np.ndarray,
    sigma_xi: np.ndarray,
    *,
    dof: int,
    prior_fn: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    weights: np.ndarray | None = None,
) -> PoseBlocks:
    """Each pose's normal equations of ``theta`` at the full solution, robot correction eliminated.

    Parameters
    ----------
    residual_fn, row_pose
        From :func:`corner_residuals` or :func:`pose_pair_residuals`.
    X, Y : ndarray, shape (4, 4)
        The full solution, metres.
    base_T_flange : ndarray, shape (N, 4, 4)
        Reported robot poses, metres.
    sigma_xi : ndarray, shape (6,) or (4,)
        1-sigma of the robot correction parameters (:func:`robot_sigma`).
    dof : {6, 4}
    prior_fn : callable, optional
        ``(X, Y) -> (m,)`` whitened residuals that every subset keeps (the 4-DOF height).
    weights : ndarray, shape (N,), optional
        Each pose's weight on its robot prior, held at the full solution's (the corner bundle's
        robust loss per frame); 0 frees that pose's correction, so its corners say nothing of theta.

    Returns
    -------
    PoseBlocks
    """
    P = np.asarray(base_T_flange, dtype=float)
    n, k = len(P), len(sigma_xi)
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    prior_xi = w[:, None, None] * np.diag(1.0 / np.asarray(sigma_xi) ** 2)  # (N, k, k)

    def at(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Residual and its Jacobian over the robot corrections (column c of every pose at once)."""
        r = residual_fn(X, Y, perturb_left(P, robot_correction(xi, dof)))
        cols = []
        for c in range(k):
            e = np.zeros(k)
            e[c] = FD_STEP
            plus = residual_fn(X, Y, perturb_left(P, robot_correction(xi + e, dof)))
            minus = residual_fn(X, Y, perturb_left(P, robot_correction(xi - e, dof)))
            cols.append((plus - minus) / (2 * FD_STEP))
        return r, np.stack(cols, axis=-1)

    xi = np.zeros((n, k))
    for _ in range(XI_ITERATIONS):  # each pose's correction at its optimum given X and Y
        r, J_xi = at(xi)
        M, v = _per_pose_sums(J_xi, r, row_pose, n)
        xi = xi - np.linalg.solve(M + prior_xi, (v + (prior_xi @ xi[..., None])[..., 0])[..., None])[..., 0]
    r, J_xi = at(xi)
    P_true = perturb_left(P, robot_correction(xi, dof))
    J_theta = _theta_jacobian(lambda X_, Y_: residual_fn(X_, Y_, P_true), X, Y)
    M, v = _per_pose_sums(np.concatenate([J_theta, J_xi], axis=1), r, row_pose, n)
    M[:, 12:, 12:] += prior_xi
    v[:, 12:] += (prior_xi @ xi[..., None])[..., 0]
    A_B, B_B = M[:, :12, 12:], M[:, 12:, 12:]
    # eliminate xi_i: S = M_tt - M_tx M_xx^-1 M_xt, g = v_t - M_tx M_xx^-1 v_x
    sol = np.linalg.solve(B_B, np.concatenate([np.swapaxes(A_B, 1, 2), v[:, 12:, None]], axis=2))
    S = M[:, :12, :12] - A_B @ sol[:, :, :12]
    g = v[:, :12] - (A_B @ sol[:, :, 12:])[..., 0]
    H_c, g_c = np.zeros((12, 12)), np.zeros(12)
    if prior_fn is not None:
        J_c = _theta_jacobian(prior_fn, X, Y)
        H_c, g_c = J_c.T @ J_c, J_c.T @ prior_fn(X, Y)
    return PoseBlocks(information=S, gradient=g, prior_information=H_c, prior_gradient=g_c)


def pair_covariance(J_P: np.ndarray, cam_cov: np.ndarray, robot_cov: np.ndarray) -> np.ndarray:
    """``S_i = Sigma_C,i + J_P,i Sigma_P J_P,i^T`` (N, 6, 6): pose i's residual covariance in ``refine``."""
    S = np.asarray(cam_cov, dtype=float) + J_P @ np.asarray(robot_cov, dtype=float) @ np.swapaxes(J_P, 1, 2)
    result: np.ndarray = 0.5 * (S + np.swapaxes(S, 1, 2))
    return result


def whitened(e: np.ndarray, S: np.ndarray) -> np.ndarray:
    """``L_i^-1 e_i`` (N, 6) with ``L_i L_i^T = S_i``: the residuals the robust weights are taken from."""
    return np.linalg.solve(np.linalg.cholesky(S), np.asarray(e, dtype=float)[..., None])[..., 0]


def pair_blocks(
    e: np.ndarray,
    J: np.ndarray,
    S: np.ndarray,
    weights: np.ndarray | None = None,
    height: float | None = None,
    height_grad: np.ndarray | None = None,
) -> PoseBlocks:
    """Each pose's normal equations of the pose-pair refinement (:mod:`handeye_cli.core.solve.refine`).

    That refinement has the robot corrections eliminated already (in ``S_i``),
    so the blocks come straight from its final Jacobian: ``S_i = w_i J_i^T S_i^-1 J_i``,
    ``g_i = w_i J_i^T S_i^-1 e_i``, the robust weights ``w_i`` held at the full solution's.

    Parameters
    ----------
    e : ndarray, shape (N, 6)
        Residual ``log(inv(C_i) C_pred_i)`` per pose.
    J : ndarray, shape (N, 6, 12)
        Its Jacobian over ``[dr_X, dt_X, dr_Y, dt_Y]`` (left perturbations).
    S : ndarray, shape (N, 6, 6)
        Residual covariance per pose (:func:`pair_covariance`).
    weights : ndarray, shape (N,), optional
        Robust weights (1 without a robust loss).
    height, height_grad : float and ndarray (12,), optional
        The whitened 4-DOF height row and its gradient, kept in every subset.
    """
    e, J = np.asarray(e, dtype=float), np.asarray(J, dtype=float)
    w = np.ones(len(e)) if weights is None else np.asarray(weights, dtype=float)
    JtP = w[:, None, None] * np.swapaxes(J, 1, 2) @ np.linalg.inv(S)
    H_c, g_c = np.zeros((12, 12)), np.zeros(12)
    if height is not None:
        assert height_grad is not None  # given with the height
        H_c, g_c = np.outer(height_grad, height_grad), np.asarray(height_grad) * height
    return PoseBlocks(
        information=JtP @ J, gradient=(JtP @ e[..., None])[..., 0], prior_information=H_c, prior_gradient=g_c
    )


def subset_steps(blocks: PoseBlocks, train: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Newton step of ``theta`` from the full solution for each subset of the poses.

    Parameters
    ----------
    blocks : PoseBlocks
    train : ndarray of bool, shape (F, N)
        Row ``f``: the poses subset ``f`` is solved on.

    Returns
    -------
    steps : ndarray, shape (F, 12)
        ``delta_T`` (left perturbations of X then Y, rad and m); NaN rows where
        the subset's information matrix is singular.
    ok : ndarray of bool, shape (F,)
        False where singular (a direction the subset does not observe).
    """
    w = np.asarray(train, dtype=float)
    H = blocks.prior_information + np.einsum("fn,nij->fij", w, blocks.information)
    g = blocks.prior_gradient + w @ blocks.gradient
    eig = np.linalg.eigvalsh(H)
    ok = eig[:, 0] > SINGULAR_RTOL * eig[:, -1]
    steps = np.full(g.shape, np.nan)
    if ok.any():
        steps[ok] = -np.linalg.solve(H[ok], g[ok][..., None])[..., 0]
    return steps, ok


def step_size_sigma(blocks: PoseBlocks, step: np.ndarray) -> float:
    """Length of a step in standard deviations of the full solution: ``sqrt(step^T H_all step)``."""
    H_all = blocks.prior_information + blocks.information.sum(axis=0)
    return float(np.sqrt(max(step @ H_all @ step, 0.0)))


def apply_step(X: np.ndarray, Y: np.ndarray, step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """X and Y moved by a step of :func:`subset_steps`."""
    return perturb_left(X, step[:6]), perturb_left(Y, step[6:])
