"""The pose-pair residual and its analytic Jacobians (docs/solvers.md#pose-pairs-only).

``e_i = log(inv(C_i) C_pred_i)`` over left perturbations of X, Y and each robot pose, and the
4-DOF height row, the variance components of the residual's covariance, the normal equations
and the covariance checks from the data (block jackknife, block sandwich); used by
:mod:`handeye_cli.core.solve.refine` and :mod:`handeye_cli.core.solve.crlb`. Every sum over the
poses is one batched 6x6 product and one GEMM (100,000 poses: a few tenths of a second).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.chain import cam_T_target
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve.batched import spd_inverse as spd_inverse  # re-exported
from handeye_cli.core.solve.refine_shrink import SHRINK_PAIRS, shrink_camera_axes

#: Smallest sigma taken from the data, as a fraction of the stated one (noise-free poses).
MIN_SIGMA_FRACTION = 1e-3
#: A pose whose whitened residual exceeds this many times ``f_scale`` (in MAD scales) gets weight 0.
OUTLIER_FACTOR = 3.0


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
    return np.asarray(np.eye(3) + 0.5 * K + c * (K @ K))


@dataclass(frozen=True, eq=False)
class Linearised:
    """Residuals and analytic Jacobians at one X, Y."""

    e: np.ndarray  # (N, 6)
    J: np.ndarray  # (N, 6, 12) over [dr_X, dt_X, dr_Y, dt_Y]
    J_P: np.ndarray  # (N, 6, k) over the robot correction of each pose
    height: float | None  # (predicted - given) / sigma, 4-DOF
    height_grad: np.ndarray | None  # (12,) its gradient


def height_row(
    constraint: Any, source: str, P: np.ndarray, X: np.ndarray, Y: np.ndarray
) -> tuple[float, np.ndarray]:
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


def residual_poses(
    C_inv: np.ndarray, configuration: Configuration, X: np.ndarray, Y: np.ndarray, P: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``E_i = inv(C_i) C_pred_i`` and ``e_i = log(E_i)`` ``[rotvec, t]`` of every pose."""
    E = C_inv @ cam_T_target(configuration, X, Y, P)
    return E, se3.log_se3(E)


def linearise(
    P: np.ndarray,
    C_inv: np.ndarray,
    configuration: Configuration,
    X: np.ndarray,
    Y: np.ndarray,
    dof: int,
    constraint: Any = None,
    source: str | None = None,
    E_e: tuple[np.ndarray, np.ndarray] | None = None,
) -> Linearised:
    """``e_i`` and its Jacobians over left perturbations of X, Y and each robot pose (module docstring).

    ``E_e``: ``(E, e)`` at this X and Y when the caller has them (the step that moved there), not formed again.

    With ``E_i = inv(C_i) C_pred_i`` and ``E' = E (I + delta)``: eye-to-hand ``delta = Ad_inv(P Y) (Delta_P - Delta_X)``
    and ``Ad_inv(Y) Delta_Y``; eye-in-hand ``-Ad_inv(Y) P Delta_X``, ``Ad_inv(Y) (Delta_Y - Delta_P)``.
    ``rotvec`` moves by the right Jacobian's inverse, ``t_E`` by ``R_E``.
    """
    E, e = E_e if E_e is not None else residual_poses(C_inv, configuration, X, Y, P)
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
    h, g = height_row(constraint, source or "", P, X, Y) if dof == 4 else (None, None)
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


