"""Levenberg-Marquardt on the corner bundle's block-arrow normal equations (docs/bundle-speed.md).

The bundle's normal matrix ``N = J^T J`` is block-arrow shaped (:mod:`handeye_cli.core.solve.bundle_normal`):
a few global parameters (X, Y, rig, systematic) and, per frame, local ones (its robot correction
and its views' corrections) that no other frame's rows see. A damped Gauss-Newton step
``(N + lambda D) delta = -J^T r`` (``D = diag(N)``, Marquardt's scaling, so the step does not
depend on the parameters' units) is solved by eliminating the frames' blocks:

    S = N_gg - sum_i N_gi inv(N_ii) N_ig,     S delta_g = -(g_g - sum_i N_gi inv(N_ii) g_i),
    delta_i = -inv(N_ii) (g_i + N_ig delta_g),

at ``O(n b^3 + g^3)``, with the Jacobian analytic (:mod:`handeye_cli.core.solve.bundle_jacobian`).
The damping follows Nielsen's rule (``lambda`` times ``max(1/3, 1 - (2 rho - 1)^3)`` after a step
whose gain ratio is ``rho``, doubling factors after a rejected one); the stopping tests are scipy's
``least_squares`` ones (``ftol`` on the cost, ``xtol`` on the step in ``x_scale`` units, ``gtol`` on
the scaled gradient), so the answer is the same minimum to their tolerances. A warm start (the
previous variance-component round's solution) costs a few iterations.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from handeye_cli.core.solve.bundle_jacobian import Linearisation, linearise, local_layout

if TYPE_CHECKING:
    from handeye_cli.core.solve.bundle_problem import Problem

__all__ = ["LMResult", "levenberg_marquardt"]

#: First damping, as a fraction of the normal matrix's diagonal (Marquardt's scaling).
LAMBDA_START = 1e-5
#: At most this many linearisations per solve.
MAX_EVALUATIONS = 500
#: Diagonal given to a local slot no row sees (a view slot of a camera that did not see the frame).
_UNUSED_DIAGONAL = 1.0

_MESSAGES = {
    0: "The maximum number of function evaluations is exceeded.",
    1: "`gtol` termination condition is satisfied.",
    2: "`ftol` termination condition is satisfied.",
    3: "`xtol` termination condition is satisfied.",
    4: "Both `ftol` and `xtol` termination conditions are satisfied.",
}


@dataclass(eq=False)
class LMResult:
    """What :func:`levenberg_marquardt` returns: the fields of scipy's ``OptimizeResult`` the bundle reads."""

    x: np.ndarray
    fun: np.ndarray
    jac: Any  # scipy CSR (n_res, n_par), at x
    cost: float
    nfev: int
    njev: int
    status: int
    optimality: float
    lin: Linearisation = field(repr=False)

    @property
    def success(self) -> bool:
        return self.status > 0

    @property
    def message(self) -> str:
        return _MESSAGES[self.status]


@dataclass(eq=False)
class _Rows:
    """Corner rows sorted by frame, cached per problem: the order, each frame's segment."""

    order: np.ndarray
    starts: np.ndarray  # segment starts of the frames that have rows
    frames: np.ndarray  # those frames


def _rows_by_frame(problem: Problem, corner_frame: np.ndarray) -> _Rows:
    cached = getattr(problem, "_rows_by_frame", None)
    if cached is not None and cached.order.size == corner_frame.size:
        return cached  # type: ignore[no-any-return]
    order = np.argsort(corner_frame, kind="stable")
    sorted_frames = corner_frame[order]
    frames, starts = np.unique(sorted_frames, return_index=True)
    rows = _Rows(order, starts, frames)
    problem._rows_by_frame = rows  # type: ignore[attr-defined]
    return rows


@dataclass(eq=False)
class Normal:
    """``J^T J`` and ``J^T r`` in blocks: global (g, g), per frame (n, b, b) and (n, g, b)."""

    Ngg: np.ndarray
    Nll: np.ndarray
    Ngl: np.ndarray
    gg: np.ndarray
    gl: np.ndarray
    unused: np.ndarray  # (n, b) bool, local slots without a parameter


