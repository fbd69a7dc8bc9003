"""The Gauss-Newton refinement of a board pose (``pnp.py``): residuals, Jacobians, steps.

The residuals are the distorted-pixel reprojection errors of ``camera.project`` over
``cam_T_target @ exp_se3(delta)``, delta = [rotvec rad, translation m] in the target frame.
``_linearise`` gives them with their analytic Jacobian (one pass over the points);
``_jacobian``, central or forward differences, stays for the fisheye and for callers that
differentiate a pose's projection numerically (``stages/plan.py``). Numpy in, numpy out.
"""

from __future__ import annotations

import math

import numpy as np

from handeye_cli.core.camera import CameraModel, projection_jacobian
from handeye_cli.core.se3 import apply_T, exp_se3

# Central-difference step of the numerical PnP Jacobian, rad and m: the truncation error is
# ~h^2 relative, the rounding error ~1e-16 / h.
_JACOBIAN_STEP = 1e-6
_STEPS_PLUS = exp_se3(np.eye(6) * _JACOBIAN_STEP)  # (6, 4, 4): the Jacobian's perturbations
_STEPS_MINUS = exp_se3(-np.eye(6) * _JACOBIAN_STEP)
_GN_MAX_ITER = 30


def _residuals(
    cam_T_target: np.ndarray, obj: np.ndarray, corners: np.ndarray, camera: CameraModel
) -> np.ndarray:
    """Reprojection residuals, shape (2 N,), px: ``[du_0, dv_0, du_1, ...]``."""
    r: np.ndarray = (camera.project(apply_T(cam_T_target, obj)) - corners).ravel()
    return r


def _jacobian(
    cam_T_target: np.ndarray,
    obj: np.ndarray,
    corners: np.ndarray,
    camera: CameraModel,
    *,
    central: bool = True,
    at: np.ndarray | None = None,
) -> np.ndarray:
    """d residuals / d delta at 0 for ``cam_T_target @ exp_se3(delta)``, shape (2 N, 6).

    Central differences for the covariance; the iterations make do with
    forward differences from the residuals ``at`` the current pose, at half
    the cost.
    """
    # All perturbed poses projected in one call (the per-step Python overhead dominated).
    steps = _STEPS_PLUS if not central else np.concatenate([_STEPS_PLUS, _STEPS_MINUS])
    poses = cam_T_target @ steps  # (6 or 12, 4, 4)
    pts = obj @ poses[:, :3, :3].transpose(0, 2, 1) + poses[:, None, :3, 3]
    r = (camera.project(pts.reshape(-1, 3)).reshape(len(poses), -1, 2) - corners).reshape(len(poses), -1)
    J: np.ndarray = ((r[:6] - r[6:]) / (2 * _JACOBIAN_STEP)).T if central else ((r - at) / _JACOBIAN_STEP).T
    return J


def _linearise(
    cam_T_target: np.ndarray, obj: np.ndarray, corners: np.ndarray, camera: CameraModel
) -> tuple[np.ndarray, np.ndarray]:
    """Residuals (2 N,), px, and their analytic Jacobian (2 N, 6) in delta, for ``cam_T_target @ exp_se3(delta)``.

    A target point ``p`` maps to ``q = R exp(w) p + R v + t``, whose derivative at delta = 0 is
    ``R [-[p]_x, I]``: a pixel row ``a = d px / dq R`` gives ``p x a`` for the rotation and ``a``
    for the translation. The lens's derivative ``d px / dq`` is the bundle's,
    :func:`handeye_cli.core.camera.projection_jacobian`, for the pinhole models; the fisheye keeps
    ``_jacobian``'s central differences. One call replaces the 6 or 12 projections of the finite
    differences (measured on 200 simulated views: poses within 2e-9, covariances within 2e-8
    relative, of those the finite differences gave).
    """
    if camera.distortion_model == "equidistant":  # central differences (12 projections)
        return _residuals(cam_T_target, obj, corners, camera), _jacobian(cam_T_target, obj, corners, camera)
    R = cam_T_target[:3, :3]
    q = obj @ R.T + cam_T_target[:3, 3]
    uv, D = projection_jacobian(camera, q)  # D: d pixel / dq, (N, 2, 3)
    a = D @ R  # (N, 2, 3): d pixel / d (R v)
    J = np.empty((len(q), 2, 6))
    p0, p1_, p2_ = obj[:, 0, None], obj[:, 1, None], obj[:, 2, None]
    J[..., 0] = p1_ * a[..., 2] - p2_ * a[..., 1]
    J[..., 1] = p2_ * a[..., 0] - p0 * a[..., 2]
    J[..., 2] = p0 * a[..., 1] - p1_ * a[..., 0]
    J[..., 3:] = a
    r: np.ndarray = (uv - corners).ravel()
    return r, J.reshape(-1, 6)


