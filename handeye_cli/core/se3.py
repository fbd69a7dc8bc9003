"""SE(3) and SO(3) helpers (docs/frames.md).

`a_T_b` maps a point in frame b into frame a: ``p_in_a = a_T_b @ p_in_b``.
Every function accepts a single transform or a stack (shape ``(..., 4, 4)``
or ``(..., 3, 3)``) and keeps the leading shape. Metres and radians.
Quaternions are ``[x, y, z, w]`` (ROS / Foxglove / scipy order).
Pure numpy: no SciPy, no OpenCV, so the CLI imports this cheaply.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from handeye_cli.errors import InputError

#: Rotations closer than this to orthonormal are re-orthonormalised quietly.
ORTHO_QUIET_TOL = 1e-6
#: Rotations further than this from orthonormal are refused.
ORTHO_REFUSE_TOL = 1e-3


def make_T(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Build transforms from rotations ``(..., 3, 3)`` and translations ``(..., 3)``, metres."""
    R = np.asarray(R, dtype=float)
    t = np.asarray(t, dtype=float)
    shape = np.broadcast_shapes(R.shape[:-2], t.shape[:-1])
    T = np.zeros(shape + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def invert_T(a_T_b: np.ndarray) -> np.ndarray:
    """Return ``b_T_a`` for a rigid transform (or stack) ``a_T_b``."""
    a_T_b = np.asarray(a_T_b, dtype=float)
    R = a_T_b[..., :3, :3]
    t = a_T_b[..., :3, 3]
    Rt = np.swapaxes(R, -1, -2)
    return make_T(Rt, -np.einsum("...ij,...j->...i", Rt, t))


def compose(*transforms: np.ndarray) -> np.ndarray:
    """Compose left to right: ``compose(a_T_b, b_T_c) == a_T_c``."""
    if not transforms:
        raise ValueError("compose needs at least one transform")
    out = np.asarray(transforms[0], dtype=float)
    for T in transforms[1:]:
        out = out @ np.asarray(T, dtype=float)
    return out


def apply_T(a_T_b: np.ndarray, points_in_b: np.ndarray) -> np.ndarray:
    """Map points ``(..., N, 3)`` in frame b into frame a."""
    a_T_b = np.asarray(a_T_b, dtype=float)
    p = np.asarray(points_in_b, dtype=float)
    result: np.ndarray = p @ np.swapaxes(a_T_b[..., :3, :3], -1, -2) + a_T_b[..., None, :3, 3]
    return result


def orthonormality_error(R: np.ndarray) -> np.ndarray:
    """``|R^T R - I|_F`` per rotation (docs/errors.md#orthogonality-of-a-raw-rotation)."""
    R = np.asarray(R, dtype=float)
    eye = np.eye(3)
    result: np.ndarray = np.linalg.norm(np.swapaxes(R, -1, -2) @ R - eye, axis=(-2, -1))
    return result


def project_to_SO3(M: np.ndarray) -> np.ndarray:
    """Nearest rotation in the Frobenius norm: ``U diag(1, 1, det(U V^T)) V^T``."""
    U, _, Vt = np.linalg.svd(np.asarray(M, dtype=float))
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    D = np.zeros(U.shape[:-2] + (3,))
    D[..., 0] = 1.0
    D[..., 1] = 1.0
    D[..., 2] = d
    result: np.ndarray = (U * D[..., None, :]) @ Vt
    return result


def check_rotation(R: np.ndarray, name: str = "R") -> np.ndarray:
    """Validate rotations; re-orthonormalise tiny errors, refuse large ones.

    Raises
    ------
    InputError
        On a wrong shape, non-finite values, ``|R^T R - I|_F > 1e-3`` or a
        reflection; the message names the offending index.
    """
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise InputError(f"{name}: expected shape (3, 3), got {R.shape[-2:]}")
    flat = R.reshape(-1, 3, 3)
    # vectorised checks (100,000 poses in milliseconds); the first offender is named
    finite = np.all(np.isfinite(flat), axis=(-2, -1))
    err_flat = np.where(finite, orthonormality_error(np.where(finite[:, None, None], flat, 0.0)), np.inf)
    safe = np.where(finite[:, None, None], flat, np.eye(3))
    # its sign only (a reflection has det -1): the triple product, without an LU factorisation per pose
    det = np.einsum("ni,ni->n", safe[:, 0], np.cross(safe[:, 1], safe[:, 2]))
    bad = ~finite | (err_flat > ORTHO_REFUSE_TOL) | (det < 0)
    if np.any(bad):
        i = int(np.argmax(bad))
        where = f"{name}[{i}]" if R.ndim > 2 else name
        if not finite[i]:
            raise InputError(f"{where}: rotation has non-finite values")
        if err_flat[i] > ORTHO_REFUSE_TOL:
            raise InputError(
                f"{where}: rotation not orthonormal (|R^T R - I| = {err_flat[i]:.1e}); angles in degrees?"
            )
        raise InputError(f"{where}: rotation is a reflection (det < 0)")
    err_all = err_flat.reshape(R.shape[:-2])  # every rotation finite here: the errors computed above
    if np.all(err_all <= 1e-12):
        return R.copy()
    return np.where((err_all > 0)[..., None, None], project_to_SO3(R), R)


def check_se3(T: np.ndarray, name: str = "T") -> np.ndarray:
    """Validate rigid transforms ``(..., 4, 4)``; return a cleaned copy.

    Raises
    ------
    InputError
        Wrong shape, non-finite values, a bad last row or a rotation that is
        not orthonormal (see :func:`check_rotation`).
    """
    T = np.asarray(T, dtype=float)
    if T.shape[-2:] != (4, 4):
        raise InputError(f"{name}: expected shape (4, 4), got {T.shape[-2:]}")
    flat = T.reshape(-1, 4, 4)
    finite = np.all(np.isfinite(flat), axis=(-2, -1))
    last_row_ok = np.all(np.isclose(flat[:, 3], [0.0, 0.0, 0.0, 1.0], atol=1e-9), axis=-1)
    if not np.all(finite & last_row_ok):
        i = int(np.argmax(~(finite & last_row_ok)))
        where = f"{name}[{i}]" if T.ndim > 2 else name
        if not finite[i]:
            raise InputError(f"{where}: transform has non-finite values (NaN or inf)")
        raise InputError(f"{where}: last row must be [0, 0, 0, 1], got {flat[i, 3].tolist()}")
    return make_T(check_rotation(T[..., :3, :3], name), T[..., :3, 3])


# --- elementary rotations -------------------------------------------------


def Rx(angle_rad: float | np.ndarray) -> np.ndarray:
    """Rotation about x by ``angle_rad``."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def Ry(angle_rad: float | np.ndarray) -> np.ndarray:
    """Rotation about y by ``angle_rad``."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def Rz(angle_rad: float | np.ndarray) -> np.ndarray:
    """Rotation about z by ``angle_rad``."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


_AXIS_FN = {"x": Rx, "y": Ry, "z": Rz}


def matrix_from_euler(angles_rad: np.ndarray, seq: str) -> np.ndarray:
    """Rotation from Euler angles.

    ``seq`` follows SciPy: lower case is extrinsic (fixed axes), upper case
    intrinsic (moving axes). ``"ZYX"`` intrinsic equals ``"xyz"`` extrinsic
    with the angles reversed: KUKA's A, B, C is ``matrix_from_euler([A, B, C], "ZYX")``,
    ``R = Rz(A) Ry(B) Rx(C)``.
    """
    angles = np.asarray(angles_rad, dtype=float)
    if len(seq) != 3 or not (seq.islower() or seq.isupper()) or set(seq.lower()) - set("xyz"):
        raise InputError(f"Euler sequence {seq!r}: expected three of x, y, z, all lower or all upper case")
    if angles.shape[-1] != 3:
        raise InputError(f"Euler angles: expected 3 per pose, got {angles.shape[-1]}")
    mats = [_AXIS_FN[a.lower()](angles[..., k]) for k, a in enumerate(seq)]
    if seq.isupper():  # intrinsic: R = R1 R2 R3
        result: np.ndarray = mats[0] @ mats[1] @ mats[2]
        return result
    result = mats[2] @ mats[1] @ mats[0]  # extrinsic: R = R3 R2 R1
    return result


def euler_from_matrix(R: np.ndarray, seq: str) -> np.ndarray:
    """Euler angles (radians, ``(..., 3)``) of rotations: the inverse of :func:`matrix_from_euler`.

    SciPy's ranges and method (Bernardes & Viollet 2022, through the quaternion, so it keeps its
    digits near gimbal lock): first and third angle in [-pi, pi], the second in [-pi/2, pi/2]
    (Tait-Bryan, e.g. ``"ZYX"``) or [0, pi] (proper Euler, e.g. ``"ZYZ"``). At gimbal lock (the
    second angle within 1e-10 rad of its limit) the last angle of ``seq`` is 0 and the first
    carries the whole turn.
    """
    matrix_from_euler(np.zeros(3), seq)  # validates the sequence, with its message
    if seq[0] == seq[1] or seq[1] == seq[2]:
        raise InputError(f"Euler sequence {seq!r}: consecutive axes must differ to be read back")
    extrinsic = seq.islower()
    axes = ["xyz".index(a) for a in seq.lower()]
    i, j, k = axes if extrinsic else axes[::-1]
    proper = i == k
    if proper:
        k = 3 - i - j
    sign = (i - j) * (j - k) * (k - i) // 2  # of the permutation (i, j, k)
    q = quat_xyzw_from_matrix(R)
    qi, qj, qk, w = q[..., i], q[..., j], q[..., k], q[..., 3]
    if proper:
        a, b, c, d = w, qi, qj, qk * sign
    else:
        a, b, c, d = w - qj, qi + qk * sign, qj + w, qk * sign - qi
    middle = 2.0 * np.arctan2(np.hypot(c, d), np.hypot(a, b))
    half_sum, half_diff = np.arctan2(b, a), np.arctan2(d, c)
    at_zero = np.abs(middle) <= 1e-10
    locked = at_zero | (np.abs(middle - np.pi) <= 1e-10)
    at_lock = np.where(at_zero, 2.0 * half_sum, 2.0 * half_diff * (-1.0 if extrinsic else 1.0))
    first = np.where(locked, at_lock if extrinsic else 0.0, half_sum - half_diff)
    third = np.where(locked, 0.0 if extrinsic else at_lock, half_sum + half_diff)
    if not proper:
        third = third * sign
        middle = middle - np.pi / 2
    first, third = ((v + np.pi) % (2.0 * np.pi) - np.pi for v in (first, third))  # the middle is in range
    return np.stack([first, middle, third] if extrinsic else [third, middle, first], -1)


# --- rotation vectors (axis-angle) ------------------------------------------


def _skew(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))  # filled in place: no stack of nine arrays per call
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


skew = _skew


def matrix_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """Rodrigues: rotation of ``|v|`` radians about ``v / |v|``."""
    v = np.asarray(rotvec, dtype=float)
    theta = np.linalg.norm(v, axis=-1)[..., None, None]
    K = _skew(v)
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    result: np.ndarray = np.eye(3) + a * K + b * (K @ K)
    return result


def rotvec_from_matrix(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, angle in [0, pi]) of rotations ``(..., 3, 3)``.

    Goes through the quaternion, so it stays accurate near 0 and near a half
    turn (an arccos of the trace floors near 4e-8 rad; docs/errors.md#rotation-error).
    """
    q = quat_xyzw_from_matrix(R)
    return rotvec_from_quat_xyzw(q)