def normal_equations(lin: Linearisation) -> Normal:
    """The blocks of ``J^T J`` and ``J^T r`` of one linearisation."""
    pr = lin.problem
    layout = local_layout(pr)
    n, b, g = pr.n, layout.size, pr.i_rob
    m_c = lin.corner_frame.size
    rc = lin.r[:m_c]
    Jg, Jl = lin.corner_global, lin.corner_local
    Ngg = Jg.T @ Jg
    gg = Jg.T @ rc
    Nll = np.zeros((n, b, b))
    Ngl = np.zeros((n, g, b))
    gl = np.zeros((n, b))
    if m_c:
        rows = _rows_by_frame(pr, lin.corner_frame)
        Jl_s, Jg_s, r_s = Jl[rows.order], Jg[rows.order], rc[rows.order]
        ends = np.r_[rows.starts[1:], m_c]
        for f, a, z in zip(rows.frames.tolist(), rows.starts.tolist(), ends.tolist(), strict=True):
            Jl_f = Jl_s[a:z]
            Nll[f] = Jl_f.T @ Jl_f
            Ngl[f] = Jg_s[a:z].T @ Jl_f
        gl[rows.frames] = np.add.reduceat(Jl_s * r_s[:, None], rows.starts, axis=0)
    # priors: one row per local slot
    prior_r = _prior_residuals(lin)
    idx = np.arange(b)
    Nll[:, idx, idx] += lin.prior_diag**2
    gl += lin.prior_diag * prior_r
    if lin.height is not None:
        Ngg += np.outer(lin.height, lin.height)
        gg += lin.height * lin.r[-1]
    unused = layout.columns < 0
    return Normal(Ngg, Nll, Ngl, gg, gl, unused)


def _prior_residuals(lin: Linearisation) -> np.ndarray:
    """The prior rows' residuals in the frames' local layout (n, b)."""
    pr = lin.problem
    kd = pr.k_dof
    layout = local_layout(pr)
    out = np.zeros((pr.n, layout.size))
    out[:, :kd] = lin.r[pr.i_prior : pr.i_vprior].reshape(pr.n, kd)
    if pr.n_views:
        rv = lin.r[pr.i_vprior : pr.i_vprior + 6 * pr.n_views].reshape(pr.n_views, 6)
        for k, frames in enumerate(pr.view_frames):
            out[frames, kd + 6 * k : kd + 6 * k + 6] = rv[pr.view_start[k] : pr.view_start[k + 1]]
    return out


