"""The corner bundle's normal equations per frame and camera, re-weighted per group: the variance
components' redundancies and the linearised frame jackknife (docs/noise-estimation.md).

At the solution the bundle is linearised once (:class:`~handeye_cli.core.solve.bundle_jacobian.Linearisation`,
whitened by the sigmas ``sigma0`` it was solved with). Every corner row belongs to one frame ``f`` and
one camera ``k``; its contributions to ``J^T J`` and ``J^T r`` are summed once per ``(f, k)``:

    A_fk = Jg^T Jg (g, g),  B_fk = Jg^T Jl (g, b),  C_fk = Jl^T Jl (b, b),
    a_fk = Jg^T r,  c_fk = Jl^T r,  rr_fk = r^T r,

with ``Jg`` the rows' global columns and ``Jl`` their frame's local ones. The priors are one row per
local slot (diagonal). New sigmas ``sigma`` scale a group's whitened rows by ``sigma0 / sigma``, so its
blocks by ``q = (sigma0 / sigma)^2``; leaving frames out drops their blocks. The block-arrow system is
then solved by the Schur complement (``O(n b^3 + g^3)``), with the covariance's arrow entries, and per
group

    Omega_g = sum of the group's squared residuals ``r + J delta`` (whitened by ``sigma``),
    r_g     = n_g - trace(inv(N) N_g)  (N_g: the group's own J^T J, blocks of the same sums).

That is a Gauss-Newton step from the solution on the rows kept, at new sigmas, without forming ``J``.
Two uses:

* :func:`redundancies`: the variance components' ``r_g`` of the full problem (every frame, ``q = 1``), the
  entries :func:`handeye_cli.core.solve.variance.group_redundancy` forms from sparse products.
* :func:`linearised_refit`: the frame jackknife's fold without some frames, its variance components
  re-estimated on the linearised problem (the same update rule,
  :func:`~handeye_cli.core.solve.variance.update_components`, iterated until the sigmas settle): per
  fold noise re-estimation is what moves real sets' folds (ViSP), so it is kept; the exact refits
  (:func:`~handeye_cli.core.solve.bundle_jackknife.frame_jackknife` with a full ``bundle_adjust`` per
  fold) stay behind ``covariance="model_or_exact_jackknife"``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from handeye_cli.core.chain import perturb
from handeye_cli.core.solve.bundle_jacobian import Linearisation, local_layout
from handeye_cli.core.solve.bundle_normal import SINGULAR_MESSAGE, SINGULAR_RTOL
from handeye_cli.core.solve.variance import VCE_MAX_ITERATIONS, VCE_RTOL, update_components
from handeye_cli.errors import UnsolvableError

if TYPE_CHECKING:
    from handeye_cli.core.solve.bundle_problem import Problem

__all__ = [
    "BlockSums",
    "ComponentRounds",
    "block_sums",
    "linearised_refit",
    "redundancies",
    "settle_components",
    "sigmas_of",
]

#: The fold's noise estimate has settled when X, Y move by less than this fraction of their sigma between
#: rounds and their sigmas change by less than this fraction (the full solve's rule, bundle.SETTLED_FRACTION).
SETTLED_FRACTION = 0.01


@dataclass(eq=False)
class BlockSums:
    """The sums of one linearisation per frame and camera (module docstring), and the groups' layout."""

    problem: Problem
    names: list[str]  # the variance components, in problem.groups() order
    cam_group: np.ndarray  # (n_cam,) group of each camera's corners
    slot_group: np.ndarray  # (b,) group of each local slot's prior
    A: np.ndarray  # (n, n_cam, g, g)
    B: np.ndarray  # (n, n_cam, g, b)
    C: np.ndarray  # (n, n_cam, b, b)
    a: np.ndarray  # (n, n_cam, g)
    c: np.ndarray  # (n, n_cam, b)
    rr: np.ndarray  # (n, n_cam)
    rows: np.ndarray  # (n, n_cam) corner rows
    prior_diag: np.ndarray  # (n, b)
    prior_r: np.ndarray  # (n, b)
    prior_rows: np.ndarray  # (n, b) bool: a prior row that counts (slot used, weight > 0)
    used: np.ndarray  # (n, b) bool: the slot is a parameter
    height: np.ndarray | None  # (g,)
    height_r: float


