"""Relative motions, the robot-world form and motion checks (docs/frames.md#the-two-configurations).

Pure numpy. Poses come in as stacks ``base_T_flange`` (robot, ``(N, 4, 4)``)
and ``cam_T_target`` (camera, ``(N, 4, 4)``), metres. The paper letters
``A``, ``B``, ``X``, ``Y`` are defined in frame terms where they are built:

* eye-in-hand: ``X = flange_T_cam``, ``Y = base_T_target``, ``P_i X C_i = Y``;
* eye-to-hand: ``X = base_T_cam``, ``Y = flange_T_target``, ``P_i Y = X C_i``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.names import Configuration
from handeye_cli.errors import InputError

PairMode = Literal["all", "consecutive", "star"]
PAIR_MODES: tuple[str, ...] = ("all", "consecutive", "star")

#: Relative rotations smaller than this carry no usable axis (rad).
MIN_AXIS_ANGLE_RAD = np.radians(0.5)
#: Screw pairs within this of a half turn compare the slide by magnitude only (rad).
HALF_TURN_TOL_RAD = np.radians(1.0)


def pair_indices(n_poses: int, pairs: str = "all") -> np.ndarray:
    """Index pairs ``(i, j)`` of the motions formed from ``n_poses`` poses.

    Parameters
    ----------
    n_poses : int
        Number of poses.
    pairs : {"all", "consecutive", "star"}
        ``all``: every ``i < j`` in the order OpenCV's ``calibrateHandEye``
        uses (``i`` outer, ``j`` inner; measured on OpenCV 5.1); ``consecutive``:
        ``(i, i + 1)``; ``star``: ``(0, j)`` for every ``j >= 1``.

    Returns
    -------
    ndarray, shape (M, 2), int
        Rows ``(i, j)``.

    Raises
    ------
    InputError
        On an unknown ``pairs`` mode.
    """
    if pairs == "all":
        i, j = np.triu_indices(n_poses, k=1)
    elif pairs == "consecutive":
        i = np.arange(n_poses - 1)
        j = i + 1
    elif pairs == "star":
        j = np.arange(1, n_poses)
        i = np.zeros_like(j)
    else:
        raise InputError(f"pairs: expected one of {', '.join(PAIR_MODES)}, got {pairs!r}")
    return np.stack([i, j], axis=-1).astype(int)


def relative_motions(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    pairs: str | np.ndarray = "all",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Relative motions ``A, B`` with ``A X = X B`` (docs/frames.md#the-two-configurations).

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per pose, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    pairs : {"all", "consecutive", "star"} or ndarray, shape (M, 2), int
        Which pose pairs to difference (see :func:`pair_indices`), or the ``(i, j)`` rows themselves.

    Returns
    -------
    A : ndarray, shape (M, 4, 4)
        Robot motion: eye-in-hand ``inv(P_j) P_i`` (``flange_j_T_flange_i``),
        eye-to-hand ``P_j inv(P_i)`` (a motion expressed in base).
    B : ndarray, shape (M, 4, 4)
        Camera motion ``C_j inv(C_i)`` (``cam_j_T_cam_i`` for eye-in-hand, a
        motion of the target seen in the camera for eye-to-hand).
    index_pairs : ndarray, shape (M, 2), int
        The ``(i, j)`` of each motion.
    """
    P = np.asarray(base_T_flange, dtype=float)
    C = np.asarray(cam_T_target, dtype=float)
    idx = pair_indices(P.shape[0], pairs) if isinstance(pairs, str) else np.asarray(pairs, dtype=int)
    i, j = idx[:, 0], idx[:, 1]
    if Configuration(configuration) is Configuration.eye_in_hand:
        A = se3.invert_T(P[j]) @ P[i]
    else:
        A = P[j] @ se3.invert_T(P[i])
    B = C[j] @ se3.invert_T(C[i])
    return A, B, idx


def robot_world_form(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration
) -> tuple[np.ndarray, np.ndarray]:
    """Absolute-pose form ``A_i X = Y B_i`` (docs/frames.md#the-two-configurations).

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
    A : ndarray, shape (N, 4, 4)
        Eye-in-hand ``P_i`` (``base_T_flange``); eye-to-hand ``inv(P_i)`` (``flange_T_base``).
    B : ndarray, shape (N, 4, 4)
        ``inv(C_i)`` (``target_T_cam``) in both configurations.
    """
    P = np.asarray(base_T_flange, dtype=float)
    B = se3.invert_T(np.asarray(cam_T_target, dtype=float))
    if Configuration(configuration) is Configuration.eye_in_hand:
        return P.copy(), B
    return se3.invert_T(P), B


