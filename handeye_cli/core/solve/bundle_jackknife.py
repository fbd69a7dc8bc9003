"""The corner bundle's covariance from the data: a delete-a-block jackknife over frames (docs/noise-estimation.md).

The bundle's own covariance ``inv(J^T J)`` holds only where its model does: independent corners of
one sigma per camera, independent robot errors of the estimated sigmas, and those sigmas known. On
real sets with few frames neither holds. The variance components are estimated from a handful of
redundant rows (ViSP's 8 frames: 4.7 rows' worth for the robot's rotation), and X moves with them;
errors that move a whole view (intrinsics a little off) make hundreds of corners claim a pose far
more precise than it is. A refit without some frames, by the very same estimator (variance
components, robust frame weights and all), sees both.

``G = min(blocks, n)`` blocks of consecutive frames with corners; without block b the estimate moves
by ``delta_b`` (left perturbations of X and Y, the covariance's parameters), and the jackknife
covariance is ``(G-1)/G sum_b (delta_b - mean)(delta_b - mean)^T``
(:func:`handeye_cli.core.solve.refine_model.jackknife_spread`, the pose-pair refinement's). Reported: in
every direction the larger of the two (:func:`dominating`). A single factor on the model's
(``max(1, k)``, ``k = trace(inv(cov_model) cov_jackknife) / 12``, the pose-pair refinement's rule,
reported as ``jackknife_factor``) is too small where the excess lies in a few directions: on ViSP
the whitened jackknife's eigenvalues are 261, 79 and 15 against a mean of 30. Each refit starts
from the full solution and its noise estimate (a warm start). The refit is the caller's: the bundle's
default is linearised (:func:`handeye_cli.core.solve.bundle_linear.linearised_refit`, one Gauss-Newton
step with the fold's variance components re-estimated on the linearised rows), its exact form a full
re-solve (``covariance="model_or_exact_jackknife"``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.solve.refine_model import jackknife_blocks, jackknife_factor, jackknife_spread
from handeye_cli.errors import HandeyeError

__all__ = [
    "COVARIANCES",
    "CORNER_JACKKNIFE_BLOCKS",
    "FrameJackknife",
    "dominating",
    "frame_blocks",
    "frame_jackknife",
    "left_delta",
]

#: The covariance the bundle reports: its model's, or that scaled up to the frame jackknife's (linearised folds,
#: :mod:`handeye_cli.core.solve.bundle_linear`), or to the jackknife's of exact refits.
COVARIANCES: tuple[str, ...] = ("model", "model_or_jackknife", "model_or_exact_jackknife")
#: Covariances that form a frame jackknife, and how its folds are solved.
JACKKNIFE_FOLDS = {"model_or_jackknife": "linearised", "model_or_exact_jackknife": "exact"}
#: Most blocks of frames (each one exact refit): every frame its own block up to this many frames. The mean
#: variance ratio over 12 parameters from 10 blocks has a relative sd of about sqrt(2 / (9 * 12)) = 0.14 if
#: the parameters were independent, more for the correlated ones here: enough to tell 1 from 4.
CORNER_JACKKNIFE_BLOCKS = 10
#: Fewest frames with corners left in a fold (what the bundle itself needs).
MIN_FOLD_FRAMES = 3
#: Fewest blocks for a jackknife at all.
MIN_BLOCKS = 3


@dataclass(frozen=True, eq=False)
class FrameJackknife:
    """Outcome of :func:`frame_jackknife`.

    Attributes
    ----------
    covariance : ndarray, shape (12, 12), or None
        Jackknife covariance of ``[dr_X, dt_X, dr_Y, dt_Y]`` (rad, m); None when not formed.
    factor : float
        ``trace(inv(cov_model) covariance) / 12`` (NaN when not formed): 1 when the model holds.
    folds : int
        Blocks refitted.
    reason : str
        Why there is no jackknife (empty when there is).
    refits : str
        How the folds were solved: ``exact`` (the estimator re-run) or ``linearised`` (one Gauss-Newton
        step from the solution, the noise re-estimated on the linearised rows).
    """

    covariance: np.ndarray | None
    factor: float
    folds: int
    reason: str = ""
    refits: str = "exact"


def frame_blocks(seen: np.ndarray, blocks: int) -> list[np.ndarray]:
    """Frame indices of the frames with corners (``seen``) in ``min(blocks, n_seen)`` consecutive blocks."""
    frames = np.flatnonzero(np.asarray(seen, dtype=bool))
    return [frames[b] for b in jackknife_blocks(frames.size, blocks)]


def left_delta(T: np.ndarray, T0: np.ndarray) -> np.ndarray:
    """``[rotvec(R R0^T), t - t0]`` (6,): ``T`` as a left perturbation of ``T0``, the covariance's parameters."""
    return np.concatenate([se3.rotvec_from_matrix(T[:3, :3] @ T0[:3, :3].T), T[:3, 3] - T0[:3, 3]])


