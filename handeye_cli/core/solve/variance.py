"""Variance-component estimation and robust weights for the refinements (docs/solvers.md#variance-component-estimation).

A weighted least-squares problem whose residual rows fall into groups of one
unknown scale each (the corners of one camera, the robot's rotations, the
robot's translations) is only a maximum-likelihood estimate, and its
``inv(J^T J)`` only the right covariance, when every group is whitened by its
true 1-sigma. The stated accuracies are guesses, usually optimistic for a
robot; these functions estimate them from the residuals instead
(Foerstner's / Helmert's variance-component estimation):

    sigma_g^2  <-  sigma_g^2 * Omega_g / r_g,

with ``Omega_g`` the sum of squares of group g's whitened residuals at the
solution and ``r_g = n_g - trace(H_gg)`` its redundancy, the part of the hat
matrix ``H = J inv(J^T J) J^T`` on the group's rows, computed without H as
``n_g - sum(inv(J^T J) * J_g^T J_g)``. The redundancies of all groups add up to
the problem's degrees of freedom (rows minus parameters). Solve, update,
solve again until the sigmas settle (:func:`estimate_components`).

A group whose redundancy is tiny (the data do not check it: a robot far more
accurate than the camera) keeps its stated sigma; the result says so.

The robust side: :func:`robust_residual` turns whitened residuals ``r`` into
``f sign(r) sqrt(rho((r / f)^2))``, whose half sum of squares is the robust
cost, and :func:`mad_sigma` gives the data's own scale of whitened residuals.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: A group whose redundancy is below this (rows' worth) is not checked by the data: its sigma stays given.
MIN_REDUNDANCY = 0.5
#: Relative change of every sigma below which the iteration stops (a tenth of the statistical
#: spread of a sigma estimated from 5000 redundant rows).
VCE_RTOL = 1e-2
#: At most this many solve-update rounds.
VCE_MAX_ITERATIONS = 30
#: Largest power of the variance ratio in one update (see :func:`estimate_components`).
MAX_NEWTON_POWER = 4.0
#: The Newton step is taken when the variance ratio is within this factor of 1.
NEWTON_RANGE = 1.5
#: 1.4826 MAD is the 1-sigma of a Gaussian.
MAD_TO_SIGMA = 1.482602218505602


@dataclass(frozen=True)
class ComponentEstimate:
    """Outcome of :func:`estimate_components`.

    Attributes
    ----------
    sigmas : dict of str to float
        Final 1-sigma per group, in the group's own unit.
    given : dict of str to float
        The stated (start) 1-sigma per group.
    redundancy : dict of str to float
        ``r_g`` at the final solution (rows' worth of checking per group).
    estimated : dict of str to bool
        Whether the group's sigma came from the data (False: redundancy below
        ``MIN_REDUNDANCY``, or the group was held fixed).
    iterations : int
        Solve-update rounds.
    converged : bool
        Whether every sigma settled to ``VCE_RTOL``.
    """

    sigmas: dict[str, float]
    given: dict[str, float]
    redundancy: dict[str, float]
    estimated: dict[str, bool]
    iterations: int
    converged: bool


def group_redundancy(
    J: Any, cov: Any, groups: Mapping[str, np.ndarray], row_weights: np.ndarray | None = None
) -> dict[str, float]:
    """``r_g = n_g - trace(J_g inv(J^T J) J_g^T)`` per group of rows.

    Parameters
    ----------
    J : ndarray or scipy sparse matrix, shape (m, n)
        Jacobian of the whitened residuals at the solution.
    cov : ndarray or scipy sparse matrix, shape (n, n)
        ``inv(J^T J)``; a sparse one needs only the entries where some ``J_g^T J_g`` has any
        (:func:`handeye_cli.core.solve.bundle_normal.arrow_inverse`).
    groups : mapping of str to ndarray of int
        Row indices of each group.
    row_weights : ndarray, shape (m,), optional
        Robust weight of each row (its whitening already multiplied by ``sqrt(w)`` in ``J``, the row's
        variance taken as ``sigma^2 / w``): a row of weight 0 has no residual and no Jacobian and
        counts for nothing in ``n_g``; any other counts 1.

    Returns
    -------
    dict of str to float
        Redundancy per group.
    """
    out = {}
    for name, rows in groups.items():
        Jg = J[rows]
        N = Jg.T @ Jg
        if hasattr(cov, "multiply"):  # sparse: sum over the pattern of both
            trace = float(cov.multiply(N).sum())
        else:
            trace = float(np.sum(cov * (N.toarray() if hasattr(N, "toarray") else np.asarray(N))))
        out[name] = float(_row_count(rows, row_weights) - trace)
    return out


def _row_count(rows: np.ndarray, row_weights: np.ndarray | None) -> float:
    return float(len(rows)) if row_weights is None else float(np.count_nonzero(row_weights[rows] > 0))


def estimate_components(
    solve_once: Callable[[dict[str, float]], tuple[np.ndarray, Any, Any, Any]],
    groups: Mapping[str, np.ndarray],
    given: Mapping[str, float],
    *,
    fixed: Sequence[str] = (),
    floors: Mapping[str, float] | None = None,
    settled: Callable[[Any, Any], bool] | None = None,
    row_weights: Callable[[Any], np.ndarray] | None = None,
    max_iterations: int = VCE_MAX_ITERATIONS,
    rtol: float = VCE_RTOL,
    redundancy: Callable[[Any], dict[str, float]] | None = None,
    update: Callable[[Any, dict[str, float], dict[str, bool], set[str]], dict[str, float]] | None = None,
) -> tuple[ComponentEstimate, Any]:
    """Iterate solve and ``sigma_g^2 <- sigma_g^2 Omega_g / r_g`` until the sigmas settle.

    Parameters
    ----------
    solve_once : callable
        ``solve_once(sigmas) -> (whitened residual (m,), J (m, n), cov (n, n), state)``
        solves the problem with the group sigmas given (warm-starting itself
        from its previous solution is its own business) and returns the
        residual whitened by those sigmas, its Jacobian, ``inv(J^T J)`` and any
        state the caller wants back (returned from the last round).
    groups : mapping of str to ndarray of int
        Row indices of each group in the residual.
    given : mapping of str to float
        Stated 1-sigma per group: the start, and the value kept where the
        data cannot check it.
    fixed : sequence of str
        Groups never estimated.
    floors : mapping of str to float, optional
        Smallest sigma per group (noise-free data would otherwise whiten by zero).
    settled : callable, optional
        ``settled(previous_state, state)``: True when the quantities of interest
        no longer move between rounds (a group whose sigma still drifts, e.g.
        a robot far better than the camera running towards 0, then no longer
        matters); also stops the iteration.
    row_weights : callable, optional
        ``row_weights(state) -> (m,)``: the robust weight of every row in that round's solve (an
        iteratively reweighted loss); each group's sigma then comes from its weighted rows
        (:func:`group_redundancy`).
    redundancy : callable, optional
        ``redundancy(state) -> {group: r_g}``: the redundancies from the caller's own structure (the corner
        bundle's block-arrow blocks), instead of :func:`group_redundancy` on ``J`` and ``cov``.
    update : callable, optional
        ``update(state, sigmas, estimated, frozen) -> sigmas``: the next round's sigmas in place of one
        :func:`update_components` step (``estimated``, ``frozen`` to be updated as it does): the corner
        bundle iterates the update on its linearised rows until it settles
        (:func:`handeye_cli.core.solve.bundle_linear.settle_components`), so that each solve jumps
        to about where a dozen plain rounds would go. The fixed point, and the stopping test, are the same.

    Returns
    -------
    (ComponentEstimate, state)
        The estimate and the last round's state.
    """
    floors = dict(floors or {})
    sigmas = {g: float(given[g]) for g in groups}
    converged = False
    state = None
    iterations = 0
    estimated = {g: False for g in groups}
    frozen: set[str] = set()
    redundancy_of: dict[str, float] = {}

    def redundancies(J: Any, cov: Any, state: Any, weights: np.ndarray | None) -> dict[str, float]:
        if redundancy is not None:
            return redundancy(state)
        return group_redundancy(J, cov, groups, weights)

    for iterations in range(1, max_iterations + 1):  # noqa: B007 (the count is reported)
        previous = state
        r, J, cov, state = solve_once(dict(sigmas))
        if settled is not None and previous is not None and settled(previous, state):
            converged = True
            break
        weights = None if row_weights is None else row_weights(state)
        redundancy_of = redundancies(J, cov, state, weights)
        omega = {g: float(np.sum(r[rows] ** 2)) for g, rows in groups.items()}
        counts = {g: _row_count(rows, weights) for g, rows in groups.items()}
        if update is not None:
            new = update(state, dict(sigmas), estimated, frozen)
        else:
            new = update_components(sigmas, omega, redundancy_of, counts, estimated, frozen, fixed, floors)
        change = max(abs(new[g] / sigmas[g] - 1.0) for g in groups)
        sigmas = new
        if change < rtol:
            converged = True
            break
    else:
        # the last update was not solved with: solve once more so that the state matches the sigmas
        r, J, cov, state = solve_once(dict(sigmas))
        redundancy_of = redundancies(J, cov, state, None if row_weights is None else row_weights(state))
    return (
        ComponentEstimate(
            sigmas=sigmas,
            given={g: float(given[g]) for g in groups},
            redundancy=redundancy_of,
            estimated=estimated,
            iterations=iterations,
            converged=converged,
        ),
        state,
    )


def update_components(
    sigmas: Mapping[str, float],
    omega: Mapping[str, float],
    redundancy: Mapping[str, float],
    counts: Mapping[str, float],
    estimated: dict[str, bool],
    frozen: set[str],
    fixed: Sequence[str] = (),
    floors: Mapping[str, float] | None = None,
) -> dict[str, float]:
    """One round's ``sigma_g^2 <- sigma_g^2 (Omega_g / r_g)^power`` for every group (:func:`estimate_components`).

    ``omega``: each group's sum of squared whitened residuals at this round's solution; ``redundancy`` its
    ``r_g``; ``counts`` its rows (``n_g``). ``estimated`` and ``frozen`` are updated in place (a group whose
    redundancy drops below ``MIN_REDUNDANCY`` after having been estimated is frozen at its last sigma).
    """
    floors = floors or {}
    new = dict(sigmas)
    for g in sigmas:
        if g in fixed or g in frozen or redundancy[g] < MIN_REDUNDANCY:
            # not checked by the data (any more): keep the sigma of the last round that was; a
            # group that drops out is frozen, else it would flip in and out of the estimate
            if g not in fixed and estimated[g]:
                frozen.add(g)
            estimated[g] = False
            continue
        # Foerstner's step sigma^2 * Omega / r converges at the rate 1 - r / n (the share of the
        # group's rows that its own prior determines); raising the ratio to n / r would be the
        # Newton step of that fixed point in log sigma^2 for one group alone, but the groups are
        # coupled (a robot rotation moves the board like a translation) and it oscillates: half
        # of it (measured: 1 % in 4 to 6 rounds), and only near the fixed point
        ratio = omega[g] / redundancy[g]
        near = 1.0 / NEWTON_RANGE < ratio < NEWTON_RANGE
        power = min(0.5 * (1.0 + counts[g] / redundancy[g]), MAX_NEWTON_POWER) if near else 1.0
        new[g] = max(sigmas[g] * ratio ** (0.5 * power), floors.get(g, 0.0))
        estimated[g] = True
    return new


def single_thread_blas() -> contextlib.AbstractContextManager[Any]:
    """A context holding BLAS to one thread (threadpoolctl, when installed): the refinements' small dense
    products and inverses run slower on several threads than on one, and the machine is shared."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl comes with scikit-learn, not with scipy
        return contextlib.nullcontext()
    limits: contextlib.AbstractContextManager[Any] = threadpool_limits(limits=1, user_api="blas")
    return limits