def y_from_x(
    X: np.ndarray, base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration
) -> np.ndarray:
    """Average ``Y`` over the poses given ``X`` (chordal mean on SO(3), mean translation).

    Parameters
    ----------
    X : ndarray, shape (4, 4)
        ``flange_T_cam`` (eye-in-hand) or ``base_T_cam`` (eye-to-hand), metres.
    base_T_flange, cam_T_target : ndarray, shape (N, 4, 4)
        The poses, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.

    Returns
    -------
    ndarray, shape (4, 4)
        ``base_T_target`` (eye-in-hand: mean of ``P_i X C_i``) or
        ``flange_T_target`` (eye-to-hand: mean of ``inv(P_i) X C_i``).
    """
    P = np.asarray(base_T_flange, dtype=float)
    C = np.asarray(cam_T_target, dtype=float)
    if Configuration(configuration) is Configuration.eye_in_hand:
        Y_i = P @ X @ C
    else:
        Y_i = se3.invert_T(P) @ X @ C
    return se3.make_T(se3.average_rotations(Y_i[:, :3, :3]), Y_i[:, :3, 3].mean(axis=0))


@dataclass(frozen=True)
class AxisSpread:
    """How close the robot rotations come to sharing one axis (docs/four-dof.md#one-vertical-axis).

    Attributes
    ----------
    axis_in_base : ndarray, shape (3,)
        Common rotation axis in base, unit, sign chosen with ``z >= 0``.
    spread_deg : float
        Angle-weighted RMS deviation of the rotation axes from ``axis_in_base``,
        degrees: ``atan(rms |r_perp| / rms |r_par|)`` over rotation vectors ``r``.
    max_deviation_deg : float
        Largest single-pose axis deviation (poses rotated by at least 0.5 deg), degrees.
    max_rotation_deg : float
        Largest rotation of a pose away from the mean orientation, degrees.
    axis_tilt_deg : float
        Angle between ``axis_in_base`` and base z, degrees.
    flange_z : str
        ``"up"``, ``"down"`` or ``"tilted"``: the flange z axis against base z,
        averaged over the poses (``R_P = Rz(phi) R0`` with ``R0 e_z = +/- e_z``).
    flange_z_in_base_z : float
        Mean of ``(R_P e_z)_z``, the base-z component of the flange z axis.
    """

    axis_in_base: np.ndarray
    spread_deg: float
    max_deviation_deg: float
    max_rotation_deg: float
    axis_tilt_deg: float
    flange_z: str
    flange_z_in_base_z: float


def rotation_axis_spread(base_T_flange: np.ndarray) -> AxisSpread:
    """Measure whether all robot rotations share one axis (docs/four-dof.md#one-vertical-axis).

    Rotations sharing an axis ``a`` in base, ``R_P = Rot(a, phi) R0``, differ
    from their chordal mean by rotations about ``a`` alone; the principal
    direction of those rotation vectors is the common axis and the energy
    outside it is the spread. The same family has a common axis in the flange
    frame too (``R0^T a``), so one test serves both configurations.

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose, metres.

    Returns
    -------
    AxisSpread
        Axis (in base), spread and flange orientation.
    """
    R = np.asarray(base_T_flange, dtype=float)[:, :3, :3]
    R_mean = se3.average_rotations(R)
    r = se3.rotvec_from_matrix(R @ R_mean.T)  # rotations about the common axis, expressed in base
    S = np.einsum("ni,nj->ij", r, r)
    _, V = np.linalg.eigh(S)
    axis = V[:, -1] if V[2, -1] >= 0 else -V[:, -1]
    par = r @ axis
    perp = np.linalg.norm(r - par[:, None] * axis, axis=-1)
    angle = np.linalg.norm(r, axis=-1)
    spread = float(np.degrees(np.arctan2(np.sqrt(np.mean(perp**2)), np.sqrt(np.mean(par**2)))))
    big = angle >= MIN_AXIS_ANGLE_RAD
    max_dev = float(np.degrees(np.max(np.arctan2(perp[big], np.abs(par[big]))))) if np.any(big) else 0.0
    flange_zz = float(np.mean(R[:, 2, 2]))
    cos_tol = np.cos(np.radians(5.0))
    flange_z = "up" if flange_zz >= cos_tol else "down" if flange_zz <= -cos_tol else "tilted"
    return AxisSpread(
        axis_in_base=axis,
        spread_deg=spread,
        max_deviation_deg=max_dev,
        max_rotation_deg=float(np.degrees(angle.max(initial=0.0))),
        axis_tilt_deg=float(np.degrees(np.arccos(np.clip(axis[2], -1.0, 1.0)))),
        flange_z=flange_z,
        flange_z_in_base_z=flange_zz,
    )


