"""Analytic Jacobian of the corner bundle's whitened, robust residual (docs/bundle-speed.md).

The bundle's parameters are left perturbations accumulated from a start (``R = exp(w) R0``,
``t = t0 + d``; :func:`handeye_cli.core.chain.perturb`), so the derivative of a rotated vector in
``w`` at a non-zero ``w`` carries the left Jacobian of SO(3): ``exp(w + e) ~ exp(J_l(w) e) exp(w)``,

    d(exp(w) R0 r) / dw = -[R r]_x J_l(w),        d(R^T u) / dw = R^T [u]_x J_l(w).

A corner ``p`` of camera ``k`` at frame ``i`` goes through the chain ``C = inv(rig_k) chain(X, Y, P_i)``
(eye-to-hand ``inv(X) P Y``, eye-in-hand ``inv(X) inv(P) Y``), then the view correction
``q = exp(w_e) R_C p + t_C + d_e`` and the camera model. Each factor contributes the rule above at
the point that reaches it; the view correction turns ``dq`` into ``E (dC p - dC 0) + dC 0``.
The camera model's own derivative (:func:`handeye_cli.core.camera.projection_jacobian`, shared with
the PnP refinement) covers every distortion model; the systematic robot models' (:func:`systematic_tangents`) every
model of :mod:`handeye_cli.core.solve.systematic`. The robust transform of
:func:`handeye_cli.core.solve.variance.robust_residual` multiplies each row by its derivative
(:func:`robust_derivative`).

:func:`linearise` returns the Jacobian in the blocks the normal equations need: the global columns
(X, Y, rig, systematic) of every corner row densely, and per row its frame's local columns (robot
correction, the views' corrections), with the priors' diagonals; :meth:`Linearisation.sparse`
assembles the same numbers as a CSR matrix on :meth:`Problem.sparsity`'s pattern.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.camera import projection_jacobian
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve.variance import rho, robust_residual

if TYPE_CHECKING:
    from handeye_cli.core.solve.bundle_problem import Problem

__all__ = [
    "Linearisation",
    "left_jacobian",
    "linearise",
    "projection_jacobian",
    "robust_derivative",
    "systematic_tangents",
]

_SMALL_ANGLE = 1e-5


def left_jacobian(w: np.ndarray) -> np.ndarray:
    """``J_l(w)`` (..., 3, 3) of SO(3): ``exp(w + e) = exp(J_l(w) e) exp(w)`` to first order in ``e``."""
    w = np.asarray(w, dtype=float)
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    K = se3.skew(w)
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    b = np.where(small, 1.0 / 6.0 - theta**2 / 120.0, (safe - np.sin(safe)) / safe**3)
    out: np.ndarray = np.eye(3) + a * K + b * (K @ K)
    return out


def robust_derivative(r: np.ndarray, loss: str, f_scale: float) -> np.ndarray:
    """``d robust_residual(r) / dr`` per row: 1 for ``linear`` and inside the loss's bend."""
    if loss == "linear":
        return np.ones_like(r)
    z = (r / f_scale) ** 2
    rho_z = rho(z, loss)
    if loss == "soft_l1":
        drho = 1.0 / np.sqrt(1.0 + z)
    elif loss == "huber":
        drho = np.where(z <= 1.0, 1.0, 1.0 / np.sqrt(np.maximum(z, 1.0)))
    else:  # cauchy
        drho = 1.0 / (1.0 + z)
    # |r| rho'(z) / (f sqrt(rho(z))), which tends to rho'(0) = 1 at r = 0
    tiny = z < 1e-16
    safe = np.where(tiny, 1.0, rho_z)
    return np.where(tiny, 1.0, np.abs(r) * drho / (f_scale * np.sqrt(safe)))