def block_sums(lin: Linearisation, frame_weight: np.ndarray) -> BlockSums:
    """The per-frame, per-camera sums of ``lin`` (``frame_weight``: the weights it was solved with)."""
    from handeye_cli.core.solve.bundle_lm import _prior_residuals

    pr = lin.problem
    layout = local_layout(pr)
    n, n_cam, g, b, kd = pr.n, pr.n_cam, pr.i_rob, layout.size, pr.k_dof
    names = list(pr.groups())
    index = {name: j for j, name in enumerate(names)}
    cam_group = np.array([index[f"corner_px.{c.camera_id}"] for c in pr.cameras], dtype=int)
    slot_group = np.zeros(b, dtype=int)
    if pr.dof == 6:
        slot_group[:3], slot_group[3:kd] = index["robot_rad"], index["robot_m"]
    else:  # [d_x, d_y, d_z, yaw]
        slot_group[:3], slot_group[3] = index["robot_m"], index["robot_rad"]
    if pr.n_views:
        for k in range(n_cam):
            slot_group[kd + 6 * k : kd + 6 * k + 3] = index["cam_rad"]
            slot_group[kd + 6 * k + 3 : kd + 6 * k + 6] = index["cam_m"]
    m_c = lin.corner_frame.size
    cam_of_row = np.zeros(m_c, dtype=int)
    for k, rows in enumerate(pr.corner_rows):
        cam_of_row[rows] = k
    key = lin.corner_frame * n_cam + cam_of_row
    A = np.zeros((n * n_cam, g, g))
    B = np.zeros((n * n_cam, g, b))
    C = np.zeros((n * n_cam, b, b))
    a = np.zeros((n * n_cam, g))
    c = np.zeros((n * n_cam, b))
    rr = np.zeros(n * n_cam)
    count = np.bincount(key, minlength=n * n_cam).astype(float) if m_c else np.zeros(n * n_cam)
    if m_c:
        order = np.argsort(key, kind="stable")
        keys, starts = np.unique(key[order], return_index=True)
        Jg, Jl, r = lin.corner_global[order], lin.corner_local[order], lin.r[:m_c][order]
        ends = np.r_[starts[1:], m_c]
        for j, u, v in zip(keys.tolist(), starts.tolist(), ends.tolist(), strict=True):
            G, L, e = Jg[u:v], Jl[u:v], r[u:v]
            A[j], B[j], C[j] = G.T @ G, G.T @ L, L.T @ L
            a[j], c[j], rr[j] = e @ G, e @ L, e @ e
    used = layout.columns >= 0
    counts_prior = used.copy()
    counts_prior[:, :kd] &= (np.asarray(frame_weight) > 0)[:, None]
    return BlockSums(
        problem=pr,
        names=names,
        cam_group=cam_group,
        slot_group=slot_group,
        A=A.reshape(n, n_cam, g, g),
        B=B.reshape(n, n_cam, g, b),
        C=C.reshape(n, n_cam, b, b),
        a=a.reshape(n, n_cam, g),
        c=c.reshape(n, n_cam, b),
        rr=rr.reshape(n, n_cam),
        rows=count.reshape(n, n_cam),
        prior_diag=lin.prior_diag,
        prior_r=_prior_residuals(lin),
        prior_rows=counts_prior,
        used=used,
        height=lin.height,
        height_r=float(lin.r[-1]) if lin.height is not None else 0.0,
    )


@dataclass(eq=False)
class _Solved:
    delta_g: np.ndarray  # (g,)
    delta_l: np.ndarray  # (n, b)
    cov_gg: np.ndarray
    omega: np.ndarray  # (groups,)
    redundancy: np.ndarray  # (groups,)
    counts: np.ndarray  # (groups,)