def rotvec_from_quat_xyzw(q: np.ndarray) -> np.ndarray:
    """Rotation vector from unit quaternions ``[x, y, z, w]``."""
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., 3:4] < 0, -q, q)
    s = np.linalg.norm(q[..., :3], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 3])
    small = s < 1e-12
    # near identity angle / s -> 2 / w; evaluate each branch only where it is safe
    w_small = np.where(small, q[..., 3], 1.0)
    scale = np.where(small, 2.0 / w_small, angle / np.where(small, 1.0, s))
    return q[..., :3] * scale[..., None]


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """Rotation angle in radians, in [0, pi]."""
    result: np.ndarray = np.linalg.norm(rotvec_from_matrix(R), axis=-1)
    return result


def rotation_distance(R1: np.ndarray, R2: np.ndarray) -> np.ndarray:
    """Angle of ``R1^T R2``, radians (docs/errors.md#rotation-error)."""
    R1 = np.asarray(R1, dtype=float)
    R2 = np.asarray(R2, dtype=float)
    return rotation_angle(np.swapaxes(R1, -1, -2) @ R2)


def translation_distance(T1: np.ndarray, T2: np.ndarray) -> np.ndarray:
    """``|t1 - t2|`` in metres."""
    result: np.ndarray = np.linalg.norm(np.asarray(T1)[..., :3, 3] - np.asarray(T2)[..., :3, 3], axis=-1)
    return result