def systematic_tangents(model: Any, P: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Derivative of ``model.true_poses(P, s)`` in the model's parameters ``s``, per pose.

    Returns ``(omega (n, 3, m), dt (n, 3, m))``: the rotation's left tangent
    (``dR = [omega ds]_x R``) and the translation's derivative, m = ``model.size``.
    """
    n, m = P.shape[0], int(model.size)
    omega, dt = np.zeros((n, 3, m)), np.zeros((n, 3, m))
    if m == 0:
        return omega, dt
    t_rep = P[:, :3, 3]
    if model.name == "affine":
        A_inv = np.linalg.inv(np.eye(3) + s.reshape(3, 3))
        t = t_rep @ A_inv.T
        for a in range(3):
            for b in range(3):  # t = inv(I + A) t': dt / dA_ab = -inv(I + A) e_a t_b
                dt[:, :, 3 * a + b] = -A_inv[:, a][None, :] * t[:, b : b + 1]
    elif model.name in ("scale", "scale+yaw_scale"):
        for a in range(3):  # t = t' / (1 + s)
            dt[:, a, a] = -t_rep[:, a] / (1.0 + s[a]) ** 2
    if model.name in ("yaw_scale", "scale+yaw_scale"):
        R = P[:, :3, :3]
        yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])  # R = Rz(yaw / (1 + s) - yaw) R'
        omega[:, 2, m - 1] = -yaw / (1.0 + s[m - 1]) ** 2
    return omega, dt


@dataclass(eq=False)
class Linearisation:
    """Residual and Jacobian of the robust, whitened bundle residual at one point, in blocks.

    ``r`` is :meth:`Problem.residuals` through ``robust_residual``; ``corner_global`` (m_c, g) the
    corner rows' derivatives in the global columns ``[0, g)``; ``corner_local`` (m_c, b) in their
    frame's local columns (``[robot k | view 6 per camera]``, view slots of cameras that did not
    see the frame unused), ``corner_frame`` (m_c,) the frame of each corner row;
    ``prior_diag`` (n, b) the derivative of each frame's prior rows in its own local columns (the
    robot prior, the views' priors); ``height`` (g,) the 4-DOF height row's (None on 6-DOF).
    """

    problem: Problem
    r: np.ndarray
    corner_global: np.ndarray
    corner_local: np.ndarray
    corner_frame: np.ndarray
    prior_diag: np.ndarray
    height: np.ndarray | None

    @property
    def cost(self) -> float:
        return float(0.5 * self.r @ self.r)

    def sparse(self) -> Any:
        """The Jacobian as a scipy CSR matrix (n_res, n_par) on the problem's sparsity pattern."""
        from scipy.sparse import csr_matrix

        pr = self.problem
        layout = local_layout(pr)
        cols_g = np.arange(pr.i_rob)
        rows, cols, vals = [], [], []
        for k, rr in enumerate(pr.corner_rows):
            used = np.flatnonzero(_global_columns(pr, k))
            rows.append(np.repeat(rr, used.size))
            cols.append(np.tile(cols_g[used], rr.size))
            vals.append(self.corner_global[rr][:, used].ravel())
            slots = layout.slots_of_camera(k)
            f = self.corner_frame[rr]
            lc = layout.columns[f][:, slots]  # (rows, k + 6 or k)
            rows.append(np.repeat(rr, slots.size))
            cols.append(lc.ravel())
            vals.append(self.corner_local[rr][:, slots].ravel())
        # priors: robot rows then view rows, one column each
        kd = pr.k_dof
        rows.append(pr.i_prior + np.arange(kd * pr.n))
        cols.append(pr.i_rob + np.arange(kd * pr.n))
        vals.append(self.prior_diag[:, :kd].ravel())
        if pr.n_views:
            vrows, vcols, vvals = layout.view_prior_entries(self.prior_diag)
            rows.append(vrows)
            cols.append(vcols)
            vals.append(vvals)
        if self.height is not None:
            rows.append(np.full(12, pr.n_res - 1))
            cols.append(np.arange(12))
            vals.append(self.height[:12])
        r_a, c_a, v_a = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
        return csr_matrix((v_a, (r_a, c_a)), shape=(pr.n_res, pr.n_par))


