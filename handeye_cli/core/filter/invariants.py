"""Screw invariants per motion pair: checking a motion without solving (docs/invariants-and-conventions.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core.filter._common import DEFAULT_ANGLE_TOL_DEG, DEFAULT_PITCH_TOL_MM, _motions
from handeye_cli.core.motions import check_pose_pairs, screw_invariants
from handeye_cli.core.names import Configuration


@dataclass(frozen=True, eq=False)
class PairConsistency:
    """Screw-invariant checks of motion pairs ``A = X B X^-1`` (docs/invariants-and-conventions.md).

    Attributes
    ----------
    index_pairs : ndarray, shape (M, 2), int
        Frames ``(i, j)`` of each motion.
    angle_robot_deg, angle_camera_deg : ndarray, shape (M,)
        Rotation angles of the robot motion ``A`` and the camera motion ``B``, degrees in [0, 180].
    angle_diff_deg : ndarray, shape (M,)
        ``angle_camera - angle_robot``, degrees; 0 for a consistent pair whatever X is.
    angle_tol_deg : float
        Tolerance on ``|angle_diff_deg|``, degrees.
    pitch_robot_mm, pitch_camera_mm : ndarray, shape (M,)
        Translation along the screw axis ``w . t``, millimetres (magnitudes near a half turn).
    pitch_diff_mm : ndarray, shape (M,)
        ``pitch_camera - pitch_robot``, millimetres; NaN where a rotation is too small (< 0.5 deg)
        for its axis to mean anything.
    pitch_tol_mm : ndarray, shape (M,)
        Tolerance on ``|pitch_diff_mm|``: the given pitch tolerance plus the pitch an axis error of
        ``angle_tol / (2 sin(theta / 2))`` produces over ``|t|`` (the axis of a rotation by theta,
        perturbed by delta, turns by about ``delta / (2 sin(theta / 2))``); NaN where unchecked.
    translation_norm_diff_mm : ndarray, shape (M,)
        ``|t_B| - |t_A|``, millimetres.
    translation_norm_tol_mm : ndarray, shape (M,)
        Tolerance on it: the pitch tolerance plus ``(2 sin(theta / 2) + angle_tol) * lever_arm``
        (section 5: ``|t_A| - |t_B|`` is bounded by ``2 sin(theta / 2) |t_X|``); tight only for
        near-pure translations.
    lever_arm_m : float
        Bound on ``|t_X|`` used in that tolerance, metres.
    passed : ndarray, shape (M,), bool
        All three checks pass.
    reasons : tuple of str, length M
        ``""`` for a pair that passes, else ``"inconsistent_motion: ..."`` naming each failed
        check with its numbers.
    """

    index_pairs: np.ndarray
    angle_robot_deg: np.ndarray
    angle_camera_deg: np.ndarray
    angle_diff_deg: np.ndarray
    angle_tol_deg: float
    pitch_robot_mm: np.ndarray
    pitch_camera_mm: np.ndarray
    pitch_diff_mm: np.ndarray
    pitch_tol_mm: np.ndarray
    translation_norm_diff_mm: np.ndarray
    translation_norm_tol_mm: np.ndarray
    lever_arm_m: float
    passed: np.ndarray
    reasons: tuple[str, ...]

    @property
    def angle_ok(self) -> np.ndarray:
        """Per pair, shape (M,), bool: the rotation angles agree."""
        return np.asarray(np.abs(self.angle_diff_deg) <= self.angle_tol_deg, dtype=bool)

    @property
    def pitch_ok(self) -> np.ndarray:
        """Per pair, shape (M,), bool: the pitches agree (or the pair has no axis to check)."""
        return np.asarray(~(np.abs(self.pitch_diff_mm) > self.pitch_tol_mm), dtype=bool)

    @property
    def norm_ok(self) -> np.ndarray:
        """Per pair, shape (M,), bool: the translation lengths agree within their tolerance."""
        return np.asarray(np.abs(self.translation_norm_diff_mm) <= self.translation_norm_tol_mm, dtype=bool)


def default_lever_arm(base_T_flange: np.ndarray, cam_T_target: np.ndarray) -> float:
    """The largest ``|t_P| + |t_C|`` over the frames, metres: a bound on ``|t_X|`` (see below)."""
    return float(
        np.max(
            np.linalg.norm(base_T_flange[:, :3, 3], axis=-1) + np.linalg.norm(cam_T_target[:, :3, 3], axis=-1)
        )
    )


def pair_consistency(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    *,
    angle_tol_deg: float = DEFAULT_ANGLE_TOL_DEG,
    pitch_tol_mm: float = DEFAULT_PITCH_TOL_MM,
    pairs: str | np.ndarray = "consecutive",
    lever_arm_m: float | None = None,
) -> PairConsistency:
    """Check each motion pair by its screw invariants, without solving (docs/invariants-and-conventions.md).

    ``A X = X B`` makes A and B one screw seen in two frames: equal rotation
    angles, equal translation along the screw axis (by magnitude near a half
    turn) and, for near-pure translations, ``|t_A| ~ |t_B|`` up to
    ``2 sin(theta / 2) |t_X|``. These hold whatever X is.

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per frame, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per frame, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    angle_tol_deg : float
        Tolerance on the angle difference, degrees; also the rotation noise scale of the pitch and
        length tolerances.
    pitch_tol_mm : float
        Tolerance on the pitch difference (and the floor of the length tolerance), millimetres.
    pairs : {"consecutive", "all", "star", "auto"} or ndarray, shape (M, 2), int
        Which frame pairs form motions (see :func:`handeye_cli.core.motions.pair_indices`; ``auto``:
        :func:`handeye_cli.core.filter.pairs.motion_pairs`), or the ``(i, j)`` rows themselves.
    lever_arm_m : float, optional
        Upper bound on ``|t_X|``, metres. Default: the largest ``|t_P| + |t_C|`` over the frames,
        which bounds the camera's distance from the base (eye-to-hand, up to the small
        flange-to-target offset) and lies well above a camera's offset on the flange (eye-in-hand).

    Returns
    -------
    PairConsistency
        Per pair: angles, pitches, differences, tolerances, pass flag and reason.

    Raises
    ------
    InputError
        On malformed poses or an unknown ``pairs`` mode.
    """
    P, C = check_pose_pairs(base_T_flange, cam_T_target)
    A, B, idx = _motions(P, C, Configuration(configuration), pairs)
    inv = screw_invariants(A, B)
    tol_rad = np.radians(angle_tol_deg)
    tol_m = pitch_tol_mm / 1e3
    if lever_arm_m is None:
        lever_arm_m = default_lever_arm(P, C)
    t_len = np.maximum(np.linalg.norm(A[:, :3, 3], axis=-1), np.linalg.norm(B[:, :3, 3], axis=-1))
    chord = 2.0 * np.sin(np.minimum(inv.angle_a_rad, inv.angle_b_rad) / 2.0)
    pitch_tol = np.where(inv.has_axis, tol_m + tol_rad * t_len / np.where(inv.has_axis, chord, 1.0), np.nan)
    pitch_diff = np.where(inv.has_axis, -inv.pitch_diff_m, np.nan)
    norm_diff = -inv.translation_norm_diff_m
    norm_tol = tol_m + (inv.chord + tol_rad) * lever_arm_m
    angle_diff = -inv.angle_diff_rad

    angle_ok = np.abs(angle_diff) <= tol_rad
    pitch_ok = ~(np.abs(pitch_diff) > pitch_tol)
    norm_ok = np.abs(norm_diff) <= norm_tol
    reasons = []
    for k in range(idx.shape[0]):
        parts = []
        if not angle_ok[k]:
            parts.append(
                f"rotation angle differs by {np.degrees(abs(angle_diff[k])):.2f} deg from the robot's "
                f"(robot {np.degrees(inv.angle_a_rad[k]):.2f} deg, camera "
                f"{np.degrees(inv.angle_b_rad[k]):.2f} deg; tolerance {angle_tol_deg:g} deg)"
            )
        if not pitch_ok[k]:
            parts.append(
                f"translation along the screw axis differs by {1e3 * abs(pitch_diff[k]):.2f} mm from the "
                f"robot's (robot {1e3 * inv.pitch_a_m[k]:.2f} mm, camera {1e3 * inv.pitch_b_m[k]:.2f} mm; "
                f"tolerance {1e3 * pitch_tol[k]:.2f} mm)"
            )
        if not norm_ok[k]:
            parts.append(
                f"translation length differs by {1e3 * abs(norm_diff[k]):.2f} mm from the robot's "
                f"(tolerance {1e3 * norm_tol[k]:.2f} mm at {np.degrees(inv.angle_a_rad[k]):.2f} deg "
                "of rotation)"
            )
        reasons.append("inconsistent_motion: " + "; ".join(parts) if parts else "")
    return PairConsistency(
        index_pairs=idx,
        angle_robot_deg=np.degrees(inv.angle_a_rad),
        angle_camera_deg=np.degrees(inv.angle_b_rad),
        angle_diff_deg=np.degrees(angle_diff),
        angle_tol_deg=float(angle_tol_deg),
        pitch_robot_mm=1e3 * inv.pitch_a_m,
        pitch_camera_mm=1e3 * inv.pitch_b_m,
        pitch_diff_mm=1e3 * pitch_diff,
        pitch_tol_mm=1e3 * pitch_tol,
        translation_norm_diff_mm=1e3 * norm_diff,
        translation_norm_tol_mm=1e3 * norm_tol,
        lever_arm_m=lever_arm_m,
        passed=angle_ok & pitch_ok & norm_ok,
        reasons=tuple(reasons),
    )
