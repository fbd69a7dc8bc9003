"""The N frames that determine X best, on the set's common yardstick (section 6)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core.filter._common import (
    DEFAULT_MIN_RELATIVE_SV,
    _motions,
    _robot_dof,
    _scaled_system,
    _translation_basis,
)
from handeye_cli.core.motions import check_pose_pairs, relative_motions
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve.kronecker import length_scale
from handeye_cli.errors import InputError


@dataclass(frozen=True, eq=False)
class BestSubset:
    """Outcome of :func:`best_subset`.

    Attributes
    ----------
    indices : ndarray, shape (n,), int
        Chosen frames, in the order the greedy search added them.
    mask : ndarray, shape (N,), bool
        The same as a mask over the input frames.
    smallest_relative_sv : float
        :func:`subset_conditioning` of the chosen frames.
    first_n_smallest_relative_sv : float
        :func:`subset_conditioning` of the first n frames, for comparison.
    dof : int
        6 or 4, the robot model used.
    """

    indices: np.ndarray
    mask: np.ndarray
    smallest_relative_sv: float
    first_n_smallest_relative_sv: float
    dof: int


@dataclass(frozen=True, eq=False)
class _Yardstick:
    """One scaled system for every subset of a pose set: the full set's ``L``, basis ``Q`` and scale."""

    P: np.ndarray  # (N, 4, 4) base_T_flange, m
    C: np.ndarray  # (N, 4, 4) cam_T_target, m
    configuration: Configuration
    dof: int
    L: float  # RMS |t_A| over the full set's motion pairs (motion_pairs: all of a small set), m
    Q: np.ndarray  # (3, k) observable directions of t_X
    sv_per_motion: float  # largest singular value of the full system / sqrt(number of motions)

    def smallest(self, frames: np.ndarray) -> float:
        """Smallest singular value of ``frames``' system over its per-motion full-set scale."""
        A, B, _ = _motions(self.P[frames], self.C[frames], self.configuration)
        sv = np.linalg.svd(_scaled_system(A, B, self.Q, self.L), compute_uv=False)
        return float(sv[-1] / (self.sv_per_motion * np.sqrt(A.shape[0])))

    def gram_with(self, c: int) -> np.ndarray:
        """Gram blocks ``M_ic^T M_ic`` of frame ``c``'s motion with every frame i (a zero block at c),
        each pair ordered ``(min, max)`` as ``pairs="all"`` orders it, shape (N, K, K)."""
        n = self.P.shape[0]
        others = np.delete(np.arange(n), c)
        pairs = np.stack([np.minimum(others, c), np.maximum(others, c)], axis=-1)
        A, B, _ = relative_motions(self.P, self.C, self.configuration, pairs)
        rows = _scaled_system(A, B, self.Q, self.L).reshape(n - 1, 12, -1)
        G = np.zeros((n, rows.shape[-1], rows.shape[-1]))
        G[others] = np.einsum("mri,mrj->mij", rows, rows)
        return G


def _yardstick(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration, dof: int | None
) -> tuple[_Yardstick, np.ndarray, np.ndarray]:
    """The common system, its per-pair rows ``(M, 12, K)`` and the pair indices ``(M, 2)``."""
    P, C = check_pose_pairs(base_T_flange, cam_T_target)
    configuration = Configuration(configuration)
    dof_used, _, _ = _robot_dof(P, dof)
    Q = _translation_basis(P, configuration, dof_used)
    A, B, idx = _motions(P, C, configuration)
    L = length_scale(A)
    rows = _scaled_system(A, B, Q, L)
    top = float(np.linalg.svd(rows, compute_uv=False)[0])
    stick = _Yardstick(P, C, configuration, dof_used, L, Q, top / np.sqrt(A.shape[0]))
    return stick, rows.reshape(A.shape[0], 12, -1), idx


def subset_conditioning(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    frames: np.ndarray,
    *,
    dof: int | None = None,
) -> float:
    """How well some frames of a pose set determine X, on the set's common yardstick (section 6).

    The smallest singular value of the stacked system over all pairs of
    ``frames`` (section 3), scaled by the whole set's ``L`` and with the
    4-DOF unobservable direction removed, divided by what the largest would
    be for as many motions as good as the whole set's average (the full
    system's largest singular value times ``sqrt(m / m_full)``). Unlike
    :attr:`NontrivialCheck.smallest_relative`, which divides by the subset's
    own largest value and so is scale-free, this compares subsets of one set
    fairly: a subset that barely moves has all its singular values at the
    noise level, nearly equal, and a high ratio to its own largest.

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per frame, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per frame, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    frames : ndarray, shape (n,), int
        Indices of the frames to rate (at least 2).
    dof : {6, 4}, optional
        Robot model; ``None`` detects 4 when every rotation is about base z.

    Returns
    -------
    float
        The relative smallest singular value; larger is better.

    Raises
    ------
    InputError
        On malformed poses, a bad ``dof`` or bad ``frames``.
    UnsolvableError
        When no robot motion translates (the system has no scale).
    """
    stick, _, _ = _yardstick(base_T_flange, cam_T_target, configuration, dof)
    frames = np.asarray(frames, dtype=int)
    n_frames = stick.P.shape[0]
    if frames.ndim != 1 or len(set(frames.tolist())) < 2 or frames.min() < 0 or frames.max() >= n_frames:
        raise InputError(f"frames: expected at least 2 distinct indices in 0 to {n_frames - 1}, got {frames}")
    return stick.smallest(frames)