@dataclass(eq=False)
class LocalLayout:
    """Per frame, the parameter column of each local slot (-1: a view the frame does not have)."""

    problem: Problem
    columns: np.ndarray  # (n, b) int
    size: int  # b

    def slots_of_camera(self, k: int) -> np.ndarray:
        kd = self.problem.k_dof
        if not self.problem.n_views:
            return np.arange(kd)
        out: np.ndarray = np.r_[np.arange(kd), kd + 6 * k + np.arange(6)]
        return out

    def view_prior_entries(self, prior_diag: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows, columns and values of the view priors from the frames' local diagonals."""
        pr = self.problem
        rows, cols, vals = [], [], []
        kd = pr.k_dof
        for k, frames in enumerate(pr.view_frames):
            v = pr.view_start[k] + np.arange(len(frames))
            slot = kd + 6 * k + np.arange(6)
            rows.append((pr.i_vprior + 6 * v[:, None] + np.arange(6)).ravel())
            cols.append((pr.i_view + 6 * v[:, None] + np.arange(6)).ravel())
            vals.append(prior_diag[frames][:, slot].ravel())
        return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)


def local_layout(problem: Problem) -> LocalLayout:
    """The frames' local slots ``[robot k | view 6 per camera]`` and their parameter columns (cached)."""
    cached = getattr(problem, "_local_layout", None)
    if cached is not None:
        return cached  # type: ignore[no-any-return]
    kd = problem.k_dof
    b = kd + (6 * problem.n_cam if problem.n_views else 0)
    columns = np.full((problem.n, b), -1, dtype=int)
    columns[:, :kd] = problem.i_rob + kd * np.arange(problem.n)[:, None] + np.arange(kd)
    if problem.n_views:
        for k, frames in enumerate(problem.view_frames):
            v = problem.view_start[k] + np.arange(len(frames))
            columns[frames, kd + 6 * k : kd + 6 * k + 6] = problem.i_view + 6 * v[:, None] + np.arange(6)
    layout = LocalLayout(problem, columns, b)
    problem._local_layout = layout  # type: ignore[attr-defined]
    return layout


def _global_columns(problem: Problem, k: int) -> np.ndarray:
    """Which global columns camera k's corner rows see: X, Y, its own rig transform, the systematic ones."""
    used = np.zeros(problem.i_rob, bool)
    used[:12] = True
    used[problem.i_sys : problem.i_rob] = True
    if problem.estimate_rig and k:
        used[problem.i_rig + 6 * (k - 1) : problem.i_rig + 6 * k] = True
    return used


@dataclass(eq=False)
class _Chain:
    """The chain's factors at one point of the parameters, shared by every camera."""

    X: np.ndarray
    Y: np.ndarray
    rig: list[np.ndarray]
    xi: np.ndarray
    P_true: np.ndarray
    J_X: np.ndarray
    J_Y: np.ndarray
    J_c: np.ndarray  # (n, 3, 3) left Jacobians of the robot corrections' rotations
    omega: np.ndarray | None  # (n, 3, n_sys) systematic rotation tangents, turned by the corrections
    dt_sys: np.ndarray | None  # (n, 3, n_sys)


def _chain(pr: Problem, p: np.ndarray) -> _Chain:
    X, Y, rig, s, xi, P_true = pr.unpack(p)
    corr = pr.corrections(xi)
    omega = dt_sys = None
    if pr.n_sys:
        om, dt = systematic_tangents(pr.model, pr.P, s)
        P_sys = pr.model.true_poses(pr.P, s)
        E_c = P_true[:, :3, :3] @ np.swapaxes(P_sys[:, :3, :3], 1, 2)  # exp(w_c)
        omega, dt_sys = (E_c @ om) @ pr.basis, dt @ pr.basis
    return _Chain(
        X, Y, rig, xi, P_true, left_jacobian(p[:3]), left_jacobian(p[6:9]), left_jacobian(corr[:, :3]),
        omega, dt_sys,
    )  # fmt: skip