# --- quaternions ------------------------------------------------------------


def matrix_from_quat_xyzw(q: np.ndarray) -> np.ndarray:
    """Rotation matrices from quaternions ``[x, y, z, w]`` (normalised first).

    Raises
    ------
    InputError
        On a zero or non-finite quaternion.
    """
    q = np.asarray(q, dtype=float)
    if q.shape == (4,):  # one pose (readers decode poses one by one): plain floats, ten times faster
        return _matrix_from_one_quat(*q.tolist())
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if not np.all(np.isfinite(q)) or np.any(n < 1e-12):
        raise InputError("quaternion is zero or not finite")
    x, y, z, w = np.moveaxis(q / n, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def _matrix_from_one_quat(x: float, y: float, z: float, w: float) -> np.ndarray:
    """:func:`matrix_from_quat_xyzw` of one quaternion, the same arithmetic on Python floats."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not (math.isfinite(n) and n >= 1e-12):  # NaN or inf in any component makes n non-finite
        raise InputError("quaternion is zero or not finite")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _quat_from_one_matrix(R: list[Any]) -> np.ndarray:
    """:func:`quat_xyzw_from_matrix` of one rotation (nested lists), the same arithmetic on Python floats."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    tr = r00 + r11 + r22
    cand = [r00, r11, r22, tr]
    k = cand.index(max(cand))  # the first largest, as argmax
    if k == 3:
        s = math.sqrt(1.0 + tr) * 2.0
        q = [(r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, s / 4]
    else:
        i, j, l = k, (k + 1) % 3, (k + 2) % 3
        s = math.sqrt(1.0 + R[i][i] - R[j][j] - R[l][l]) * 2.0
        q = [0.0] * 4
        q[i] = s / 4
        q[j] = (R[j][i] + R[i][j]) / s
        q[l] = (R[l][i] + R[i][l]) / s
        q[3] = (R[l][j] - R[j][l]) / s
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    q = [v / n for v in q]
    return np.array([-v for v in q] if q[3] < 0 else q)


def quat_xyzw_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternions ``[x, y, z, w]`` with ``w >= 0`` (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    if R.shape == (3, 3):  # one pose (writers encode poses one by one)
        rows = R.tolist()
        if math.isfinite(sum(rows[0]) + sum(rows[1]) + sum(rows[2])):  # else as numpy treats NaN
            return _quat_from_one_matrix(rows)
    flat = R.reshape(-1, 3, 3)
    tr = np.trace(flat, axis1=-2, axis2=-1)
    diag = np.stack([flat[:, 0, 0], flat[:, 1, 1], flat[:, 2, 2]], -1)
    # choose the largest of w, x, y, z for numerical stability
    cand = np.concatenate([diag, tr[:, None]], -1)
    k = np.argmax(cand, axis=-1)
    q = np.empty((flat.shape[0], 4))
    for idx in range(4):
        m = k == idx
        if not np.any(m):
            continue
        Rm = flat[m]
        if idx == 3:
            s = np.sqrt(1.0 + tr[m]) * 2.0
            q[m] = np.stack(
                [
                    (Rm[:, 2, 1] - Rm[:, 1, 2]) / s,
                    (Rm[:, 0, 2] - Rm[:, 2, 0]) / s,
                    (Rm[:, 1, 0] - Rm[:, 0, 1]) / s,
                    s / 4,
                ],
                -1,
            )
        else:
            i, j, l = idx, (idx + 1) % 3, (idx + 2) % 3
            s = np.sqrt(1.0 + Rm[:, i, i] - Rm[:, j, j] - Rm[:, l, l]) * 2.0
            qq = np.empty((Rm.shape[0], 4))
            qq[:, i] = s / 4
            qq[:, j] = (Rm[:, j, i] + Rm[:, i, j]) / s
            qq[:, l] = (Rm[:, l, i] + Rm[:, i, l]) / s
            qq[:, 3] = (Rm[:, l, j] - Rm[:, j, l]) / s
            q[m] = qq
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[:, 3:4] < 0, -q, q)
    return q.reshape(R.shape[:-2] + (4,))


def quat_xyzw_from_wxyz(q_wxyz: np.ndarray) -> np.ndarray:
    """Reorder w-first quaternions (ABB, Eigen, COLMAP) to ``[x, y, z, w]``."""
    q = np.asarray(q_wxyz, dtype=float)
    return np.concatenate([q[..., 1:], q[..., :1]], -1)


# --- averaging and interpolation ----------------------------------------------


def average_rotations(R: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Chordal L2 mean on SO(3) of rotations ``(N, 3, 3)``: the projected weighted sum."""
    R = np.asarray(R, dtype=float)
    w = np.ones(R.shape[0]) if weights is None else np.asarray(weights, dtype=float)
    return project_to_SO3(np.einsum("n,nij->ij", w, R))


def slerp(R0: np.ndarray, R1: np.ndarray, s: float | np.ndarray) -> np.ndarray:
    """Geodesic interpolation ``R0 exp(s log(R0^T R1))``; ``s`` in [0, 1] (broadcasts)."""
    R0 = np.asarray(R0, dtype=float)
    rel = rotvec_from_matrix(np.swapaxes(R0, -1, -2) @ np.asarray(R1, dtype=float))
    s = np.asarray(s, dtype=float)[..., None]
    result: np.ndarray = R0 @ matrix_from_rotvec(rel * s)
    return result


def interpolate_T(T0: np.ndarray, T1: np.ndarray, s: float | np.ndarray) -> np.ndarray:
    """SLERP the rotation, linearly interpolate the translation."""
    T0 = np.asarray(T0, dtype=float)
    T1 = np.asarray(T1, dtype=float)
    sv = np.asarray(s, dtype=float)
    t = T0[..., :3, 3] + sv[..., None] * (T1[..., :3, 3] - T0[..., :3, 3])
    return make_T(slerp(T0[..., :3, :3], T1[..., :3, :3], sv), t)


def random_rotation(rng: np.random.Generator, size: int | None = None) -> np.ndarray:
    """Uniform random rotation(s) from a seeded generator."""
    shape = () if size is None else (size,)
    q = rng.normal(size=shape + (4,))
    return matrix_from_quat_xyzw(q)


# --- small-motion parametrisation (for refinement) ---------------------------


def exp_se3(xi: np.ndarray) -> np.ndarray:
    """Transform from ``[rotvec (rad), translation (m)]`` (decoupled, not the screw exponential)."""
    xi = np.asarray(xi, dtype=float)
    return make_T(matrix_from_rotvec(xi[..., :3]), xi[..., 3:])


def log_se3(T: np.ndarray) -> np.ndarray:
    """Inverse of :func:`exp_se3`: ``[rotvec, translation]``."""
    T = np.asarray(T, dtype=float)
    return np.concatenate([rotvec_from_matrix(T[..., :3, :3]), T[..., :3, 3]], -1)
