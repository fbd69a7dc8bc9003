"""Robot-world solvers of ``A_i X = Y B_i``: Shah (2013) and Li-Wang-Wu (2010).

Absolute poses, no pair differencing (docs/frames.md#the-two-configurations).
:func:`handeye_cli.core.motions.robot_world_form` gives ``A_i X = Y B_i``
in our names for both configurations. As in OpenCV's
``calibrateRobotWorldHandEye`` (and Shah's paper) the camera pose goes on
the left, so both methods solve the inverted chain

    A'_i X' = Y' B'_i,   A'_i = inv(B_i) = cam_T_target_i,  B'_i = inv(A_i),
    X' = inv(Y),  Y' = inv(X),

which keeps their least-squares residuals (and results on noisy data)
identical to OpenCV's: the linear solves are not invariant to inverting
the chain.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.motions import robot_world_form
from handeye_cli.core.names import Configuration
from handeye_cli.errors import UnsolvableError


def _camera_left_form(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration
) -> tuple[np.ndarray, np.ndarray]:
    A, B = robot_world_form(base_T_flange, cam_T_target, configuration)
    return se3.invert_T(B), se3.invert_T(A)


def _normalise(R: np.ndarray, name: str) -> np.ndarray:
    """OpenCV's ``normalizeRotation``: make ``det > 0`` by the sign of the scale, then project."""
    det = np.linalg.det(R)
    if abs(det) < np.finfo(np.float32).eps:
        raise UnsolvableError(
            f"{name}: rotation estimate is singular (det {det:.1e}); the poses need rotations "
            "about two non-parallel axes"
        )
    return se3.project_to_SO3(np.sign(det) * R)


def shah(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Shah (2013): rotations from the top singular pair of ``sum R_B' kron R_A'``, then translations.

    ``R_A' R_X' = R_Y' R_B'`` gives ``vec R_Y' = (R_B' kron R_A') vec R_X'``;
    the first right and left singular vectors of the summed Kronecker
    matrix are ``vec R_X'`` and ``vec R_Y'`` (column-major). The
    translations follow from ``-R_A' t_X' + t_Y' = t_A' - R_Y' t_B'`` in
    least squares over the poses.

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per pose, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.

    Returns
    -------
    X : ndarray, shape (4, 4)
        ``flange_T_cam`` (eye-in-hand) or ``base_T_cam`` (eye-to-hand), metres.
    Y : ndarray, shape (4, 4)
        ``base_T_target`` (eye-in-hand) or ``flange_T_target`` (eye-to-hand), metres.
    diagnostics : dict
        ``singular_values`` of the 9x9 sum.

    Raises
    ------
    UnsolvableError
        When a rotation estimate is singular (rotations about one axis only).
    """
    Ap, Bp = _camera_left_form(base_T_flange, cam_T_target, configuration)
    n = len(Ap)
    T = np.einsum("nab,npq->apbq", Bp[:, :3, :3], Ap[:, :3, :3]).reshape(9, 9)  # sum R_B' kron R_A'
    U, sv, Vt = np.linalg.svd(T)
    R_Xp = _normalise(Vt[0].reshape(3, 3, order="F"), "shah")
    R_Yp = _normalise(U[:, 0].reshape(3, 3, order="F"), "shah")
    M = np.zeros((n, 3, 6))
    M[:, :, :3] = -Ap[:, :3, :3]
    M[:, :, 3:] = np.eye(3)
    rhs = Ap[:, :3, 3] - np.einsum("ij,nj->ni", R_Yp, Bp[:, :3, 3])
    t = np.linalg.lstsq(M.reshape(-1, 6), rhs.reshape(-1), rcond=None)[0]
    X = se3.invert_T(se3.make_T(R_Yp, t[3:]))
    Y = se3.invert_T(se3.make_T(R_Xp, t[:3]))
    return X, Y, {"n_poses": n, "singular_values": [float(v) for v in sv]}


def li(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Li, Wang and Wu (2010): rotations and translations from one 12N x 24 least squares.

    Row-major ``vec``: ``(R_A' kron I3) vec R_X' - (I3 kron R_B'^T) vec R_Y'
    = 0`` and ``(I3 kron t_B'^T) vec R_Y' - R_A' t_X' + t_Y' = t_A'`` (eq.
    19), both rotation blocks normalised onto SO(3) afterwards and the
    translations kept from the joint solve (as OpenCV does).

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per pose, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.

    Returns
    -------
    X : ndarray, shape (4, 4)
        ``flange_T_cam`` (eye-in-hand) or ``base_T_cam`` (eye-to-hand), metres.
    Y : ndarray, shape (4, 4)
        ``base_T_target`` (eye-in-hand) or ``flange_T_target`` (eye-to-hand), metres.
    diagnostics : dict
        ``raw_orthogonality_X`` and ``raw_orthogonality_Y`` of the raw blocks.

    Raises
    ------
    UnsolvableError
        When a rotation estimate is singular.
    """
    Ap, Bp = _camera_left_form(base_T_flange, cam_T_target, configuration)
    n = len(Ap)
    I3 = np.eye(3)
    M = np.zeros((n, 12, 24))
    # (R kron I3)[3a+p, 3b+q] = R[a, b] d_pq;  (I3 kron R^T)[3a+p, 3b+q] = d_ab R[q, p]
    M[:, :9, :9] = np.einsum("nab,pq->napbq", Ap[:, :3, :3], I3).reshape(n, 9, 9)
    M[:, :9, 9:18] = -np.einsum("ab,nqp->napbq", I3, Bp[:, :3, :3]).reshape(n, 9, 9)
    # (I3 kron t^T)[a, 3b+q] = d_ab t[q]
    M[:, 9:, 9:18] = np.einsum("ab,nq->nabq", I3, Bp[:, :3, 3]).reshape(n, 3, 9)
    M[:, 9:, 18:21] = -Ap[:, :3, :3]
    M[:, 9:, 21:24] = I3
    rhs = np.zeros((n, 12))
    rhs[:, 9:] = Ap[:, :3, 3]
    x = np.linalg.lstsq(M.reshape(-1, 24), rhs.reshape(-1), rcond=None)[0]
    raw_Xp, raw_Yp = x[:9].reshape(3, 3), x[9:18].reshape(3, 3)
    X = se3.invert_T(se3.make_T(_normalise(raw_Yp, "li"), x[21:24]))
    Y = se3.invert_T(se3.make_T(_normalise(raw_Xp, "li"), x[18:21]))
    diag = {
        "n_poses": n,
        "raw_orthogonality_X": float(se3.orthonormality_error(raw_Yp)),
        "raw_orthogonality_Y": float(se3.orthonormality_error(raw_Xp)),
    }
    return X, Y, diag