def _exp_step(xi: np.ndarray) -> np.ndarray:
    """``exp_se3`` of one 6-vector, (4, 4): Rodrigues in scalars (the batched version costs 10x more here)."""
    wx, wy, wz = float(xi[0]), float(xi[1]), float(xi[2])
    theta2 = wx * wx + wy * wy + wz * wz
    theta = math.sqrt(theta2)
    if theta < 1e-6:
        a, b = 1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0
    else:
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / theta2
    # I + a K + b K^2 with K = [w]_x and K^2 = w w^T - |w|^2 I
    return np.array(
        [
            [1.0 + b * (wx * wx - theta2), -a * wz + b * wx * wy, a * wy + b * wx * wz, float(xi[3])],
            [a * wz + b * wx * wy, 1.0 + b * (wy * wy - theta2), -a * wx + b * wy * wz, float(xi[4])],
            [-a * wy + b * wx * wz, a * wx + b * wy * wz, 1.0 + b * (wz * wz - theta2), float(xi[5])],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _gn_step(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The Gauss-Newton step ``argmin |J s + r|``: normal equations, least squares if they are singular."""
    step: np.ndarray
    try:
        step = np.linalg.solve(J.T @ J, -(J.T @ r))
    except np.linalg.LinAlgError:
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
    return step


def _refine_pose(
    start: np.ndarray,
    obj: np.ndarray,
    corners: np.ndarray,
    camera: CameraModel,
    rJ: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[float, np.ndarray, np.ndarray] | None:
    """Gauss-Newton with step halving on the distorted-pixel reprojection error.

    ``rJ``: the start's ``_linearise``, when known. Every trial pose is linearised at once (most
    are accepted, and then its Jacobian is the next iteration's).

    Returns
    -------
    (cost, cam_T_target, jacobian) or None
        Sum of squared residuals, px^2, the pose and the residuals' Jacobian there (2 N, 6);
        None if the pose puts a point behind the camera or the iteration breaks down.
    """
    T = start
    r, J = _linearise(T, obj, corners, camera) if rJ is None else rJ
    cost = float(r @ r)
    for _ in range(_GN_MAX_ITER):
        step = _gn_step(J, r)
        if not np.all(np.isfinite(step)) or np.max(np.abs(step)) < 1e-10:
            break  # converged (see below): halving a step this small only burns residual evaluations
        for _halving in range(20):
            trial = T @ _exp_step(step)
            trial_r, trial_J = _linearise(trial, obj, corners, camera)
            trial_cost = float(trial_r @ trial_r)
            if trial_cost <= cost:
                break
            step = step / 2
        else:
            break
        T, r, J, previous, cost = trial, trial_r, trial_J, cost, trial_cost
        # 1e-10 rad or m moves a point by ~1e-7 px at f = 1000 px and 1 m: far below any noise.
        if np.max(np.abs(step)) < 1e-10 or previous - cost <= 1e-12 * previous:
            break
    if not np.isfinite(cost) or np.any(apply_T(T, obj)[:, 2] <= 0):
        return None
    return cost, T, J