def _point_derivatives(
    pr: Problem, ch: _Chain, k: int, pts: np.ndarray, fr: np.ndarray, p: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points ``C r`` in camera k before the view correction (M, 3) and their derivatives in the global
    columns (M, 3, g) and the frame's robot correction ``[w | d]`` (M, 3, 6).

    Every rotation column is ``R [u]_x J`` for a rotation ``R``, a point ``u`` and a left Jacobian
    ``J``, formed as ``[R u]_x (R J)``: the 3 x 3 products per frame, only cross products per point
    (numpy's stacked 3 x 3 products cost a microsecond each).
    """
    g = pr.i_rob
    R_X, t_X, R_Y, t_Y = ch.X[:3, :3], ch.X[:3, 3], ch.Y[:3, :3], ch.Y[:3, 3]
    R_rig, t_rig = ch.rig[k][:3, :3], ch.rig[k][:3, 3]
    A = R_rig.T @ R_X.T
    M = pts.shape[0]
    R_Pf, t_Pf = ch.P_true[:, :3, :3], ch.P_true[:, :3, 3]
    t_P = t_Pf[fr]
    Y_pts = pts @ R_Y.T  # R_Y r = yv - t_Y
    yv = Y_pts + t_Y
    Gg = np.empty((M, 3, g))
    Gr = np.empty((M, 3, 6))
    if pr.configuration is Configuration.eye_to_hand:  # C = inv(rig) inv(X) P Y
        B_f = A @ R_Pf  # per frame
        inner = _matvec(R_Pf[fr], yv) + t_P  # in base
        Gr[:, :, 3:6] = A
        a_rel = (inner - t_P) @ A.T  # A (inner - t_P) = A R_P Y-side point
        Gr[:, :, 0:3] = -_cross_cols(a_rel, (A @ ch.J_c)[fr])
        if ch.omega is not None and ch.dt_sys is not None:
            Gg[:, :, pr.i_sys : g] = (A @ ch.dt_sys)[fr] - _cross_cols(a_rel, (A @ ch.omega)[fr])
    else:  # C = inv(rig) inv(X) inv(P) Y
        B_f = A @ np.swapaxes(R_Pf, 1, 2)
        inner = _matvec(np.swapaxes(R_Pf, 1, 2)[fr], yv - t_P)  # in flange
        Gr[:, :, 3:6] = -B_f[fr]
        b_rel = inner @ A.T  # B (yv - t_P)
        Gr[:, :, 0:3] = _cross_cols(b_rel, (B_f @ ch.J_c)[fr])
        if ch.omega is not None and ch.dt_sys is not None:
            Gg[:, :, pr.i_sys : g] = _cross_cols(b_rel, (B_f @ ch.omega)[fr]) - (B_f @ ch.dt_sys)[fr]
    B = B_f[fr]
    Gg[:, :, 9:12] = B
    Gg[:, :, 6:9] = -_cross_cols(_matvec(B, Y_pts), (B_f @ ch.J_Y)[fr])
    c0 = (inner - t_X) @ R_X  # R_X^T (inner - t_X), in cam0
    Gg[:, :, 3:6] = -A
    Gg[:, :, 0:3] = _cross_cols((inner - t_X) @ A.T, np.broadcast_to(A @ ch.J_X, (M, 3, 3)))
    if pr.n_rig:
        Gg[:, :, 12 : pr.i_sys] = 0.0
        if k:
            i0 = pr.i_rig + 6 * (k - 1)
            RJ = R_rig.T @ left_jacobian(p[i0 : i0 + 3])
            Gg[:, :, i0 + 3 : i0 + 6] = -R_rig.T
            Gg[:, :, i0 : i0 + 3] = _cross_cols((c0 - t_rig) @ R_rig, np.broadcast_to(RJ, (M, 3, 3)))
    return (c0 - t_rig) @ R_rig, Gg, Gr


def _matvec(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R v`` per row: (M, 3, 3) times (M, 3)."""
    out: np.ndarray = R[:, :, 0] * v[:, 0:1] + R[:, :, 1] * v[:, 1:2] + R[:, :, 2] * v[:, 2:3]
    return out


def _cross_cols(v: np.ndarray, G: np.ndarray) -> np.ndarray:
    """``[v]_x G`` per row: (M, 3) and (M, 3, K), elementwise (the cross product of v with G's columns)."""
    v0, v1, v2 = v[:, 0:1], v[:, 1:2], v[:, 2:3]
    out: np.ndarray = np.empty(G.shape)
    out[:, 0] = v1 * G[:, 2] - v2 * G[:, 1]
    out[:, 1] = v2 * G[:, 0] - v0 * G[:, 2]
    out[:, 2] = v0 * G[:, 1] - v1 * G[:, 0]
    return out


def _rows_times(D: np.ndarray, G: np.ndarray) -> np.ndarray:
    """``D G`` per row: (M, a, 3) times (M, 3, K), as three elementwise terms."""
    out: np.ndarray = (
        D[:, :, 0:1] * G[:, None, 0] + D[:, :, 1:2] * G[:, None, 1] + D[:, :, 2:3] * G[:, None, 2]
    )
    return out


def _camera_rows(
    pr: Problem, ch: _Chain, k: int, p: np.ndarray, corner_sigma: float, e_view: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Camera k's corner rows: whitened residual (2 nc,), global (2 nc, g) and local (2 nc, b) Jacobian."""
    d = pr.data[k]
    kd, b = pr.k_dof, local_layout(pr).size
    nc = len(d.frame)
    if pr.n_views:
        # dq = E (dC p - dC 0) + dC 0 with C 0 = t_C, the views' origins, derived alongside the corners
        frames_seen = pr.view_frames[k]
        pts = np.concatenate([d.points, np.zeros((len(frames_seen), 3))])
        C_pts, Gg, Gr = _point_derivatives(pr, ch, k, pts, np.concatenate([d.frame, frames_seen]), p)
        view = pr.corner_view[k]
        e = e_view[pr.view_start[k] : pr.view_start[k + 1]]
        E = se3.matrix_from_rotvec(e[:, :3])[view]  # (nc, 3, 3)
        t_C = C_pts[nc:][view]
        turned = _matvec(E, C_pts[:nc] - t_C)
        q = turned + t_C + e[view, 3:]
        G0g, G0r = Gg[nc:][view], Gr[nc:][view]
        Ggc = _rows_times(E, Gg[:nc] - G0g) + G0g
        Grc = _rows_times(E, Gr[:nc] - G0r) + G0r
        Gv = np.empty((nc, 3, 6))
        Gv[:, :, 3:] = np.eye(3)
        Gv[:, :, :3] = -_cross_cols(turned, left_jacobian(e[:, :3])[view])
    else:
        q, Ggc, Grc = _point_derivatives(pr, ch, k, d.points, d.frame, p)
        Gv = None
    uv, Dp = projection_jacobian(pr.cameras[k], q)
    Dp = Dp / corner_sigma
    Jg = _rows_times(Dp, Ggc).reshape(2 * nc, pr.i_rob)
    Jr = _rows_times(Dp, Grc)  # (nc, 2, 6)
    Jloc = np.zeros((nc, 2, b))
    Jloc[:, :, :kd] = Jr[:, :, [3, 4, 5, 2]] if kd == 4 else Jr
    if Gv is not None:
        Jloc[:, :, kd + 6 * k : kd + 6 * k + 6] = _rows_times(Dp, Gv)
    return ((uv - d.uv) / corner_sigma).ravel(), Jg, Jloc.reshape(2 * nc, b)


def _height_row(pr: Problem, ch: _Chain) -> tuple[float, np.ndarray]:
    """The 4-DOF height row's whitened residual and its derivative in the global columns."""
    from handeye_cli.core.solve.bundle_views import height_residual

    c = pr.constraint
    assert c is not None and c.sigma_m is not None  # the bundle refuses a 4-DOF robot without them
    sigma_m = float(c.sigma_m)
    row = np.zeros(pr.i_rob)
    if c.target_height_m is not None:  # (R_P0 Y.t)_z
        row[9:12] = pr.P[0, 2, :3] / sigma_m
    elif c.target_z_in_base_m is not None:  # Y.t_z
        row[11] = 1.0 / sigma_m
    else:  # X.t_z
        row[5] = 1.0 / sigma_m
    return height_residual(ch.X, ch.Y, pr.P[0, :3, :3], c) / sigma_m, row


def linearise(
    problem: Problem,
    p: np.ndarray,
    sigmas: tuple[np.ndarray, np.ndarray, np.ndarray],
    loss: str,
    f_scale: float,
) -> Linearisation:
    """Robust whitened residual of ``problem`` at ``p`` and its Jacobian in blocks (module docstring)."""
    pr = problem
    corner_sigma, rob_sigma, view_sigma = sigmas
    n, kd, g, b = pr.n, pr.k_dof, pr.i_rob, local_layout(pr).size
    ch = _chain(pr, p)
    e_view = pr.view_corrections(p)
    rows = [_camera_rows(pr, ch, k, p, float(corner_sigma[k]), e_view) for k in range(pr.n_cam)]
    r_c = np.concatenate([c[0] for c in rows]) if rows else np.zeros(0)
    Jg_c = np.concatenate([c[1] for c in rows]) if rows else np.zeros((0, g))
    Jl_c = np.concatenate([c[2] for c in rows]) if rows else np.zeros((0, b))
    frame_c = _corner_frames(pr)
    # priors: the robot's (sqrt(w) xi / sigma) and the views' (e / sigma), one column each
    sqw = np.sqrt(pr.frame_weight)
    prior = np.zeros((n, b))
    prior[:, :kd] = sqw[:, None] / rob_sigma
    parts = [r_c, (sqw[:, None] * ch.xi / rob_sigma).ravel()]
    if pr.n_views:
        parts.append((e_view / view_sigma).ravel())
        for k, frames in enumerate(pr.view_frames):
            prior[frames, kd + 6 * k : kd + 6 * k + 6] = 1.0 / view_sigma
    height = None
    if pr.dof == 4:
        h, height = _height_row(pr, ch)
        parts.append(np.array([h]))
    r = np.concatenate(parts)
    rt = robust_residual(r, loss, f_scale)
    if loss != "linear":
        dr = robust_derivative(r, loss, f_scale)
        m_c = r_c.size
        Jg_c = Jg_c * dr[:m_c, None]
        Jl_c = Jl_c * dr[:m_c, None]
        prior[:, :kd] *= dr[pr.i_prior : pr.i_vprior].reshape(n, kd)
        if pr.n_views:
            dv = dr[pr.i_vprior : pr.i_vprior + 6 * pr.n_views].reshape(pr.n_views, 6)
            for k, frames in enumerate(pr.view_frames):
                prior[frames, kd + 6 * k : kd + 6 * k + 6] *= dv[pr.view_start[k] : pr.view_start[k + 1]]
        if height is not None:
            height = height * dr[-1]
    return Linearisation(pr, rt, Jg_c, Jl_c, frame_c, prior, height)


def _corner_frames(pr: Problem) -> np.ndarray:
    """The frame of every corner row (both of a corner's rows), cached on the problem."""
    cached: np.ndarray | None = getattr(pr, "_corner_frames", None)
    if cached is None:
        cached = np.concatenate([np.repeat(d.frame, 2) for d in pr.data]) if pr.data else np.zeros(0, int)
        pr._corner_frames = cached  # type: ignore[attr-defined]
    return cached
