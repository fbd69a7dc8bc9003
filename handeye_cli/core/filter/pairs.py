"""Which frame pairs form the motions: every pair for small sets, a bounded well-conditioned set for large.

Every pair of N frames is ``N (N - 1) / 2`` motions: 4,950 at 100 frames, 4.5
million at 3,000, and each motion costs a 12 x 12 block of the stacked system
(docs/solvers.md#kronecker-vectorisation). Past :data:`ALL_PAIRS_MAX_FRAMES` frames each
frame is paired instead with a few others (:data:`PAIRS_PER_FRAME`, fewer when
the total would pass :data:`MAX_PAIRS`, never fewer than one), chosen among
candidates at power-of-two strides in the given order and at seeded random
offsets: the pairs that rotate most (up to :data:`MAX_GOOD_ANGLE_DEG`; near a
half turn the axis loses its sign) about axes the frame's other pairs do not
already cover. Memory and time are then linear in N.

This module needs only numpy and :mod:`handeye_cli.core.motions`, so the
solvers may import it too (lazily: ``handeye_cli.core.filter`` imports
``handeye_cli.core.solve``).
"""

from __future__ import annotations

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.motions import pair_indices
from handeye_cli.core.names import Configuration

#: Sets of up to this many frames use every pair (4,950 motions at 100 frames).
ALL_PAIRS_MAX_FRAMES = 100
#: Larger sets: the motions each frame takes part in as the first of its pairs, at most.
PAIRS_PER_FRAME = 10
#: ... and at most this many motions in all (each frame keeps at least one pair).
MAX_PAIRS = 50_000
#: Random candidates per frame, besides the power-of-two strides.
RANDOM_CANDIDATES = 16
#: Rotations beyond this are near a half turn, where the axis sign is lost: they rank last (deg).
MAX_GOOD_ANGLE_DEG = 170.0
#: Frames whose candidates are scored together (8,192 frames of 33 candidates: 9 MB a quaternion array).
_BLOCK_FRAMES = 8192
#: A candidate whose axis is parallel to the frame's pairs so far still counts this much (4-DOF sets).
MIN_AXIS_WEIGHT = 0.1