def _determined(G: np.ndarray, floor: float) -> tuple[np.ndarray, np.ndarray]:
    """Per Gram matrix ``(..., K, K)``: directions determined (singular value above ``floor``) and
    the smallest singular value among them (0 when none is)."""
    sv = np.sqrt(np.clip(np.linalg.eigvalsh(G), 0.0, None))
    above = sv > floor
    weakest = np.min(np.where(above, sv, np.inf), axis=-1)
    return above.sum(axis=-1), np.where(np.isfinite(weakest), weakest, 0.0)


def _pick(rank: np.ndarray, weakest: np.ndarray, taken: list[int]) -> int:
    """Index of the largest ``(rank, weakest)``, lexicographically, outside ``taken``."""
    rank = rank.astype(float)
    rank[taken] = -1.0
    return int(np.lexsort((weakest, rank))[-1])


def best_subset(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    n: int,
    *,
    dof: int | None = None,
    min_relative_sv: float = DEFAULT_MIN_RELATIVE_SV,
) -> BestSubset:
    """Choose the n frames that determine X best, greedily (docs/invariants-and-conventions.md#the-best-n-frames).

    The criterion is :func:`subset_conditioning`: the smallest singular
    value of the stacked system on the set's common yardstick. Its Gram
    matrix is ``sum_{i<j in S} M_ij^T M_ij``, so the per-pair blocks are
    built as needed (a frame's blocks with every other frame when it is
    chosen: memory linear in N) and adding a frame adds its blocks with the
    frames already chosen. The search starts from the best pair of frames
    (among :func:`handeye_cli.core.filter.pairs.motion_pairs`: every pair of
    a set of up to 100 frames) and adds, one at
    a time, the frame that determines the most directions (singular values
    above ``min_relative_sv`` on the yardstick) and, among those, maximises
    the smallest singular value: by rank while the set is too small to
    determine everything, by the smallest singular value alone after that.

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per frame, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per frame, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    n : int
        Number of frames to choose, 2 to N.
    dof : {6, 4}, optional
        Robot model; ``None`` detects 4 when every rotation is about base z.
    min_relative_sv : float
        A direction counts as determined above this on the yardstick.

    Returns
    -------
    BestSubset
        The chosen frames and their conditioning against the first n frames'.

    Raises
    ------
    InputError
        On malformed poses, a bad ``dof`` or ``n`` outside 2 to N.
    UnsolvableError
        When no robot motion translates (the system has no scale).
    """
    stick, rows, idx = _yardstick(base_T_flange, cam_T_target, configuration, dof)
    n_frames = stick.P.shape[0]
    if not 2 <= n <= n_frames:
        raise InputError(f"best subset: expected 2 to {n_frames} frames, got {n}")
    G_pair = np.einsum("mri,mrj->mij", rows, rows)  # Gram block of each motion of the yardstick's pairs
    floor = min_relative_sv * stick.sv_per_motion  # for one motion; a set of m motions: times sqrt(m)
    first = _pick(*_determined(G_pair, floor), [])
    chosen = [int(idx[first, 0]), int(idx[first, 1])]
    total = G_pair[first]
    del G_pair, rows
    with_chosen = stick.gram_with(chosen[0]) + stick.gram_with(chosen[1])  # (N, K, K)
    while len(chosen) < n:
        m = len(chosen) * (len(chosen) + 1) // 2  # motions once one more frame is added
        k = _pick(*_determined(total + with_chosen, floor * np.sqrt(m)), chosen)
        total = total + with_chosen[k]
        with_chosen = with_chosen + stick.gram_with(k)
        chosen.append(k)

    indices = np.array(chosen, dtype=int)
    mask = np.zeros(n_frames, dtype=bool)
    mask[indices] = True
    return BestSubset(
        indices=indices,
        mask=mask,
        smallest_relative_sv=stick.smallest(indices),
        first_n_smallest_relative_sv=stick.smallest(np.arange(n)),
        dof=stick.dof,
    )