def median(a: np.ndarray) -> float:
    """The median (NaN of nothing), without ``np.median``, which imports ``numpy.ma`` (0.1 s at start-up)."""
    a = np.sort(np.asarray(a, dtype=float).ravel())
    if not a.size:
        return float("nan")
    k = a.size // 2
    return float(a[k] if a.size % 2 else 0.5 * (a[k - 1] + a[k]))


def mad_sigma(r: np.ndarray) -> float:
    """Robust 1-sigma of residuals: 1.4826 times the median absolute value (their centre is 0)."""
    return MAD_TO_SIGMA * median(np.abs(np.asarray(r, dtype=float)))


def rho(z: np.ndarray, loss: str) -> np.ndarray:
    """Robust loss ``rho(z)`` of ``z = (r / f_scale)^2``, scipy's definitions."""
    if loss == "linear":
        return z
    if loss == "soft_l1":
        return 2.0 * (np.sqrt(1.0 + z) - 1.0)
    if loss == "huber":
        return np.asarray(np.where(z <= 1.0, z, 2.0 * np.sqrt(z) - 1.0), dtype=float)
    return np.asarray(np.log1p(z), dtype=float)


def robust_residual(r: np.ndarray, loss: str, f_scale: float) -> np.ndarray:
    """``f sign(r) sqrt(rho((r / f)^2))``: residuals whose half sum of squares is the robust cost."""
    if loss == "linear":
        return r
    return np.asarray(f_scale * np.sign(r) * np.sqrt(rho((r / f_scale) ** 2, loss)), dtype=float)


