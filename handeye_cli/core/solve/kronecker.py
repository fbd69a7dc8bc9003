"""Kronecker (vectorisation) solver of ``A X = X B`` (docs/solvers.md#kronecker-vectorisation).

With column-major ``vec``, each motion gives 12 rows in the 12 unknowns
``[vec(R_X); t_X]``::

    [ I3 kron R_A - R_B^T kron I3    0       ] [vec R_X]   [  0  ]
    [ -(t_B^T kron I3)               R_A - I3 ] [  t_X  ] = [ -t_A ]

Rotation and translation are solved together, in one least-squares system
over every motion, after dividing every translation by a length ``L`` (the
RMS of ``|t_A|``) so that the answer, the singular values and every
threshold are the same in metres and in millimetres. The 3x3 block is then
projected onto SO(3) and ``t_X`` re-solved with ``R_X`` fixed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.motions import relative_motions, y_from_x
from handeye_cli.core.names import Configuration
from handeye_cli.errors import UnsolvableError

#: Singular values below this fraction of the largest count as zero (scaled system).
RANK_RTOL = 1e-8


@dataclass(frozen=True)
class KroneckerSolution:
    """Result of :func:`kronecker_from_motions`.

    Attributes
    ----------
    R : ndarray, shape (3, 3)
        ``R_X`` after projection onto SO(3).
    t : ndarray, shape (3,)
        ``t_X`` re-solved with ``R`` fixed, metres (zero along any direction
        outside ``translation_basis``).
    raw_R : ndarray, shape (3, 3)
        The 3x3 block straight from the least-squares solve.
    length_scale_m : float
        ``L``, the RMS of ``|t_A|``, metres.
    diagnostics : dict
        Plain-Python diagnostics: ``raw_orthogonality``, ``singular_values``
        (of the full scaled 12-column system, descending), ``rank``,
        ``condition_number`` (of the columns solved for), ``null_space``
        (right singular vectors of the full system below ``RANK_RTOL``, in
        ``[vec R_X; t_X / L]`` coordinates), ``degenerate_directions``
        (words and vectors for the directions the solved system cannot fix),
        ``length_scale_m``.
    """

    R: np.ndarray
    t: np.ndarray
    raw_R: np.ndarray
    length_scale_m: float
    diagnostics: dict[str, Any]


def length_scale(A: np.ndarray) -> float:
    """RMS of the robot translations ``|t_A|``, metres (docs/solvers.md#unit-scaling).

    Raises
    ------
    UnsolvableError
        When no motion translates (the translation rows carry nothing).
    """
    L = float(np.sqrt(np.mean(np.sum(np.asarray(A)[:, :3, 3] ** 2, axis=-1))))
    if not L > 0:
        raise UnsolvableError(
            "no robot motion translates the flange origin (RMS |t_A| = 0 mm); the Kronecker solver "
            "needs translations between poses; move the flange, or use --solver tsai for pure rotations"
        )
    return L


def kronecker_system(A: np.ndarray, B: np.ndarray, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Stacked Kronecker system for ``A X = X B`` with translations divided by ``L``.

    Parameters
    ----------
    A, B : ndarray, shape (M, 4, 4)
        Motions (see :func:`handeye_cli.core.motions.relative_motions`), metres.
    L : float
        Length scale, metres.

    Returns
    -------
    M : ndarray, shape (12 M, 12)
        Rows of section 3, unknowns ``[vec(R_X) (column-major); t_X / L]``.
    b : ndarray, shape (12 M,)
        Right-hand side ``[0; -t_A / L]`` per motion.
    """
    Mb = _augmented_rows(A, B, L)
    n = Mb.shape[0]
    return Mb[:, :, :12].reshape(12 * n, 12), Mb[:, :, 12].reshape(12 * n)


def _augmented_rows(A: np.ndarray, B: np.ndarray, L: float) -> np.ndarray:
    """``[M_m | b_m]`` of each motion, shape (M, 12, 13), written in place (no Kronecker products formed)."""
    RA, RB = A[:, :3, :3], B[:, :3, :3]
    n = A.shape[0]
    Mb = np.zeros((n, 12, 13))
    # (I3 kron R_A)[3a+p, 3b+q] = d_ab R_A[p, q];  (R_B^T kron I3)[3a+p, 3b+q] = R_B[b, a] d_pq
    for a in range(3):
        Mb[:, 3 * a : 3 * a + 3, 3 * a : 3 * a + 3] = RA
    for a in range(3):
        for b in range(3):
            for p in range(3):
                Mb[:, 3 * a + p, 3 * b + p] -= RB[:, b, a]
    # (t_B^T kron I3)[p, 3b+q] = t_B[b] d_pq
    tB = B[:, :3, 3] / L
    for p in range(3):
        Mb[:, 9 + p, p:9:3] = -tB
    Mb[:, 9:, 9:12] = RA - np.eye(3)
    Mb[:, 9:, 12] = -A[:, :3, 3] / L
    return Mb


def _tall_r(X: np.ndarray, rows: int = 1024) -> np.ndarray:
    """The R of a tall matrix's QR, by blocks of ``rows`` (TSQR: one stacked QR per level, each block in
    cache; three times faster than one QR of 600,000 rows, the same R up to row signs)."""
    m, c = X.shape
    k = m // rows
    if k < 2:
        return np.asarray(np.linalg.qr(X, mode="r"))
    blocks = np.asarray(np.linalg.qr(X[: k * rows].reshape(k, rows, c), mode="r"))  # (k, c, c)
    return _tall_r(np.concatenate([blocks.reshape(-1, c), X[k * rows :]]), rows)


#: Motions per block of the stacked system: 4,096 motions are 49,152 rows, 5 MB.
CHUNK_MOTIONS = 4096


def _reduced_system(A: np.ndarray, B: np.ndarray, L: float) -> tuple[np.ndarray, np.ndarray]:
    """The stacked system ``(M, b)``, or for more than two motions the 12 rows that stand for it.

    Tall (12 rows per motion): the R of a QR of ``[M | b]`` keeps everything the least squares and the
    singular values need (``M = Q R``, so ``|M x - b| = |R x - Q^T b| + const`` and M, R share their
    singular values and right vectors), and the SVDs run on 12 rows, not 12 M. Built and reduced
    ``CHUNK_MOTIONS`` motions at a time, so that memory stays a few MB whatever the number of motions.
    """
    if A.shape[0] <= 2:
        return kronecker_system(A, B, L)
    parts = [
        _tall_r(_augmented_rows(A[k : k + CHUNK_MOTIONS], B[k : k + CHUNK_MOTIONS], L).reshape(-1, 13))
        for k in range(0, A.shape[0], CHUNK_MOTIONS)
    ]
    Rb = parts[0] if len(parts) == 1 else _tall_r(np.concatenate(parts))
    return Rb[:12, :12], Rb[:12, 12]


def reduced_scaled_system(A: np.ndarray, B: np.ndarray, Q: np.ndarray, L: float | None = None) -> np.ndarray:
    """At most 12 rows with the singular values and right vectors of the scaled system with ``t_X``
    restricted to ``Q`` (columns ``[vec R_X; Q^T t_X / L]``; :func:`_reduced_system`): for an SVD of it."""
    M, _ = _reduced_system(A, B, length_scale(A) if L is None else L)
    return np.concatenate([M[:, :9], M[:, 9:] @ Q], axis=1)


def _lstsq(M: np.ndarray, b: np.ndarray, rtol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-norm least squares with singular values below ``rtol * s_max`` dropped."""
    U, s, Vt = np.linalg.svd(M, full_matrices=False)
    keep = s > rtol * s[0] if s.size and s[0] > 0 else np.zeros_like(s, dtype=bool)
    x = Vt[keep].T @ ((U[:, keep].T @ b) / s[keep])
    return x, s, Vt


def solve_translation(
    A: np.ndarray,
    B: np.ndarray,
    R_X: np.ndarray,
    translation_basis: np.ndarray | None = None,
    rank_rtol: float = RANK_RTOL,
) -> np.ndarray:
    """``t_X`` from ``(R_A - I) t_X = R_X t_B - t_A`` with ``R_X`` fixed (section 3).

    Parameters
    ----------
    A, B : ndarray, shape (M, 4, 4)
        Motions, metres.
    R_X : ndarray, shape (3, 3)
        Rotation of X.
    translation_basis : ndarray, shape (3, k), optional
        Orthonormal columns spanning the part of ``t_X`` to solve for; the
        rest is 0 (4-DOF: the unobservable direction is left out).
    rank_rtol : float
        Relative singular-value cut-off of the least-squares solve.

    Returns
    -------
    ndarray, shape (3,)
        ``t_X``, metres, in the frame of X's left index (base or flange).
    """
    Q = np.eye(3) if translation_basis is None else np.asarray(translation_basis, dtype=float)
    C = ((A[:, :3, :3] - np.eye(3)) @ Q).reshape(-1, Q.shape[1])
    d = (np.einsum("ij,mj->mi", R_X, B[:, :3, 3]) - A[:, :3, 3]).reshape(-1)
    x, _, _ = _lstsq(C, d, rank_rtol)
    return np.asarray(Q @ x)


def orthonormal_complement(u: np.ndarray) -> np.ndarray:
    """Two orthonormal columns spanning the plane orthogonal to ``u``, shape (3, 2)."""
    U, _, _ = np.linalg.svd(np.asarray(u, dtype=float).reshape(3, 1))
    return np.asarray(U[:, 1:])


def _describe_null_vector(v: np.ndarray, x_frame: str) -> dict[str, Any]:
    """Words and vector for one unresolved direction in ``[vec R_X; t_X / L]``."""
    rot, trans = np.linalg.norm(v[:9]), np.linalg.norm(v[9:])
    vec = [float(c) for c in v]
    if rot < 1e-6:
        d = v[9:] / trans
        return {
            "description": f"t_X along [{d[0]:.3f}, {d[1]:.3f}, {d[2]:.3f}] in {x_frame}: "
            "unobservable from motion",
            "vector": vec,
        }
    if trans < 1e-6:
        return {
            "description": "R_X: a family of rotations fits the rotation rows (raw block not a rotation)",
            "vector": vec,
        }
    return {
        "description": "R_X and t_X together: turning X about a common screw axis fits every motion",
        "vector": vec,
    }


def kronecker_from_motions(
    A: np.ndarray,
    B: np.ndarray,
    *,
    translation_basis: np.ndarray | None = None,
    fixed_rotation_rows: np.ndarray | None = None,
    rank_rtol: float = RANK_RTOL,
    x_frame: str = "X's frame",
) -> KroneckerSolution:
    """Solve ``A X = X B`` by vectorisation with unit scaling (docs/solvers.md#unit-scaling).

    Parameters
    ----------
    A, B : ndarray, shape (M, 4, 4)
        Motions (see :func:`handeye_cli.core.motions.relative_motions`), metres.
    translation_basis : ndarray, shape (3, k), optional
        Orthonormal columns spanning the part of ``t_X`` the system solves
        for; 4-DOF data pass the two directions orthogonal to the
        unobservable one (section 4), so that the rotation comes from the
        rank-11 system and ``t_X`` has no component along it.
    fixed_rotation_rows : ndarray, shape (3,), optional
        A unit vector ``u``: the unknowns ``vec(u w^T)`` (the row of ``R_X``
        along ``u``) are held at 0 and the row is recovered by the SO(3)
        projection. 4-DOF data without a change of height pass the vertical
        (section 4: those rows are then fixed by noise alone).
    rank_rtol : float
        Singular values below ``rank_rtol * s_max`` of the scaled system count as zero.
    x_frame : str
        Name of the frame of ``t_X`` (``base`` or ``flange``), for the diagnostics.

    Returns
    -------
    KroneckerSolution
        ``R_X``, ``t_X`` (metres) and diagnostics. A rank-deficient solved
        system (``solved_rank < solved_unknowns``) gives a minimum-norm
        answer that means nothing; callers check the rank.

    Raises
    ------
    UnsolvableError
        When no motion translates.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    L = length_scale(A)
    M, b = _reduced_system(A, B, L)
    Q = np.eye(3) if translation_basis is None else np.asarray(translation_basis, dtype=float)
    if fixed_rotation_rows is None:
        W = np.eye(9)
    else:
        # columns of vec(R) orthogonal to vec(u w^T) = w kron u for every w
        u = np.asarray(fixed_rotation_rows, dtype=float)
        W = np.kron(np.eye(3), orthonormal_complement(u))
    M_sub = np.concatenate([M[:, :9] @ W, M[:, 9:] @ Q], axis=1)
    x, s_sub, Vt_sub = _lstsq(M_sub, b, rank_rtol)
    k = W.shape[1]
    raw_R = (W @ x[:k]).reshape(3, 3, order="F")
    R = se3.project_to_SO3(raw_R)
    t = solve_translation(A, B, R, Q, rank_rtol)

    _, s_full, Vt_full = np.linalg.svd(M, full_matrices=False)
    null_full = Vt_full[s_full <= rank_rtol * s_full[0]]
    weak_sub = s_sub <= rank_rtol * s_sub[0]
    # directions the solved columns leave open, mapped back to [vec R; t / L]
    null_sub = np.concatenate([Vt_sub[weak_sub, :k] @ W.T, Vt_sub[weak_sub, k:] @ Q.T], axis=1)
    degenerate = [_describe_null_vector(v, x_frame) for v in null_sub]
    diagnostics = {
        "raw_orthogonality": float(se3.orthonormality_error(raw_R)),
        "singular_values": [float(v) for v in s_full],
        "rank": int(np.sum(s_full > rank_rtol * s_full[0])),
        "condition_number": float(s_sub[0] / s_sub[-1]) if s_sub[-1] > 0 else float("inf"),
        "solved_rank": int(np.sum(~weak_sub)),
        "solved_unknowns": int(M_sub.shape[1]),
        "null_space": [[float(c) for c in v] for v in null_full],
        "degenerate_directions": degenerate,
        "length_scale_m": L,
    }
    return KroneckerSolution(R=R, t=t, raw_R=raw_R, length_scale_m=L, diagnostics=diagnostics)


def solve_kronecker(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    *,
    pairs: str = "all",
    rank_rtol: float = RANK_RTOL,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Hand-eye calibration by the scaled Kronecker system (docs/solvers.md#kronecker-vectorisation).

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per pose, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    pairs : {"all", "consecutive", "star"}
        Motion pairs (see :func:`handeye_cli.core.motions.pair_indices`).
    rank_rtol : float
        Relative singular-value cut-off on the scaled system.

    Returns
    -------
    X : ndarray, shape (4, 4)
        ``flange_T_cam`` (eye-in-hand) or ``base_T_cam`` (eye-to-hand), metres.
    Y : ndarray, shape (4, 4)
        ``base_T_target`` (eye-in-hand) or ``flange_T_target`` (eye-to-hand),
        averaged over the poses.
    diagnostics : dict
        See :class:`KroneckerSolution`.

    Raises
    ------
    UnsolvableError
        When no motion translates or the system is rank-deficient (rotations
        about parallel axes only).
    """
    configuration = Configuration(configuration)
    A, B, _ = relative_motions(base_T_flange, cam_T_target, configuration, pairs)
    x_frame = "flange" if configuration is Configuration.eye_in_hand else "base"
    sol = kronecker_from_motions(A, B, rank_rtol=rank_rtol, x_frame=x_frame)
    d = sol.diagnostics
    if d["solved_rank"] < d["solved_unknowns"]:
        words = "; ".join(w["description"] for w in d["degenerate_directions"])
        raise UnsolvableError(
            f"Kronecker solve: rank {d['solved_rank']} of {d['solved_unknowns']} ({words}); add rotations "
            "about a second axis, or for a 4-DOF robot give --dof 4 and a height constraint"
        )
    X = se3.make_T(sol.R, sol.t)
    return X, y_from_x(X, base_T_flange, cam_T_target, configuration), sol.diagnostics
