"""The pose-pair residual and its analytic Jacobians (docs/solvers.md#pose-pairs-only).

``e_i = log(inv(C_i) C_pred_i)`` over left perturbations of X, Y and each robot pose, and the
4-DOF height row, and the variance components of the residual's covariance; used by
:mod:`handeye_cli.core.solve.refine` and :mod:`handeye_cli.core.solve.crlb`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.chain import cam_T_target
from handeye_cli.core.names import Configuration


def _skew(v: np.ndarray) -> np.ndarray:
    """``skew(v)`` (..., 3, 3), by assignment (``se3.skew`` stacks, 5x slower on small batches)."""
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return K


def _adjoint(T: np.ndarray) -> np.ndarray:
    """``Ad_T`` (..., 6, 6) on twists ``[omega; v]``: ``(R omega, R v + t x R omega)``."""
    R, t = T[..., :3, :3], T[..., :3, 3]
    out = np.zeros(T.shape[:-2] + (6, 6))
    out[..., :3, :3] = R
    out[..., 3:, 3:] = R
    out[..., 3:, :3] = _skew(t) @ R
    return out


def _twist_of_perturbation(t: np.ndarray) -> np.ndarray:
    """``[w; d] -> [omega; v] = [w; d + t x w]``: the refinements' perturbation ``[exp(w) R | t + d]`` as a twist."""
    out = np.broadcast_to(np.eye(6), t.shape[:-1] + (6, 6)).copy()
    out[..., 3:, :3] = _skew(t)
    return out


def _right_jacobian_inverse(phi: np.ndarray) -> np.ndarray:
    """``d rotvec(R exp(dphi)) / d dphi`` at ``rotvec(R) = phi`` (..., 3, 3)."""
    theta = np.linalg.norm(phi, axis=-1)[..., None, None]
    K = _skew(phi)
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    c = np.where(small, 1.0 / 12.0, 1.0 / safe**2 - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(safe)))
    return np.eye(3) + 0.5 * K + c * (K @ K)


@dataclass(frozen=True, eq=False)
class Linearised:
    """Residuals and analytic Jacobians at one X, Y."""

    e: np.ndarray  # (N, 6)
    J: np.ndarray  # (N, 6, 12) over [dr_X, dt_X, dr_Y, dt_Y]
    J_P: np.ndarray  # (N, 6, k) over the robot correction of each pose
    height: float | None  # (predicted - given) / sigma, 4-DOF
    height_grad: np.ndarray | None  # (12,) its gradient


def height_row(constraint, source: str, P: np.ndarray, X: np.ndarray, Y: np.ndarray):
    """The 4-DOF height row (docs/four-dof.md#in-the-refinement), whitened, and its gradient over ``[X | Y]``."""
    g = np.zeros(12)
    if source == "target_height_m":
        predicted, g[9:12] = (P[0, :3, :3] @ Y[:3, 3])[2], P[0, 2, :3]  # (R_P Y.t)_z, the same for every pose
    elif source == "target_z_in_base_m":
        predicted, g[11] = Y[2, 3], 1.0
    else:
        predicted, g[5] = X[2, 3], 1.0
    sigma = constraint.sigma_m
    return (predicted - getattr(constraint, source)) / sigma, g / sigma


def linearise(P, C_inv, configuration, X, Y, dof, constraint=None, source=None) -> Linearised:
    """``e_i`` and its Jacobians over left perturbations of X, Y and each robot pose (module docstring).

    With ``E_i = inv(C_i) C_pred_i`` and ``E' = E (I + delta)``: eye-to-hand ``delta = Ad_inv(P Y) (Delta_P - Delta_X)``
    and ``Ad_inv(Y) Delta_Y``; eye-in-hand ``-Ad_inv(Y) P Delta_X``, ``Ad_inv(Y) (Delta_Y - Delta_P)``.
    ``rotvec`` moves by the right Jacobian's inverse, ``t_E`` by ``R_E``.
    """
    E = C_inv @ cam_T_target(configuration, X, Y, P)
    e = se3.log_se3(E)
    D = np.zeros(E.shape[:-2] + (6, 6))
    D[:, :3, :3] = _right_jacobian_inverse(e[:, :3])
    D[:, 3:, 3:] = E[:, :3, :3]
    Y_inv = se3.invert_T(Y)
    if configuration is Configuration.eye_to_hand:
        A_P = _adjoint(se3.invert_T(P @ Y))
        A_X, A_Y = -A_P, _adjoint(Y_inv)
    else:
        A_Y = _adjoint(Y_inv)
        A_X, A_P = -_adjoint(Y_inv @ P), -A_Y
    J = np.concatenate(
        [D @ A_X @ _twist_of_perturbation(X[:3, 3]), D @ A_Y @ _twist_of_perturbation(Y[:3, 3])], -1
    )
    J_P = D @ (A_P @ _twist_of_perturbation(P[:, :3, 3]))
    if dof == 4:
        J_P = J_P[..., [3, 4, 5, 2]]  # [d_x, d_y, d_z, yaw]
    h, g = height_row(constraint, source, P, X, Y) if dof == 4 else (None, None)
    return Linearised(e=e, J=J, J_P=J_P, height=h, height_grad=g)


#: Camera noise models without per-pose covariances (``cam_model``): ``isotropic`` (one rotation and one
#: translation variance) or ``camera_axes`` (tilt about the camera's x, y vs roll about its optical axis z;
#: translation across the optical axis vs along it: PnP is least certain in depth and tilt).
CAM_MODELS: tuple[str, ...] = ("camera_axes", "isotropic")
_CAM_GROUPS = {
    "isotropic": (("cam_rad", 0, (1, 1, 1)), ("cam_m", 3, (1, 1, 1))),
    "camera_axes": (
        ("cam_rad_tilt", 0, (1, 1, 0)),
        ("cam_rad_roll", 0, (0, 0, 1)),
        ("cam_m_lateral", 3, (1, 1, 0)),
        ("cam_m_depth", 3, (0, 0, 1)),
    ),
}


def _components(lin: Linearised, cam_cov, cam_model: str, dof: int, cam_R=None) -> dict[str, np.ndarray]:
    """Unit covariance of each variance component in the residual space, (N, 6, 6) each.

    A camera-frame covariance ``Sigma`` of ``[omega, d]`` (``R' = exp(omega) R``, ``t' = t + d``) is
    ``R^T Sigma R`` per block in the residual's target frame (``cam_R`` the rotations of ``cam_T_target``).
    """
    n = lin.e.shape[0]
    out = {}
    if cam_cov is not None:
        out["cam_scale"] = cam_cov
    else:
        for name, k, axes in _CAM_GROUPS[cam_model]:
            Q = np.zeros((n, 6, 6))
            Q[:, k : k + 3, k : k + 3] = np.swapaxes(cam_R, 1, 2) @ (np.asarray(axes, float)[:, None] * cam_R)
            out[name] = Q
    rot, trans = (slice(0, 3), slice(3, 6)) if dof == 6 else (slice(3, 4), slice(0, 3))
    for name, sl in (("robot_rad", rot), ("robot_m", trans)):
        Jg = lin.J_P[..., sl]
        out[name] = Jg @ np.swapaxes(Jg, 1, 2)
    return out