def frame_jackknife(
    refit: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    seen: np.ndarray,
    X: np.ndarray,
    Y: np.ndarray,
    cov_model: np.ndarray,
    blocks: int = CORNER_JACKKNIFE_BLOCKS,
    refits: str = "exact",
) -> FrameJackknife:
    """Delete-a-block jackknife of X and Y over frames (module docstring).

    Parameters
    ----------
    refit : callable
        ``refit(keep) -> (X, Y)``: the same estimator on the frames ``keep`` (sorted indices), warm-started;
        raises :class:`~handeye_cli.errors.HandeyeError` when that subset cannot be solved.
    seen : ndarray of bool, shape (N,)
        Frames with corners: the ones deleted in blocks (the others carry only their robot prior and stay).
    X, Y : ndarray, shape (4, 4)
        The full set's solution.
    cov_model : ndarray, shape (>= 12, >= 12)
        The model's covariance; its first 12 rows are X's and Y's.
    blocks : int
        Most blocks (:data:`CORNER_JACKKNIFE_BLOCKS`).
    refits : str
        What ``refit`` is, in words (``exact`` or ``linearised``), reported in the outcome.

    Returns
    -------
    FrameJackknife
        Without a covariance (and saying why) when there are too few frames for ``MIN_BLOCKS`` folds of
        ``MIN_FOLD_FRAMES`` frames, or when a fold cannot be solved.
    """
    seen = np.asarray(seen, dtype=bool)
    groups = frame_blocks(seen, blocks)
    n_seen = int(seen.sum())
    if len(groups) < MIN_BLOCKS or n_seen - max(len(g) for g in groups) < MIN_FOLD_FRAMES:
        return FrameJackknife(
            None, float("nan"), 0, f"{n_seen} frames with corners: too few to leave any out", refits
        )
    deltas = []
    everything = np.arange(seen.size)
    for b in groups:
        keep = np.setdiff1d(everything, b)
        try:
            Xb, Yb = refit(keep)
        except HandeyeError as err:
            frames = ", ".join(str(int(i)) for i in b)
            return FrameJackknife(
                None, float("nan"), 0, f"without frame(s) {frames} it cannot be solved: {err}", refits
            )
        deltas.append(np.concatenate([left_delta(Xb, X), left_delta(Yb, Y)]))
    cov = jackknife_spread(np.stack(deltas))
    return FrameJackknife(
        cov, jackknife_factor(np.asarray(cov_model)[:12, :12], cov), len(groups), refits=refits
    )


def dominating(cov_model: np.ndarray, cov_jackknife: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The map ``A`` with ``A cov_model A^T`` the larger of the two covariances in every direction.

    With ``cov_model = L L^T`` and ``inv(L) cov_jackknife inv(L)^T = V diag(lam) V^T``,
    ``A = L V diag(sqrt(max(lam, 1))) V^T inv(L)``: ``A cov_model A^T = L V diag(max(lam, 1)) V^T L^T``
    dominates both (in the Loewner order) and equals the model's where the jackknife sees less (also in
    the directions the G - 1 folds' moves do not span).

    Returns
    -------
    (ndarray (p, p), ndarray (p,))
        ``A`` and ``lam``, the jackknife's variance over the model's along each of its principal directions.
    """
    L = np.linalg.cholesky(0.5 * (cov_model + cov_model.T))
    L_inv = np.linalg.inv(L)
    W = L_inv @ cov_jackknife @ L_inv.T
    lam, V = np.linalg.eigh(0.5 * (W + W.T))
    A = L @ V @ np.diag(np.sqrt(np.maximum(lam, 1.0))) @ V.T @ L_inv
    return A, lam