def _solve(s: BlockSums, q: np.ndarray, kept: np.ndarray, step: bool = True, stats: bool = True) -> _Solved:
    """The Gauss-Newton step on the frames ``kept`` (bool (n,)) at group scales ``q``; Omega_g, r_g, n_g
    (``stats``; else zeros). Products over the flattened blocks: at these sizes (tens of frames, blocks of
    6 to 18) the calls cost more than the arithmetic."""
    n, b = s.prior_diag.shape
    n_cam, g = s.A.shape[1], s.A.shape[2]
    kf = kept.astype(float)
    qc = q[s.cam_group]  # (n_cam,)
    qs = q[s.slot_group]  # (b,)
    wc = kf[:, None] * qc[None, :]  # (n, n_cam)
    pd2 = qs * s.prior_diag**2 * kf[:, None]
    A2, B2, C2 = s.A.reshape(n * n_cam, g * g), s.B.reshape(n, n_cam, g * b), s.C.reshape(n, n_cam, b * b)
    Ngg = (wc.ravel() @ A2).reshape(g, g)
    Ngl = np.matmul(wc[:, None, :], B2)[:, 0].reshape(n, g, b)
    Nll = np.matmul(wc[:, None, :], C2)[:, 0].reshape(n, b, b)
    idx = np.arange(b)
    Nll[:, idx, idx] += pd2
    gg = wc.ravel() @ s.a.reshape(n * n_cam, g)
    gl = np.matmul(wc[:, None, :], s.c)[:, 0] + qs * s.prior_diag * s.prior_r * kf[:, None]
    if s.height is not None:
        Ngg += np.outer(s.height, s.height)
        gg += s.height * s.height_r
    # a slot that is no parameter, and every slot of a frame left out: decoupled, on the diagonal
    free = ~s.used | ~kept[:, None]
    diag = Nll[:, idx, idx]
    largest = max(
        float(np.max(np.abs(np.diag(Ngg)))) if g else 0.0, float(np.max(diag)) if diag.size else 0.0
    )
    Nll[free[:, :, None] & np.eye(b, dtype=bool)[None]] = max(largest, 1.0)
    eig = np.linalg.eigvalsh(Nll)
    if not np.all(eig[:, 0] > SINGULAR_RTOL * np.maximum(largest, eig[:, -1])):
        raise UnsolvableError(SINGULAR_MESSAGE)
    inv_l = np.linalg.inv(Nll)
    W = Ngl @ inv_l  # (n, g, b)
    S = Ngg - W.reshape(n, g, b).transpose(1, 0, 2).reshape(g, n * b) @ Ngl.transpose(0, 2, 1).reshape(
        n * b, g
    )
    eig_s = np.linalg.eigvalsh(S)
    if not eig_s[0] > SINGULAR_RTOL * max(largest, eig_s[-1]):
        raise UnsolvableError(SINGULAR_MESSAGE)
    cov_gg = np.linalg.inv(S)
    cov_gg = 0.5 * (cov_gg + cov_gg.T)
    n_groups = len(s.names)
    if step:
        delta_g = cov_gg @ (-gg + np.matmul(W, gl[:, :, None])[:, :, 0].sum(axis=0))
        rhs = gl + np.matmul(delta_g, Ngl)  # (n, b)
        delta_l = -np.matmul(inv_l, rhs[:, :, None])[:, :, 0]
        delta_l[free] = 0.0
    else:
        delta_g, delta_l = np.zeros(g), np.zeros((n, b))
    if not stats:
        zeros = np.zeros(n_groups)
        return _Solved(delta_g, delta_l, cov_gg, zeros, zeros, zeros)
    cov_gb = -cov_gg @ W  # (n, g, b)
    cov_bb = inv_l + np.swapaxes(W, 1, 2) @ cov_gg @ W
    # trace(inv(N) N_g) per group: the corners' blocks of each camera, the priors' diagonal per slot
    trace_cam = (
        (A2 @ cov_gg.ravel()).reshape(n, n_cam)
        + 2.0 * np.matmul(B2, cov_gb.reshape(n, g * b, 1))[:, :, 0]
        + np.matmul(C2, cov_bb.reshape(n, b * b, 1))[:, :, 0]
    )
    trace_slot = cov_bb[:, idx, idx] * pd2
    # Omega per group: |r + J delta|^2 of its rows, expanded in the sums
    dl = delta_l
    gl_outer = (delta_g[None, :, None] * dl[:, None, :]).reshape(n, g * b, 1)
    ll_outer = (dl[:, :, None] * dl[:, None, :]).reshape(n, b * b, 1)
    sq_cam = (
        s.rr
        + 2.0 * (s.a.reshape(n * n_cam, g) @ delta_g).reshape(n, n_cam)
        + 2.0 * np.matmul(s.c, dl[:, :, None])[:, :, 0]
        + (A2 @ np.outer(delta_g, delta_g).ravel()).reshape(n, n_cam)
        + 2.0 * np.matmul(B2, gl_outer)[:, :, 0]
        + np.matmul(C2, ll_outer)[:, :, 0]
    )
    sq_slot = qs * (s.prior_r + s.prior_diag * dl) ** 2 * kf[:, None]
    omega = np.zeros(n_groups)
    redundancy = np.zeros(n_groups)
    counts = np.zeros(n_groups)
    np.add.at(omega, s.cam_group, qc * (kf @ sq_cam))
    np.add.at(redundancy, s.cam_group, -qc * (kf @ trace_cam))
    np.add.at(counts, s.cam_group, kf @ s.rows)
    prior_rows = s.prior_rows & kept[:, None]
    np.add.at(omega, s.slot_group, sq_slot.sum(axis=0))
    np.add.at(redundancy, s.slot_group, -(trace_slot * s.used).sum(axis=0))
    np.add.at(counts, s.slot_group, prior_rows.sum(axis=0))
    return _Solved(delta_g, delta_l, cov_gg, omega, counts + redundancy, counts)