def robust_cost(r: np.ndarray, loss: str, f_scale: float) -> float:
    """``0.5 f_scale^2 sum rho((r / f_scale)^2)``, the cost scipy reports."""
    return float(0.5 * f_scale**2 * np.sum(rho((r / f_scale) ** 2, loss)))


@dataclass(frozen=True)
class FrameWeights:
    """Outcome of :func:`frame_weights`.

    Attributes
    ----------
    weights : ndarray, shape (n,)
        Robust weight of each frame in ``[0, 1]`` (1: a frame the data do not check).
    statistic : ndarray, shape (n,)
        ``u_i = |z_i| / sqrt(k)``, the frame's RMS standardised residual in sigmas of the model; NaN where
        not checked.
    scale : float
        The data's own scale of ``z`` (``mad_sigma`` over all checked frames' components), floored.
    mad_scale : float
        That scale before the floor.
    """

    weights: np.ndarray
    statistic: np.ndarray
    scale: float
    mad_scale: float


def frame_weights(
    z: np.ndarray, loss: str, f_scale: float, *, floor: float, outlier_factor: float
) -> FrameWeights:
    """Robust weight of every frame from its standardised residual vector (docs/noise-estimation.md).

    Parameters
    ----------
    z : ndarray, shape (n, k)
        Per frame, ``k`` residual components that are independent standard normals under the model
        (a frame's decorrelated, standardised residual); a row of NaN is a frame the data do not check.
    loss : {"linear", "soft_l1", "huber", "cauchy"}
        The weight function, ``rho'(s)`` of ``s = (u / (f_scale scale))^2`` (scipy's definitions).
    f_scale : float
        Where the loss bends, in scales (``u / scale``).
    floor : float
        Smallest scale: a set whose frames agree better than the model says is weighed at the model's
        own scale, not at its (then small) spread.
    outlier_factor : float
        A frame beyond ``outlier_factor * f_scale`` scales gets weight 0: a gross error is dropped,
        not averaged in with a small weight.

    Returns
    -------
    FrameWeights
    """
    z = np.asarray(z, dtype=float)
    n, k = z.shape
    checked = np.all(np.isfinite(z), axis=1)
    u = np.full(n, np.nan)
    u[checked] = np.linalg.norm(z[checked], axis=1) / np.sqrt(k)
    mad = mad_sigma(z[checked]) if checked.any() else float("nan")
    scale = max(mad, floor) if np.isfinite(mad) else floor
    w = np.ones(n)
    if loss == "linear" or not checked.any():
        return FrameWeights(w, u, scale, mad)
    s = (u[checked] / (f_scale * scale)) ** 2
    if loss == "huber":
        wc = np.where(s <= 1.0, 1.0, 1.0 / np.sqrt(np.maximum(s, 1.0)))
    elif loss == "soft_l1":
        wc = 1.0 / np.sqrt(1.0 + s)
    else:  # cauchy
        wc = 1.0 / (1.0 + s)
    w[checked] = np.where(u[checked] > outlier_factor * f_scale * scale, 0.0, wc)
    return FrameWeights(w, u, scale, mad)