def _components(
    lin: Linearised, cam_cov: np.ndarray | None, cam_model: str, dof: int, cam_R: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """Unit covariance of each variance component in the residual space, (N, 6, 6) each.

    A camera-frame covariance ``Sigma`` of ``[omega, d]`` (``R' = exp(omega) R``, ``t' = t + d``) is
    ``R^T Sigma R`` per block in the residual's target frame (``cam_R`` the rotations of ``cam_T_target``).
    """
    n = lin.e.shape[0]
    out = {}
    if cam_cov is not None:
        out["cam_scale"] = cam_cov
    else:
        R = np.asarray(cam_R)  # the camera's rotations: needed without per-pose covariances
        for name, k, axes in _CAM_GROUPS[cam_model]:
            Q = np.zeros((n, 6, 6))
            Q[:, k : k + 3, k : k + 3] = np.swapaxes(R, 1, 2) @ (np.asarray(axes, float)[:, None] * R)
            out[name] = Q
    rot, trans = (slice(0, 3), slice(3, 6)) if dof == 6 else (slice(3, 4), slice(0, 3))
    for name, sl in (("robot_rad", rot), ("robot_m", trans)):
        Jg = lin.J_P[..., sl]
        out[name] = Jg @ np.swapaxes(Jg, 1, 2)
    return out


def residual_covariance(
    lin: Linearised,
    cam_cov: np.ndarray | None,
    cam_model: str,
    dof: int,
    cam_R: np.ndarray,
    theta: dict[str, float],
) -> np.ndarray:
    """``S_i = sum_g theta_g^2 Q_g,i`` (:func:`_components`) formed directly, without a dense 6x6 per
    component: a camera block ``R^T diag(d) R = d_0 I + sum_a (d_a - d_0) r_a r_a^T`` (``r_a`` the rows of
    ``R``: one outer product for ``camera_axes``, none for ``isotropic``) and one 6x6 product for the robot
    (N, 6, 6), symmetric to round-off (:func:`spd_inverse` reads its lower triangle)."""
    r, m = theta["robot_rad"] ** 2, theta["robot_m"] ** 2
    d_P = np.array([r, r, r, m, m, m] if dof == 6 else [m, m, m, r])
    S = (lin.J_P * d_P) @ np.ascontiguousarray(np.swapaxes(lin.J_P, 1, 2))
    if cam_cov is not None:
        return np.asarray(S + theta["cam_scale"] ** 2 * cam_cov)
    for k in (0, 3):
        d = sum(
            (theta[g] ** 2 * np.asarray(axes, float) for g, j, axes in _CAM_GROUPS[cam_model] if j == k),
            np.zeros(3),
        )
        block = S[:, k : k + 3, k : k + 3]
        block += d[0] * np.eye(3)
        for a in (1, 2):
            if d[a] != d[0]:
                block += (d[a] - d[0]) * (cam_R[:, a, :, None] * cam_R[:, a, None, :])
    return np.asarray(S)


def whitened_norms(e: np.ndarray, Pw: np.ndarray) -> np.ndarray:
    """``e_i^T inv(S_i) e_i`` per pose (N,), ``Pw = inv(S)``: the squared whitened residual."""
    return np.asarray(np.einsum("ni,nij,nj->n", e, Pw, e))


def weighted_products(lin: Linearised, Pw: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``w P`` (N, 6, 6) and ``w P J`` (N, 6, 12) per pose, ``P = inv(S)``: formed once for the normal
    equations and the variance components (the weights on the 6 x 6 factor, not on the (N, 6, 12) product)."""
    wPw = Pw if np.all(w == 1.0) else w[:, None, None] * Pw
    return wPw, wPw @ lin.J


def normal_equations(
    lin: Linearised, Pw: np.ndarray, w: np.ndarray, products: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``N = sum w J^T S^-1 J`` (+ height) and ``b = sum w J^T S^-1 e``: one batched 6x6 product and one GEMM
    (``products``: :func:`weighted_products`, when the caller has them)."""
    n = lin.J.shape[0]
    PJ = (products or weighted_products(lin, Pw, w))[1].reshape(6 * n, 12)  # w P J
    N = lin.J.reshape(6 * n, 12).T @ PJ
    N = 0.5 * (N + N.T)
    b = PJ.T @ lin.e.reshape(6 * n)  # Pw symmetric: (w Pw J)^T e = J^T w Pw e
    if lin.height is not None and lin.height_grad is not None:
        N = N + np.outer(lin.height_grad, lin.height_grad)
        b = b + lin.height_grad * lin.height
    return N, b


def weighted_cost(e: np.ndarray, Pw: np.ndarray, w: np.ndarray, height: float | None) -> float:
    """``sum w e^T S^-1 e`` (+ the height row squared)."""
    return float(np.dot(w, whitened_norms(e, Pw)) + (height**2 if height is not None else 0.0))


def component_terms(
    lin: Linearised,
    Q: dict[str, np.ndarray],
    theta: dict[str, float],
    Pw: np.ndarray,
    w: np.ndarray,
    N_inv: np.ndarray,
) -> dict[str, tuple[float, float, float]]:
    """Per variance component g: ``Omega_g = e^T P S_g P e``, its rows' worth ``trace(P S_g)`` and its
    redundancy ``r_g = trace(R S_g)``, ``R = P - P J inv(N) J^T P`` (weights ``w`` on P), ``S_g = theta_g^2 Q_g``.

    ``sum_i trace(N_inv J_i^T P_i S_g,i P_i J_i) = sum_i <S_g,i, H_i>`` with ``H_i = P_i J_i N_inv J_i^T P_i``,
    formed once for every component (one GEMM and one batched product), then an elementwise sum each.
    """
    Pe, wPw, H = _redundancy_parts(lin, Pw, w, N_inv)
    out = {}
    for g, Qg in Q.items():
        s2 = theta[g] ** 2
        omega = s2 * float(np.einsum("ni,nij,nj->", Pe, Qg, Pe))
        rows = s2 * float(np.einsum("nij,nij->", wPw, Qg))  # Pw, Q symmetric: trace(Pw Q)
        out[g] = (omega, rows, rows - s2 * float(np.einsum("nij,nij->", H, Qg)))
    return out


def _redundancy_parts(
    lin: Linearised,
    Pw: np.ndarray,
    w: np.ndarray,
    N_inv: np.ndarray,
    products: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``w P e`` (N, 6), ``w P`` and ``H = w P J inv(N) J^T P w`` (N, 6, 6) of :func:`component_terms`."""
    n = lin.J.shape[0]
    wPw, PJ = products or weighted_products(lin, Pw, w)
    Pe = (wPw @ lin.e[..., None])[..., 0]
    H = (PJ.reshape(6 * n, 12) @ N_inv).reshape(n, 6, 12) @ np.swapaxes(PJ, 1, 2)
    return Pe, wPw, H


def component_terms_factored(  # noqa: PLR0913 (the components' factors and the fit's state)
    lin: Linearised,
    cam_cov: np.ndarray | None,
    cam_model: str,
    dof: int,
    cam_R: np.ndarray | None,
    theta: dict[str, float],
    Pw: np.ndarray,
    w: np.ndarray,
    N_inv: np.ndarray,
    products: tuple[np.ndarray, np.ndarray] | None = None,
) -> dict[str, tuple[float, float, float]]:
    """:func:`component_terms` of :func:`_components`' components from their factors, no dense 6 x 6 per
    component formed: a camera block ``R^T diag(a) R`` gives ``x^T Q x = sum a (R x)^2`` and
    ``<A, Q> = sum a diag(R A R^T)``, a robot one ``Jg Jg^T`` gives ``|Jg^T x|^2`` and ``sum Jg * (A Jg)``."""
    if cam_cov is not None:
        return component_terms(lin, _components(lin, cam_cov, cam_model, dof, cam_R), theta, Pw, w, N_inv)
    Pe, wPw, H = _redundancy_parts(lin, Pw, w, N_inv, products)
    R = np.asarray(cam_R)
    out = {}
    for k in (0, 3):
        b = slice(k, k + 3)
        quad = np.sum((R @ Pe[:, b, None])[..., 0] ** 2, axis=0)  # (3,): sum over poses of (R x)_a^2
        diag_P = np.einsum("nab,nab->a", R @ wPw[:, b, b], R)  # sum over poses of diag(R A R^T)
        diag_H = np.einsum("nab,nab->a", R @ H[:, b, b], R)
        for g, j, axes in _CAM_GROUPS[cam_model]:
            if j == k:
                s2, a = theta[g] ** 2, np.asarray(axes, float)
                rows = s2 * float(a @ diag_P)
                out[g] = (s2 * float(a @ quad), rows, rows - s2 * float(a @ diag_H))
    rot, trans = (slice(0, 3), slice(3, 6)) if dof == 6 else (slice(3, 4), slice(0, 3))
    for g, sl in (("robot_rad", rot), ("robot_m", trans)):
        Jg, s2 = lin.J_P[..., sl], theta[g] ** 2
        rows = s2 * float(np.sum(Jg * (wPw @ Jg)))
        omega = s2 * float(np.sum(np.einsum("nkj,nk->nj", Jg, Pe) ** 2))
        out[g] = (omega, rows, rows - s2 * float(np.sum(Jg * (H @ Jg))))
    return out


def block_scores(
    lin: Linearised, Pw: np.ndarray, w: np.ndarray, groups: list[np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Per block of poses: its information ``N_b = sum w J^T S^-1 J`` (G, 12, 12) and score ``g_b`` (G, 12)."""
    Ns, gs = [], []
    for b in groups:
        PJ = Pw[b] @ lin.J[b]
        wJ = (w[b, None, None] * lin.J[b]).reshape(-1, 12)
        Ns.append(wJ.T @ PJ.reshape(-1, 12))
        gs.append(PJ.reshape(-1, 12).T @ (w[b, None] * lin.e[b]).reshape(-1))
    return np.stack(Ns), np.stack(gs)


def jackknife_blocks(n: int, blocks: int) -> list[np.ndarray]:
    """Positions ``0 .. n-1`` in ``min(blocks, n)`` blocks of consecutive ones (sizes differ by at most 1)."""
    return np.array_split(np.arange(n), min(blocks, n))


def jackknife_spread(deltas: np.ndarray) -> np.ndarray:
    """Delete-a-block jackknife covariance ``(G-1)/G sum_b (d_b - mean)(d_b - mean)^T`` of ``G`` refits' moves (G, p)."""
    d = np.asarray(deltas, dtype=float)
    d = d - d.mean(0)
    return np.asarray((d.shape[0] - 1.0) / d.shape[0] * (d.T @ d))


def jackknife_factor(cov_model: np.ndarray, cov_jackknife: np.ndarray) -> float:
    """``trace(inv(cov_model) cov_jackknife) / 12``: the mean ratio of the two, 1 when the model holds."""
    return float(np.trace(np.linalg.solve(cov_model, cov_jackknife)) / cov_model.shape[0])


def data_covariance(  # noqa: PLR0913 (the fit's state and the two estimators' settings)
    lin: Linearised,
    Pw: np.ndarray,
    w: np.ndarray,
    N: np.ndarray,
    blocks: int,
    sandwich_min_poses: int,
    products: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[str, np.ndarray]:
    """The covariance of X and Y from the data's own scatter, and which estimator formed it.

    ``"jackknife"`` (:func:`jackknife_covariance`) up to ``sandwich_min_poses`` poses, ``"sandwich"``
    (:func:`sandwich_covariance`) beyond, over the same ``blocks`` blocks of consecutive poses
    (docs/large-sets.md#the-reported-covariance).
    """
    groups = jackknife_blocks(lin.e.shape[0], blocks)
    if lin.e.shape[0] <= sandwich_min_poses:
        Nb, gb = block_scores(lin, Pw, w, groups)
        return "jackknife", jackknife_spread(
            np.stack([np.linalg.pinv(N - Nb[k]) @ gb[k] for k in range(len(groups))])
        )
    # the sandwich needs only the blocks' scores: sums of the caller's w P J against e, block by block
    PJ = (products or weighted_products(lin, Pw, w))[1]
    gb = np.stack(
        [PJ[b[0] : b[-1] + 1].reshape(-1, 12).T @ lin.e[b[0] : b[-1] + 1].reshape(-1) for b in groups]
    )
    return "sandwich", _sandwich(N, gb)


def jackknife_covariance(lin: Linearised, Pw: np.ndarray, w: np.ndarray, blocks: int) -> np.ndarray:
    """The delete-a-block jackknife covariance of X and Y, linearised at the solution (one 12x12 solve a block).

    ``G`` blocks of consecutive poses (a pose per block when there are fewer than ``blocks``); without
    block b the estimate moves by ``delta_b = inv(N - N_b) g_b``, ``g_b = sum_(i in b) w_i J_i^T inv(S_i) e_i``,
    and the covariance is ``(G-1)/G sum_b (delta_b - mean)(delta_b - mean)^T``. Right whatever the noise's
    covariance, and with errors correlated between neighbouring poses (a stream), as long as the blocks are
    independent; the model's ``inv(N)`` is right only if every ``S_i`` is and the poses are independent.
    """
    N, _ = normal_equations(lin, Pw, w)
    groups = jackknife_blocks(lin.e.shape[0], blocks)
    Nb, gb = block_scores(lin, Pw, w, groups)
    return jackknife_spread(np.stack([np.linalg.pinv(N - Nb[k]) @ gb[k] for k in range(len(groups))]))


def sandwich_covariance(lin: Linearised, Pw: np.ndarray, w: np.ndarray, blocks: int) -> np.ndarray:
    """The block sandwich ``inv(N) [G/(G-1) sum_b (g_b - mean)(g_b - mean)^T] inv(N)`` over ``G`` blocks.

    The first-order form of :func:`jackknife_covariance`: ``inv(N - N_b) = inv(N) + O(1/G)`` when no block
    holds much of the information, as on a large set; it leaves out each block's pull on its own fit
    (its leverage), which on a small set, a pose or two per block, is what the jackknife's refits see.
    """
    N, _ = normal_equations(lin, Pw, w)
    _, gb = block_scores(lin, Pw, w, jackknife_blocks(lin.e.shape[0], blocks))
    return _sandwich(N, gb)


def _sandwich(N: np.ndarray, gb: np.ndarray) -> np.ndarray:
    G = gb.shape[0]
    d = gb - gb.mean(0)
    N_inv = np.linalg.pinv(N)
    return np.asarray(N_inv @ (G / (G - 1.0) * (d.T @ d)) @ N_inv)


def robust_weights(r: np.ndarray, loss: str, f_scale: float) -> tuple[np.ndarray, float]:
    """Per-pose weights from whitened residuals ``r`` (N, k), and the data's scale (from the median norm)."""
    r = np.asarray(r, dtype=float)
    return robust_weights_of_norms(np.sum(r**2, axis=1), r.shape[1], loss, f_scale)


def robust_weights_of_norms(q: np.ndarray, k: int, loss: str, f_scale: float) -> tuple[np.ndarray, float]:
    """:func:`robust_weights` from each pose's squared whitened norm ``q = |r_i|^2`` (N,) of ``k`` components."""
    n = q.shape[0]
    if loss == "linear":
        return np.ones(n), 1.0
    # the scale from each pose's whitened norm, not from the pooled components: a component the data
    # hold exactly (noise-free rotations, a sigma at its floor) would put the pooled median near zero
    # and weigh every pose out. For Gaussian residuals, |r_i|^2 is chi-square with k degrees of freedom,
    # whose median is k (1 - 2 / (9 k))^3 (Wilson-Hilferty).
    u = np.sqrt(np.maximum(q, 0.0) / k)
    from handeye_cli.core.solve.variance import median

    scale = median(u) / (1.0 - 2.0 / (9.0 * k)) ** 1.5
    if not scale > MIN_SIGMA_FRACTION:
        # below the sigmas' floor: the residuals are round-off (noise-free poses), nothing to weigh
        return np.ones(n), scale
    u = u / scale
    z = (u / f_scale) ** 2
    if loss == "huber":
        w = np.where(z <= 1.0, 1.0, 1.0 / np.sqrt(np.maximum(z, 1.0)))
    elif loss == "soft_l1":
        w = 1.0 / np.sqrt(1.0 + z)
    else:
        w = 1.0 / (1.0 + z)
    return np.where(u > OUTLIER_FACTOR * f_scale, 0.0, w), scale


def update_components(
    lin: Linearised,
    Q: dict[str, np.ndarray] | None,
    theta: dict[str, float],
    Pw: np.ndarray,
    w: np.ndarray,
    N_inv: np.ndarray,
    given: dict[str, float],
    floors: dict[str, float],
    frozen: set[str] | None = None,
    terms: dict[str, tuple[float, float, float]] | None = None,
) -> tuple[dict[str, float], dict[str, float], dict[str, bool]]:
    """One Foerstner step of every variance component (module docstring); the new sigmas, redundancies, estimated.

    A component whose redundancy falls below ``MIN_REDUNDANCY`` after it was estimated (one the data no
    longer check, e.g. a camera translation sigma at its floor beside the robot's) keeps its value and is
    added to ``frozen`` (a set, updated): reset to the stated value it would flip in and out of the
    estimate every iteration, and X and Y would never settle (the bundle's rule, ``variance.py``).
    The ``camera_axes`` pairs (tilt / roll, lateral / depth) are then shrunk toward their common value by
    as much as their split's own sampling error allows (:func:`refine_shrink.shrink_camera_axes`).
    """
    from handeye_cli.core.solve.variance import MAX_NEWTON_POWER, MIN_REDUNDANCY, NEWTON_RANGE

    frozen = set() if frozen is None else frozen
    if terms is None:  # else :func:`component_terms_factored`'s, formed by the caller
        terms = component_terms(lin, Q or {}, theta, Pw, w, N_inv)
    new, redundancy, estimated = dict(theta), {}, {}
    for g, (omega, rows, r) in terms.items():
        redundancy[g] = r
        if g in frozen or r < MIN_REDUNDANCY:
            if g not in frozen and theta[g] != given[g]:
                frozen.add(g)  # estimated before: keep it
            new[g], estimated[g] = (theta[g] if g in frozen else given[g]), False
            continue
        ratio = omega / r
        power = (
            min(0.5 * (1.0 + rows / r), MAX_NEWTON_POWER) if 1 / NEWTON_RANGE < ratio < NEWTON_RANGE else 1.0
        )
        new[g], estimated[g] = max(theta[g] * ratio ** (0.5 * power), floors[g]), True
    if any(g in terms for g, _ in SHRINK_PAIRS):
        new = shrink_camera_axes(new, redundancy, estimated, floors)
    return new, redundancy, estimated
