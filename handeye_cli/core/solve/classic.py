"""Classic ``A X = X B`` solvers in numpy: Tsai-Lenz, Park-Martin, Horaud, Andreff, Daniilidis.

Each takes ``(base_T_flange, cam_T_target, configuration)``, forms the
motions with :func:`handeye_cli.core.motions.relative_motions` (both
configurations, docs/frames.md#the-two-configurations) and returns ``(X, Y, diagnostics)``.
Each follows the formulation of OpenCV's ``calibrateHandEye`` (OpenCV 5.1
forms every pair ``i < j``, our ``pairs="all"``), so that OpenCV serves as an
independent check. Quaternions are taken with ``w >= 0`` for every rotation
(OpenCV 5.1 flips them the same way in Horaud and Daniilidis). OpenCV's Tsai
instead discards every motion whose ``2 sin(theta / 2)`` lies outside
[0.3, 1.7] (17.3 to 116.4 deg), a guard against that sign ambiguity; our
:func:`tsai` keeps all motions unless ``angle_range_deg`` is given
(``OPENCV_TSAI_ANGLE_RANGE_DEG`` reproduces OpenCV).

These solvers assume rotations about at least two non-parallel axes
(section 6); on 4-DOF data they are not defined (section 4).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.motions import relative_motions, y_from_x
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve.kronecker import solve_translation
from handeye_cli.errors import UnsolvableError

#: The motion angles OpenCV's Tsai keeps: ``0.3 <= 2 sin(theta / 2) <= 1.7``, degrees.
OPENCV_TSAI_ANGLE_RANGE_DEG = (float(np.degrees(2 * np.arcsin(0.15))), float(np.degrees(2 * np.arcsin(0.85))))

_DOC_PARAMS = """
    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per pose, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    pairs : {"all", "consecutive", "star"}
        Motion pairs; ``all`` is what OpenCV uses.

    Returns
    -------
    X : ndarray, shape (4, 4)
        ``flange_T_cam`` (eye-in-hand) or ``base_T_cam`` (eye-to-hand), metres.
    Y : ndarray, shape (4, 4)
        ``base_T_target`` (eye-in-hand) or ``flange_T_target`` (eye-to-hand),
        averaged over the poses.
    diagnostics : dict
        ``n_motions`` and method-specific values (plain Python).