def redundancies(s: BlockSums) -> dict[str, float]:
    """``r_g = n_g - trace(inv(J^T J) J_g^T J_g)`` of every group of the full problem (all frames, ``q = 1``)."""
    solved = _solve(s, np.ones(len(s.names)), np.ones(s.prior_diag.shape[0], bool), step=False)
    return {name: float(v) for name, v in zip(s.names, solved.redundancy, strict=True)}


def sigmas_of(problem: Problem, sigmas: tuple[np.ndarray, np.ndarray, np.ndarray]) -> dict[str, float]:
    """The group sigmas ``{name: sigma}`` of the bundle's split ``(corner per camera, robot, view)`` sigmas."""
    corner, rob, view = sigmas
    out = {f"corner_px.{c.camera_id}": float(v) for c, v in zip(problem.cameras, corner, strict=True)}
    if problem.dof == 6:
        out["robot_rad"], out["robot_m"] = float(rob[0]), float(rob[3])
    else:
        out["robot_m"], out["robot_rad"] = float(rob[0]), float(rob[3])
    if problem.n_views:
        out["cam_rad"], out["cam_m"] = float(view[0]), float(view[3])
    return out


def linearised_refit(
    s: BlockSums,
    x: np.ndarray,
    sigma0: Mapping[str, float],
    keep: np.ndarray,
    *,
    estimate_noise: bool,
    floors: Mapping[str, float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """X and Y without the frames not in ``keep``: one Gauss-Newton step from the solution ``x``, the noise
    re-estimated on the linearised rows when ``estimate_noise`` (module docstring).

    ``sigma0``: the group sigmas ``s`` was whitened with (the fold's start, as the exact refit's).

    Raises
    ------
    UnsolvableError
        The fold's normal matrix is singular.
    """
    pr = s.problem
    kept = np.zeros(pr.n, bool)
    kept[np.asarray(keep, dtype=int)] = True
    sigmas = {name: float(sigma0[name]) for name in s.names}
    if estimate_noise:
        sigmas, solved = settle_components(s, sigmas, kept, {name: False for name in s.names}, set(), floors)
    else:
        solved = _solve(s, np.ones(len(s.names)), kept, stats=False)
    d = np.zeros(pr.n_par)
    d[: pr.i_rob] = solved.delta_g
    p = np.asarray(x, dtype=float) + d
    return perturb(pr.X0, p[:6]), perturb(pr.Y0, p[6:12])


def settle_components(
    s: BlockSums,
    sigma0: Mapping[str, float],
    kept: np.ndarray,
    estimated: dict[str, bool],
    frozen: set[str],
    floors: Mapping[str, float] | None = None,
    fixed: Sequence[str] = (),
) -> tuple[dict[str, float], _Solved]:
    """The variance components iterated on the linearised rows of the frames ``kept`` until they settle.

    Starts at ``sigma0`` (the sigmas ``s`` was whitened with); each round is the Gauss-Newton step at the
    current sigmas and :func:`~handeye_cli.core.solve.variance.update_components` (``estimated`` and
    ``frozen`` updated in place). Stops when no sigma changes by ``VCE_RTOL`` or X and Y settle (to
    ``SETTLED_FRACTION`` of their sigma, and their sigmas too). Returns the sigmas and the last step.
    """
    names = s.names
    base = np.array([float(sigma0[name]) for name in names])
    sigmas = {name: float(sigma0[name]) for name in names}
    solved = _solve(s, np.ones(len(names)), kept)
    for _ in range(VCE_MAX_ITERATIONS):
        new = update_components(
            sigmas,
            dict(zip(names, solved.omega.tolist(), strict=True)),
            dict(zip(names, solved.redundancy.tolist(), strict=True)),
            dict(zip(names, solved.counts.tolist(), strict=True)),
            estimated,
            frozen,
            fixed,
            floors,
        )
        change = max(abs(new[name] / sigmas[name] - 1.0) for name in names)
        sigmas = new
        previous = solved
        solved = _solve(s, (base / np.array([sigmas[name] for name in names])) ** 2, kept)
        if change < VCE_RTOL or _settled(previous, solved):
            break
    return sigmas, solved


class ComponentRounds:
    """The corner bundle's variance-component rounds on its block sums
    (:func:`handeye_cli.core.solve.variance.estimate_components`'s ``redundancy`` and ``update``).

    A round's state is ``(LM result, covariance, sigmas, frame weights, frames)``; its sums are formed once.
    :meth:`settle` iterates the update on the round's linearised rows (:func:`settle_components`), so that
    the next solve starts near the fixed point; a group whose jump reverses its last one goes half way (a
    robot far better than stated made the plain rounds alternate between two states), so a two-cycle closes.
    """

    def __init__(self, n_frames: int, floors: Mapping[str, float]) -> None:
        self.all_frames = np.ones(n_frames, bool)
        self.floors = dict(floors)
        self._cached: tuple[object, BlockSums] | None = None
        self._last_step: dict[str, float] = {}

    def sums_of(self, state: tuple[Any, ...]) -> BlockSums:
        res, _, _, used, _ = state
        if self._cached is None or self._cached[0] is not res:
            self._cached = (res, block_sums(res.lin, used))
        return self._cached[1]

    def redundancy(self, state: tuple[Any, ...]) -> dict[str, float]:
        return redundancies(self.sums_of(state))

    def settle(
        self, state: tuple[Any, ...], sigmas: dict[str, float], estimated: dict[str, bool], frozen: set[str]
    ) -> dict[str, float]:
        new, _ = settle_components(
            self.sums_of(state), sigmas, self.all_frames, estimated, frozen, self.floors
        )
        for g in new:
            step = float(np.log(new[g] / sigmas[g]))
            if step * self._last_step.get(g, 0.0) < 0:
                step *= 0.5
                new[g] = max(sigmas[g] * float(np.exp(step)), self.floors.get(g, 0.0))
            self._last_step[g] = step
        return new


def _settled(previous: _Solved, solved: _Solved) -> bool:
    """X, Y and their sigmas no longer move between two rounds (bundle._settled's rule)."""
    sd0 = np.sqrt(np.diag(previous.cov_gg)[:12])
    sd1 = np.sqrt(np.diag(solved.cov_gg)[:12])
    moved = np.max(np.abs(solved.delta_g[:12] - previous.delta_g[:12]) / sd1)
    return bool(moved < SETTLED_FRACTION and np.max(np.abs(sd1 / sd0 - 1.0)) < SETTLED_FRACTION)