def damped_step(normal: Normal, lam: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(N + lam diag(N)) delta = -g`` by the Schur complement: ``(delta_g, delta_l (n, b), Dg, Dl)``."""
    Dg = np.maximum(np.diag(normal.Ngg).copy(), 1e-300)
    Dl = np.einsum("nii->ni", normal.Nll).copy()
    Dl[normal.unused] = _UNUSED_DIAGONAL
    Dl = np.maximum(Dl, 1e-300)
    Nll = normal.Nll.copy()
    b = Nll.shape[1]
    idx = np.arange(b)
    Nll[:, idx, idx] += lam * Dl
    Nll[normal.unused[:, :, None] & np.eye(b, dtype=bool)[None]] = _UNUSED_DIAGONAL * (1.0 + lam)
    g = normal.Ngg.shape[0]
    rhs = np.concatenate([np.swapaxes(normal.Ngl, 1, 2), normal.gl[:, :, None]], axis=2)  # (n, b, g + 1)
    sol = np.linalg.solve(Nll, rhs)
    S = normal.Ngg + lam * np.diag(Dg) - np.einsum("ngb,nbh->gh", normal.Ngl, sol[:, :, :g])
    r_g = -normal.gg + np.einsum("ngb,nb->g", normal.Ngl, sol[:, :, g])
    delta_g = np.linalg.solve(S, r_g)
    delta_l = -(sol[:, :, g] + sol[:, :, :g] @ delta_g)
    return delta_g, delta_l, Dg, Dl


def _scatter(problem: Problem, delta_g: np.ndarray, delta_l: np.ndarray) -> np.ndarray:
    layout = local_layout(problem)
    out = np.zeros(problem.n_par)
    out[: problem.i_rob] = delta_g
    used = layout.columns >= 0
    out[layout.columns[used]] = delta_l[used]
    return out


def _gradient(problem: Problem, normal: Normal) -> np.ndarray:
    return _scatter(problem, normal.gg, normal.gl)


def levenberg_marquardt(
    problem: Problem,
    x0: np.ndarray,
    sigmas: tuple[np.ndarray, np.ndarray, np.ndarray],
    loss: str,
    f_scale: float,
    x_scale: np.ndarray,
    *,
    ftol: float = 1e-10,
    xtol: float = 1e-10,
    gtol: float = 1e-10,
    max_evaluations: int = MAX_EVALUATIONS,
) -> LMResult:
    """Minimise ``0.5 |robust_residual(problem.residuals(x, *sigmas))|^2`` from ``x0`` (module docstring)."""
    x = np.array(x0, dtype=float)
    lin = linearise(problem, x, sigmas, loss, f_scale)
    nfev, njev = 1, 1
    lam, nu = LAMBDA_START, 2.0
    status = 0
    normal = normal_equations(lin)
    grad = _gradient(problem, normal)
    optimality = float(np.max(np.abs(grad * x_scale))) if grad.size else 0.0
    if optimality < gtol:
        status = 1
    while status == 0 and nfev < max_evaluations:
        delta_g, delta_l, Dg, Dl = damped_step(normal, lam)
        step = _scatter(problem, delta_g, delta_l)
        Dfull = _scatter(problem, Dg, Dl)
        predicted = 0.5 * float(step @ (lam * Dfull * step - grad))
        if 0 <= predicted < 0.5 * ftol * lin.cost and lam < 1.0:
            # the (nearly Gauss-Newton) model says no step can lower the cost by ftol: the Newton
            # decrement test, which saves the linearisation that would measure a step of ~0
            status = 2
            break
        trial = linearise(problem, x + step, sigmas, loss, f_scale)
        nfev += 1
        actual = lin.cost - trial.cost
        ratio = actual / predicted if predicted > 0 else -1.0
        step_norm = float(np.linalg.norm(step / x_scale))
        x_norm = float(np.linalg.norm(x / x_scale))
        if actual > 0 and np.isfinite(trial.cost):
            x = x + step
            lin = trial
            njev += 1
            lam *= max(1.0 / 3.0, 1.0 - (2.0 * min(ratio, 1.0) - 1.0) ** 3)
            nu = 2.0
            normal = normal_equations(lin)
            grad = _gradient(problem, normal)
            optimality = float(np.max(np.abs(grad * x_scale))) if grad.size else 0.0
            f_conv = actual < ftol * lin.cost and ratio > 0.25
            x_conv = step_norm < xtol * (xtol + x_norm)
            if f_conv and x_conv:
                status = 4
            elif f_conv:
                status = 2
            elif x_conv:
                status = 3
            elif optimality < gtol:
                status = 1
        else:
            if step_norm < xtol * (xtol + x_norm):
                status = 3  # no smaller step can change x
            lam *= nu
            nu *= 2.0
    jac = lin.sparse()
    jac.handeye_normal = normal  # J^T J in blocks, for arrow_covariance (the same numbers)
    return LMResult(
        x=x,
        fun=lin.r,
        jac=jac,
        cost=lin.cost,
        nfev=nfev,
        njev=njev,
        status=status,
        optimality=optimality,
        lin=lin,
    )


def arrow_covariance(problem: Problem, J: Any) -> Any:
    """``inv(J^T J)`` on the block-arrow pattern, as :func:`~handeye_cli.core.solve.bundle_normal.arrow_inverse`
    forms it (same entries, same singularity test), with the frames' blocks batched.

    Raises
    ------
    UnsolvableError
        ``J^T J`` singular (smallest eigenvalue of the Schur complement or of a frame's block below
        ``SINGULAR_RTOL`` times the largest).
    """
    from scipy.sparse import coo_matrix, csr_matrix

    from handeye_cli.core.solve.bundle_normal import SINGULAR_MESSAGE, SINGULAR_RTOL
    from handeye_cli.errors import UnsolvableError

    layout = local_layout(problem)
    g, n, b, n_par = problem.i_rob, problem.n, layout.size, problem.n_par
    used = layout.columns >= 0
    f_used, s_used = np.nonzero(used)
    frame_of = np.full(n_par, -1)
    slot_of = np.full(n_par, -1)
    frame_of[layout.columns[used]], slot_of[layout.columns[used]] = f_used, s_used
    blocks = getattr(J, "handeye_normal", None)
    if isinstance(blocks, Normal) and blocks.Nll.shape == (n, b, b):  # the solver's own J^T J
        Ngg, Ngl, Nll = blocks.Ngg.copy(), blocks.Ngl.copy(), blocks.Nll.copy()
        Nll[~used] = 0.0
        Nll[np.broadcast_to(~used[:, None, :], Nll.shape)] = 0.0
        diag = np.r_[np.diag(Ngg), np.einsum("nii->ni", Nll)[used]]
    else:
        N = (csr_matrix(J).T @ csr_matrix(J)).tocoo()
        i, j, v = N.row, N.col, N.data
        Ngg, Ngl, Nll = np.zeros((g, g)), np.zeros((n, g, b)), np.zeros((n, b, b))
        gi, gj = i < g, j < g
        m = gi & gj
        Ngg[i[m], j[m]] = v[m]
        m = gi & ~gj
        Ngl[frame_of[j[m]], i[m], slot_of[j[m]]] = v[m]
        m = ~gi & ~gj
        m[m] = frame_of[i[m]] == frame_of[j[m]]  # entries between two frames are structurally zero
        Nll[frame_of[i[m]], slot_of[i[m]], slot_of[j[m]]] = v[m]
        diag = N.diagonal()
    largest = float(np.max(np.abs(diag))) if n_par else 0.0
    # a slot no view fills: decoupled, at the largest diagonal (no eigenvalue below the others')
    unused = ~used
    Nll[unused[:, :, None] & np.eye(b, dtype=bool)[None]] = max(largest, 1.0)
    eig = np.linalg.eigvalsh(Nll)
    if not np.all(eig[:, 0] > SINGULAR_RTOL * np.maximum(largest, eig[:, -1])):
        raise UnsolvableError(SINGULAR_MESSAGE)
    inv_b = np.linalg.inv(Nll)
    W = Ngl @ inv_b  # (n, g, b)
    S = Ngg - np.einsum("ngb,nhb->gh", W, Ngl)
    eig_s = np.linalg.eigvalsh(S)
    if not eig_s[0] > SINGULAR_RTOL * max(largest, eig_s[-1]):
        raise UnsolvableError(SINGULAR_MESSAGE)
    cov_gg = np.linalg.inv(S)
    cov_gg = 0.5 * (cov_gg + cov_gg.T)
    cov_gb = -cov_gg @ W  # (n, g, b)
    cov_bb = inv_b + np.swapaxes(W, 1, 2) @ cov_gg @ W
    gidx = np.arange(g)
    col = layout.columns
    rows = [np.repeat(gidx, g)]
    cols = [np.tile(gidx, g)]
    vals = [cov_gg.ravel()]
    # global x local and local x global, on the used slots
    gb_used = np.broadcast_to(used[:, None, :], (n, g, b))
    gb_rows = np.broadcast_to(gidx[None, :, None], (n, g, b))[gb_used]
    gb_cols = np.broadcast_to(col[:, None, :], (n, g, b))[gb_used]
    gb_vals = cov_gb[gb_used]
    rows += [gb_rows, gb_cols]
    cols += [gb_cols, gb_rows]
    vals += [gb_vals, gb_vals]
    bb_used = used[:, :, None] & used[:, None, :]
    rows.append(np.broadcast_to(col[:, :, None], (n, b, b))[bb_used])
    cols.append(np.broadcast_to(col[:, None, :], (n, b, b))[bb_used])
    vals.append(cov_bb[bb_used])
    return coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_par, n_par)
    ).tocsr()