"""


#: Motions turning by more than this (deg, robot or camera) are dropped by the solvers that read a
#: rotation through its quaternion or rotation vector (tsai, park, horaud, daniilidis): near a half turn
#: the sign of the axis is decided by noise, and one flipped motion pulls the answer by degrees
#: (OpenCV filters such pairs since PR #24897). The matrix solvers (kronecker, andreff, shah, li,
#: sylvester) have no such sign and keep them.
HALF_TURN_LIMIT_DEG = 170.0


def _drop_half_turns(A: np.ndarray, B: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray, int]:
    """The motions whose robot and camera rotations both turn by at most ``HALF_TURN_LIMIT_DEG``."""
    limit = np.radians(HALF_TURN_LIMIT_DEG)
    keep = (se3.rotation_angle(A[:, :3, :3]) <= limit) & (se3.rotation_angle(B[:, :3, :3]) <= limit)
    if keep.sum() < 2:
        raise UnsolvableError(
            f"{name}: only {int(keep.sum())} of {len(A)} motions turn by less than {HALF_TURN_LIMIT_DEG:g} deg; "
            "near a half turn the axis sign is ill-posed for this solver: use --solver kronecker, or "
            "--pairs all to form more motions"
        )
    return A[keep], B[keep], int(len(A) - keep.sum())


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternions ``[w, x, y, z]`` with ``w >= 0``, shape (M, 4)."""
    q = se3.quat_xyzw_from_matrix(R)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def _qmult(s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Hamilton product of ``[w, x, y, z]`` quaternions, broadcasting over leading axes."""
    s0, s1, s2, s3 = np.moveaxis(s, -1, 0)
    t0, t1, t2, t3 = np.moveaxis(t, -1, 0)
    return np.stack(
        [
            s0 * t0 - s1 * t1 - s2 * t2 - s3 * t3,
            s0 * t1 + s1 * t0 + s2 * t3 - s3 * t2,
            s0 * t2 - s1 * t3 + s2 * t0 + s3 * t1,
            s0 * t3 + s1 * t2 - s2 * t1 + s3 * t0,
        ],
        axis=-1,
    )


def _rotation_from_wxyz(q: np.ndarray) -> np.ndarray:
    return se3.matrix_from_quat_xyzw(np.concatenate([q[..., 1:], q[..., :1]], axis=-1))


def _finish(
    R: np.ndarray,
    t: np.ndarray,
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    diagnostics: dict[str, Any],
    name: str,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    X = se3.make_T(R, t)
    if not np.all(np.isfinite(X)):
        raise UnsolvableError(
            f"{name}: the solution is not finite; the motions need rotations about two non-parallel axes"
        )
    return X, y_from_x(X, base_T_flange, cam_T_target, configuration), diagnostics


def tsai(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    *,
    pairs: str = "all",
    angle_range_deg: tuple[float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Tsai-Lenz (1989): rotation from modified Rodrigues vectors, then translation.

    With ``p = 2 sin(theta / 2) w`` for each motion, ``skew(p_A + p_B) p' =
    p_B - p_A`` in least squares, ``p_X = 2 p' / sqrt(1 + |p'|^2)``; then
    ``(R_A - I) t_X = R_X t_B - t_A`` (Tsai and Lenz eqs. 12, 14, 15).
    ``angle_range_deg=(lo, hi)`` keeps only motions whose robot and camera
    rotation angles both lie in [lo, hi] degrees, for both steps (OpenCV:
    ``OPENCV_TSAI_ANGLE_RANGE_DEG``).

    Raises
    ------
    UnsolvableError
        When fewer than two motions remain in ``angle_range_deg``.
    """
    A, B, _ = relative_motions(base_T_flange, cam_T_target, configuration, pairs)
    A, B, n_half = _drop_half_turns(A, B, "tsai")
    p_a = 2.0 * _quat_wxyz(A[:, :3, :3])[:, 1:]
    p_b = 2.0 * _quat_wxyz(B[:, :3, :3])[:, 1:]
    if angle_range_deg is not None:
        lo, hi = (2.0 * np.sin(np.radians(a) / 2.0) for a in angle_range_deg)
        na, nb = np.linalg.norm(p_a, axis=-1), np.linalg.norm(p_b, axis=-1)
        keep = (na >= lo) & (nb >= lo) & (na <= hi) & (nb <= hi)
        if keep.sum() < 2:
            raise UnsolvableError(
                f"tsai: only {int(keep.sum())} motions turn by {angle_range_deg[0]:.1f} to "
                f"{angle_range_deg[1]:.1f} deg; at least 2 are needed, with non-parallel axes"
            )
        A, B, p_a, p_b = A[keep], B[keep], p_a[keep], p_b[keep]
    lhs = se3.skew(p_a + p_b).reshape(-1, 3)
    rhs = (p_b - p_a).reshape(-1)
    p_prime = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    p_x = 2.0 * p_prime / np.sqrt(1.0 + p_prime @ p_prime)  # eq. 14
    q = p_x / 2.0
    w = np.sqrt(max(1.0 - q @ q, 0.0))
    R = 2.0 * np.outer(q, q) + 2.0 * w * se3.skew(q) + (1.0 - 2.0 * (q @ q)) * np.eye(3)
    t = solve_translation(A, B, R)
    return _finish(
        R,
        t,
        base_T_flange,
        cam_T_target,
        configuration,
        {"n_motions": len(A), "n_half_turns_dropped": n_half},
        "tsai",
    )


def park(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration, *, pairs: str = "all"
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Park-Martin (1994): ``R_X = (M^T M)^(-1/2) M^T`` with ``M = sum beta alpha^T``.

    ``alpha``, ``beta`` are the rotation vectors of ``R_A``, ``R_B``;
    ``(M^T M)^(-1/2) M^T`` is the orthogonal polar factor of ``M^T``, taken
    by SVD. Translation as in Tsai-Lenz.
    """
    A, B, _ = relative_motions(base_T_flange, cam_T_target, configuration, pairs)
    A, B, n_half = _drop_half_turns(A, B, "park")
    alpha = se3.rotvec_from_matrix(A[:, :3, :3])
    beta = se3.rotvec_from_matrix(B[:, :3, :3])
    M = np.einsum("mi,mj->ij", beta, alpha)
    s = np.linalg.svd(M, compute_uv=False)
    if not s[-1] > 1e-12 * s[0]:
        raise UnsolvableError(
            "park: M^T M is singular (all rotation axes parallel); add a rotation about another axis"
        )
    R = se3.project_to_SO3(M.T)
    t = solve_translation(A, B, R)
    diag = {"n_motions": len(A), "n_half_turns_dropped": n_half, "M_singular_values": [float(v) for v in s]}
    return _finish(R, t, base_T_flange, cam_T_target, configuration, diag, "park")


def horaud(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration, *, pairs: str = "all"
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Horaud-Dornaika (1995): quaternion of ``R_X`` as the smallest eigenvector of a 4x4 sum.

    ``q_A q_X = q_X q_B`` is ``(Q(q_A) - W(q_B)) q_X = 0`` with the left and
    right multiplication matrices of appendix A; ``q_X`` minimises the sum of
    squares. Translation as in Tsai-Lenz.
    """
    A, B, _ = relative_motions(base_T_flange, cam_T_target, configuration, pairs)
    A, B, n_half = _drop_half_turns(A, B, "horaud")
    qa = _quat_wxyz(A[:, :3, :3])
    qb = _quat_wxyz(B[:, :3, :3])
    r0, rx, ry, rz = qa.T
    Q = np.stack(
        [
            np.stack([r0, -rx, -ry, -rz], -1),
            np.stack([rx, r0, -rz, ry], -1),
            np.stack([ry, rz, r0, -rx], -1),
            np.stack([rz, -ry, rx, r0], -1),
        ],
        -2,
    )
    r0, rx, ry, rz = qb.T
    W = np.stack(
        [
            np.stack([r0, -rx, -ry, -rz], -1),
            np.stack([rx, r0, rz, -ry], -1),
            np.stack([ry, -rz, r0, rx], -1),
            np.stack([rz, ry, -rx, r0], -1),
        ],
        -2,
    )
    D = Q - W
    S = np.einsum("mki,mkj->ij", D, D)
    evals, evecs = np.linalg.eigh(S)
    R = _rotation_from_wxyz(evecs[:, 0])
    t = solve_translation(A, B, R)
    diag = {"n_motions": len(A), "n_half_turns_dropped": n_half, "eigenvalues": [float(v) for v in evals]}
    return _finish(R, t, base_T_flange, cam_T_target, configuration, diag, "horaud")


def andreff(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration, *, pairs: str = "all"
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Andreff-Horaud-Espiau (1999) linear form, as OpenCV implements it.

    One non-homogeneous least squares over ``[vec R_X; t_X]`` (row-major
    ``vec``): ``(I9 - R_A kron R_B) vec R_X = 0`` and ``(I3 kron t_B^T) vec
    R_X + (I3 - R_A) t_X = t_A`` (eq. 10), the 3x3 block normalised onto
    SO(3) (eq. 15) and ``t_X`` kept from the joint solve. Unlike
    :func:`handeye_cli.core.solve.kronecker.solve_kronecker` there is no
    length scaling and no translation re-solve, so the result depends on the
    length unit once there is noise.
    """
    A, B, _ = relative_motions(base_T_flange, cam_T_target, configuration, pairs)
    RA, RB, tA, tB = A[:, :3, :3], B[:, :3, :3], A[:, :3, 3], B[:, :3, 3]
    n = len(A)
    I3 = np.eye(3)
    M = np.zeros((n, 12, 12))
    # (R_A kron R_B)[3a+p, 3b+q] = R_A[a, b] R_B[p, q];  (I3 kron t_B^T)[a, 3b+q] = d_ab t_B[q]
    M[:, :9, :9] = np.eye(9) - np.einsum("mab,mpq->mapbq", RA, RB).reshape(n, 9, 9)
    M[:, 9:, :9] = np.einsum("ab,mq->mabq", I3, tB).reshape(n, 3, 9)
    M[:, 9:, 9:] = I3 - RA
    rhs = np.zeros((n, 12))
    rhs[:, 9:] = tA
    x = np.linalg.lstsq(M.reshape(-1, 12), rhs.reshape(-1), rcond=None)[0]
    raw = x[:9].reshape(3, 3)
    det = np.linalg.det(raw)
    if abs(det) < np.finfo(np.float32).eps:
        raise UnsolvableError("andreff: the rotation block is singular; add a rotation about another axis")
    R = se3.project_to_SO3(np.sign(det) * raw)
    diag = {"n_motions": n, "raw_orthogonality": float(se3.orthonormality_error(raw))}
    return _finish(R, x[9:], base_T_flange, cam_T_target, configuration, diag, "andreff")


def daniilidis(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration, *, pairs: str = "all"
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Daniilidis (1999): dual quaternion of X from the 2-dimensional null space of a 6M x 8 system.

    Per motion, with ``a, a'`` (``b, b'``) the vector parts of the real and
    dual quaternion of ``A`` (``B``), the rows ``[a - b, skew(a + b), 0, 0;
    a' - b', skew(a' + b'), a - b, skew(a + b)]`` (eq. 31). The solution
    ``l1 v7 + l2 v8`` of the two smallest right singular vectors is fixed by
    ``q^T q = 1`` and ``q^T q' = 0`` (eqs. 34, 35).
    """
    A, B, _ = relative_motions(base_T_flange, cam_T_target, configuration, pairs)
    A, B, n_half = _drop_half_turns(A, B, "daniilidis")
    n = len(A)

    def dual(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = _quat_wxyz(T[:, :3, :3])
        qt = np.concatenate([np.zeros((len(T), 1)), T[:, :3, 3]], axis=-1)
        return q, 0.5 * _qmult(qt, q)

    qa, qa_d = dual(A)
    qb, qb_d = dual(B)
    a, b, ad, bd = qa[:, 1:], qb[:, 1:], qa_d[:, 1:], qb_d[:, 1:]
    S = np.zeros((n, 6, 8))
    S[:, :3, 0] = a - b
    S[:, :3, 1:4] = se3.skew(a + b)
    S[:, 3:, 0] = ad - bd
    S[:, 3:, 1:4] = se3.skew(ad + bd)
    S[:, 3:, 4] = a - b
    S[:, 3:, 5:8] = se3.skew(a + b)
    _, sv, Vt = np.linalg.svd(S.reshape(-1, 8), full_matrices=False)
    v7, v8 = Vt[6], Vt[7]
    u1, w1, u2, w2 = v7[:4], v7[4:], v8[:4], v8[4:]
    qa_, qb_, qc_ = u1 @ w1, u1 @ w2 + u2 @ w1, u2 @ w2
    disc = qb_**2 - 4.0 * qa_ * qc_
    if not (disc >= 0 and qa_ != 0):
        raise UnsolvableError(
            "daniilidis: no real solution of the dual-quaternion constraint; add rotations about another axis"
        )
    roots = ((-qb_ + np.sqrt(disc)) / (2 * qa_), (-qb_ - np.sqrt(disc)) / (2 * qa_))
    vals = [s * s * (u1 @ u1) + 2 * s * (u1 @ u2) + u2 @ u2 for s in roots]
    k = int(np.argmax(vals))  # eq. 35: the root with the larger value
    lam2 = np.sqrt(1.0 / vals[k])
    dq = roots[k] * lam2 * v7 + lam2 * v8
    q, q_d = dq[:4], dq[4:]
    t = 2.0 * _qmult(q_d, q * np.array([1.0, -1.0, -1.0, -1.0]))[1:]
    R = _rotation_from_wxyz(q)
    diag = {"n_motions": n, "n_half_turns_dropped": n_half, "singular_values": [float(v) for v in sv]}
    return _finish(R, t, base_T_flange, cam_T_target, configuration, diag, "daniilidis")


# One shared Parameters / Returns section instead of five copies.
for _f in (tsai, park, horaud, andreff, daniilidis):
    _f.__doc__ = (_f.__doc__ or "") + _DOC_PARAMS
del _f