@dataclass(frozen=True)
class ScrewInvariants:
    """Per-motion screw invariants of ``A = X B X^-1`` (docs/invariants-and-conventions.md).

    Attributes
    ----------
    angle_a_rad, angle_b_rad : ndarray, shape (M,)
        Rotation angles of ``A`` and ``B``, radians in [0, pi].
    angle_diff_rad : ndarray, shape (M,)
        ``angle_a - angle_b``, radians; 0 for a consistent pair whatever X is.
    pitch_a_m, pitch_b_m : ndarray, shape (M,)
        Translation along the screw axis ``w . t`` (``w`` the unit axis), metres;
        magnitudes near a half turn, where the axis sign is arbitrary.
    pitch_diff_m : ndarray, shape (M,)
        ``pitch_a - pitch_b``, metres; 0 for a consistent pair.
    translation_norm_diff_m : ndarray, shape (M,)
        ``|t_A| - |t_B|``, metres; bounded by ``chord * |t_X|`` for a consistent pair.
    chord : ndarray, shape (M,)
        ``2 sin(angle_a / 2)``: the factor by which ``|t_X|`` loosens the norm test.
    has_axis : ndarray, shape (M,), bool
        Whether the rotation is large enough (>= 0.5 deg) for its axis to mean something.
    near_half_turn : ndarray, shape (M,), bool
        Within 1 deg of a half turn: pitches compared by magnitude.
    """

    angle_a_rad: np.ndarray
    angle_b_rad: np.ndarray
    angle_diff_rad: np.ndarray
    pitch_a_m: np.ndarray
    pitch_b_m: np.ndarray
    pitch_diff_m: np.ndarray
    translation_norm_diff_m: np.ndarray
    chord: np.ndarray
    has_axis: np.ndarray
    near_half_turn: np.ndarray


def screw_invariants(A: np.ndarray, B: np.ndarray) -> ScrewInvariants:
    """Angle and pitch of each motion pair, without solving (docs/invariants-and-conventions.md).

    Parameters
    ----------
    A : ndarray, shape (M, 4, 4)
        Robot motions from :func:`relative_motions`, metres.
    B : ndarray, shape (M, 4, 4)
        Camera motions from :func:`relative_motions`, metres.

    Returns
    -------
    ScrewInvariants
        Per-motion angle and pitch differences (radians, metres).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    ra = se3.rotvec_from_matrix(A[:, :3, :3])
    rb = se3.rotvec_from_matrix(B[:, :3, :3])
    ang_a = np.linalg.norm(ra, axis=-1)
    ang_b = np.linalg.norm(rb, axis=-1)
    wa = ra / np.where(ang_a > 0, ang_a, 1.0)[:, None]
    wb = rb / np.where(ang_b > 0, ang_b, 1.0)[:, None]
    pa = np.einsum("mi,mi->m", wa, A[:, :3, 3])
    pb = np.einsum("mi,mi->m", wb, B[:, :3, 3])
    half = np.maximum(ang_a, ang_b) > np.pi - HALF_TURN_TOL_RAD
    pa = np.where(half, np.abs(pa), pa)
    pb = np.where(half, np.abs(pb), pb)
    return ScrewInvariants(
        angle_a_rad=ang_a,
        angle_b_rad=ang_b,
        angle_diff_rad=ang_a - ang_b,
        pitch_a_m=pa,
        pitch_b_m=pb,
        pitch_diff_m=pa - pb,
        translation_norm_diff_m=np.linalg.norm(A[:, :3, 3], axis=-1) - np.linalg.norm(B[:, :3, 3], axis=-1),
        chord=2.0 * np.sin(ang_a / 2.0),
        has_axis=np.minimum(ang_a, ang_b) >= MIN_AXIS_ANGLE_RAD,
        near_half_turn=half,
    )


def check_pose_pairs(base_T_flange: np.ndarray, cam_T_target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validated copies of the two stacks: shapes ``(N, 4, 4)``, equal counts, rigid transforms.

    Raises
    ------
    InputError
        Naming the stack and, for a bad transform, its index.
    """
    P = np.asarray(base_T_flange, dtype=float)
    C = np.asarray(cam_T_target, dtype=float)
    for name, T in (("base_T_flange", P), ("cam_T_target", C)):
        if T.ndim != 3 or T.shape[1:] != (4, 4):
            raise InputError(f"{name}: expected shape (N, 4, 4), got {T.shape}")
    if P.shape[0] != C.shape[0]:
        raise InputError(
            f"base_T_flange has {P.shape[0]} poses but cam_T_target has {C.shape[0]}; pair them one to one"
        )
    return se3.check_se3(P, "base_T_flange"), se3.check_se3(C, "cam_T_target")