def motion_pairs(
    base_T_flange: np.ndarray,
    configuration: Configuration,
    *,
    per_frame: int | None = None,
    seed: int = 0,
) -> np.ndarray:
    """Frame pairs ``(i, j)``, ``i < j``, sorted as ``pairs="all"`` sorts them; every pair for small sets.

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per frame (only the rotations are used).
    configuration : Configuration
        ``eye_in_hand`` (motion axes in the flange frame) or ``eye_to_hand`` (in base).
    per_frame : int, optional
        Pairs chosen per frame; default ``min(PAIRS_PER_FRAME, MAX_PAIRS // N)``, at least 1.
        Given, it applies whatever N is (no all-pairs shortcut).
    seed : int
        Seed of the random candidates (the choice is deterministic for a given set and seed).

    Returns
    -------
    ndarray, shape (M, 2), int
        ``M = N (N - 1) / 2`` up to ``ALL_PAIRS_MAX_FRAMES`` frames, else at most ``k N``.
    """
    R = np.asarray(base_T_flange, dtype=float)[:, :3, :3]
    n = R.shape[0]
    if n < 2:
        return np.zeros((0, 2), dtype=int)
    if per_frame is None:
        if n <= ALL_PAIRS_MAX_FRAMES:
            return pair_indices(n, "all")
        per_frame = int(np.clip(MAX_PAIRS // n, 1, PAIRS_PER_FRAME))
    strides = 2 ** np.arange(int(np.floor(np.log2(n - 1))) + 1)
    random_offsets = np.random.default_rng(seed).integers(1, n, size=(n, RANDOM_CANDIDATES))
    quat = se3.quat_xyzw_from_matrix(R)  # once per frame; each candidate motion is then a quaternion product
    if per_frame == 1:
        return _one_pair_each(quat, strides, random_offsets)
    offsets = np.concatenate([np.broadcast_to(strides, (n, strides.size)), random_offsets], axis=1)
    rows = np.arange(n)
    cand = rows[:, None] + offsets
    cand = np.where(cand >= n, cand - n, cand)  # (rows + offsets) % n, (N, c): never the frame itself
    c = cand.shape[1]
    quality = np.empty((n, c))
    picks = min(per_frame, c)
    axes = np.empty((n, c, 3))  # one pick a frame (past MAX_PAIRS = 50,000 frames): _one_pair_each
    eye_in_hand = Configuration(configuration) is Configuration.eye_in_hand
    conj = quat * np.array([-1.0, -1.0, -1.0, 1.0])
    for lo in range(0, n, _BLOCK_FRAMES):  # every candidate of a block of frames at once: memory O(block)
        rows_k = slice(lo, min(lo + _BLOCK_FRAMES, n))
        # the robot motion's rotation (docs/frames.md): R_j^T R_i (flange) or R_j R_i^T (base)
        if eye_in_hand:
            a, b = conj[cand[rows_k]], quat[rows_k, None, :]
        else:
            a, b = quat[cand[rows_k]], conj[rows_k, None, :]
        av, bv = a[..., :3], b[..., :3]
        cross = np.stack(
            [
                av[..., 1] * bv[..., 2] - av[..., 2] * bv[..., 1],
                av[..., 2] * bv[..., 0] - av[..., 0] * bv[..., 2],
                av[..., 0] * bv[..., 1] - av[..., 1] * bv[..., 0],
            ],
            axis=-1,
        )
        v = a[..., 3:] * bv + b[..., 3:] * av + cross
        w = a[..., 3] * b[..., 3] - np.sum(av * bv, axis=-1)
        s = np.sqrt(np.sum(v * v, axis=-1))
        angle = 2.0 * np.arctan2(s, np.abs(w))  # in [0, pi], the axis taken with w >= 0
        axes[rows_k] = v * (np.where(w < 0, -1.0, 1.0) / np.where(s > 0, s, 1.0))[..., None]
        q = np.sin(angle / 2.0)
        quality[rows_k] = np.where(angle <= np.radians(MAX_GOOD_ANGLE_DEG), q, MIN_AXIS_WEIGHT * q)
    separation = np.ones((n, c))
    taken = np.zeros((n, c), dtype=bool)
    picked = []
    for pick in range(picks):
        score = np.where(taken, -1.0, quality * np.maximum(separation, MIN_AXIS_WEIGHT))
        best = np.argmax(score, axis=1)
        taken[rows, best] = True
        picked.append(cand[rows, best])
        if pick == picks - 1:
            break  # the last pick: no separation to update
        w = axes[rows, best]  # (N, 3)
        sin_between = np.sqrt(np.clip(1.0 - np.einsum("nci,ni->nc", axes, w) ** 2, 0.0, 1.0))
        separation = np.minimum(separation, sin_between)
    j = np.stack(picked, axis=1)
    i = np.broadcast_to(rows[:, None], j.shape)
    # sorted unique (i, j) rows through one integer key per pair (np.unique over rows sorts 2-field records,
    # ten times slower at 100,000 frames)
    key = np.unique(np.minimum(i, j).ravel().astype(np.int64) * n + np.maximum(i, j).ravel())
    return np.stack([key // n, key % n], axis=-1).astype(int)


def _one_pair_each(quat: np.ndarray, strides: np.ndarray, random_offsets: np.ndarray) -> np.ndarray:
    """:func:`motion_pairs` with one pair a frame: each frame's candidate (the strides, then its random
    offsets, in that order) whose motion rotates most by :func:`motion_pairs`' quality, from the angle alone
    (``|q_i . q_j| = cos(angle / 2)``), one candidate of every frame at a time ((N, 4) arrays: a stride is
    the quaternions rotated, a random offset one gather), the same pairs as the candidates scored at once."""
    n = quat.shape[0]
    rows = np.arange(n)
    cos_good = np.cos(np.radians(MAX_GOOD_ANGLE_DEG) / 2.0)
    quality = np.empty((strides.size + random_offsets.shape[1], n))
    for k in range(quality.shape[0]):
        if k < strides.size:
            s = int(strides[k]) % n
            other = np.concatenate([quat[s:], quat[:s]])
        else:
            j = rows + random_offsets[:, k - strides.size]
            other = np.take(quat, np.where(j >= n, j - n, j), axis=0)
        w = np.abs(np.einsum("nj,nj->n", other, quat))  # |cos(angle / 2)|
        q = np.sqrt(np.clip(1.0 - w * w, 0.0, 1.0))  # sin(angle / 2)
        quality[k] = np.where(w >= cos_good, q, MIN_AXIS_WEIGHT * q)
    best = np.argmax(quality, axis=0)  # the first of equals, as the candidates scored at once
    offset = np.where(best < strides.size, strides[np.minimum(best, strides.size - 1)], 0)
    random = best >= strides.size
    offset[random] = random_offsets[rows[random], best[random] - strides.size]
    j = rows + offset
    j = np.where(j >= n, j - n, j)
    key = np.unique(np.minimum(rows, j).astype(np.int64) * n + np.maximum(rows, j))
    return np.stack([key // n, key % n], axis=-1).astype(int)
