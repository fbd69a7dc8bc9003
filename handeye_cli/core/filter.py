"""The maths of ``handeye filter``: which frames to keep, and whether they suffice (handeye-math.md 3-6).

Numpy in, numpy out; nothing here reads a file or prints. Poses come in as
stacks ``base_T_flange`` (robot, ``(N, 4, 4)``) and ``cam_T_target``
(camera, ``(N, 4, 4)``), metres, with the letters of section 2:

* eye-in-hand: ``X = flange_T_cam``, ``Y = base_T_target``, ``P_i X C_i = Y``;
* eye-to-hand: ``X = base_T_cam``, ``Y = flange_T_target``, ``P_i Y = X C_i``.

Five functions, each returning a plain dataclass with reasons in words:

* :func:`pair_consistency`: the screw invariants of every motion pair, no solve (section 5);
* :func:`ransac_frames`: seeded RANSAC over frames; the invariants pre-screen each sample,
  loop residuals of the chain solved from it score every frame (sections 3, 5 and 8);
* :func:`nontrivial_check`: does the set determine X (sections 4 and 6);
* :func:`best_subset`: the N frames that determine X best (section 6);
* :func:`diagnose_conventions`: inverted poses, a swapped configuration, millimetres for metres
  (section 5).

On a 4-DOF robot ``t_X`` along the rotation axis is unobservable from motion
(section 4). The solves here leave it at 0, which moves ``Y`` with it and
leaves every loop residual unchanged; the height is fixed later by ``solve``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.motions import (
    AxisSpread,
    check_pose_pairs,
    relative_motions,
    rotation_axis_spread,
    screw_invariants,
    y_from_x,
)
from handeye_cli.core.solve import PARALLEL_SPREAD_DEG, loop_residuals
from handeye_cli.core.solve.kronecker import (
    kronecker_from_motions,
    kronecker_system,
    length_scale,
    orthonormal_complement,
)
from handeye_cli.core.solve.vertical import HEIGHT_CHANGE_RTOL, VERTICAL_AXIS_TOL_DEG, unobservable_direction
from handeye_cli.errors import InputError, UnsolvableError
from handeye_cli.model import Configuration

#: Default tolerance on rotation angles: pair angle differences and loop rotations (deg).
DEFAULT_ANGLE_TOL_DEG = 0.5
#: Default tolerance on translations: pitch differences and loop translations (mm).
DEFAULT_PITCH_TOL_MM = 2.0
#: Motions rotating less than this carry too little rotation to count (deg).
DEFAULT_MIN_ANGLE_DEG = 10.0
#: Motions rotating more than this are too close to a half turn, where the axis sign is lost (deg).
DEFAULT_MAX_ANGLE_DEG = 170.0
#: Singular values of the scaled system below this fraction of the largest fail section 6's test.
DEFAULT_MIN_RELATIVE_SV = 1e-2
#: 6-DOF: the clear rotations must turn about axes at least this far apart (deg).
MIN_AXIS_SEPARATION_DEG = 10.0
#: Frames drawn per RANSAC sample (the minimum is 3; one more steadies the solve under noise).
RANSAC_SAMPLE_SIZE = 4
#: RANSAC stops once an all-inlier sample has been drawn with this probability.
RANSAC_CONFIDENCE = 0.999
#: Refits of X on the consensus set after the sampling (local optimisation).
RANSAC_REFITS = 5
#: A frame failing more than this fraction of its invariant checks against inliers gets that reason.
REASON_MAJORITY = 0.5
#: Another reading of the conventions wins when the given one's residual is this many times larger.
CONVENTION_RATIO = 10.0
#: A reading fitting below this normalised residual fits to rounding; nothing can beat it.
RESIDUAL_FLOOR = 1e-9
#: Pitch ratio (camera / robot) of a camera in millimetres against a robot in metres.
MM_PER_M = 1000.0
#: Pitch ratios within this factor of 1 agree; within it of 1000 or 1/1000, one side is in mm.
UNIT_RATIO_TOL = 1.5
#: Pitches below this fraction of the RMS translation carry no usable unit information.
PITCH_SIGNAL_RTOL = 0.02

_X_FRAME = {Configuration.eye_in_hand: "flange", Configuration.eye_to_hand: "base"}


# --- shared helpers -----------------------------------------------------------------------------


def _robot_dof(base_T_flange: np.ndarray, dof: int | None) -> tuple[int, int, AxisSpread]:
    """(dof used, dof detected, axis spread): 4 when every rotation is about base z (section 4)."""
    if dof not in (None, 4, 6):
        raise InputError(f"dof: expected 4 or 6, got {dof!r}")
    spread = rotation_axis_spread(base_T_flange)
    vertical = spread.axis_tilt_deg <= VERTICAL_AXIS_TOL_DEG
    detected = 4 if spread.spread_deg < PARALLEL_SPREAD_DEG and vertical else 6
    return (detected if dof is None else dof), detected, spread


def _translation_basis(base_T_flange: np.ndarray, configuration: Configuration, dof: int) -> np.ndarray:
    """Columns spanning the observable part of ``t_X``: all of it (6-DOF) or the plane orthogonal
    to the unobservable direction (4-DOF, section 4), shape (3, 3) or (3, 2)."""
    if dof == 4:
        return orthonormal_complement(unobservable_direction(base_T_flange, configuration))
    return np.eye(3)


def _height_change_rms(A: np.ndarray, u: np.ndarray) -> float:
    """RMS of the robot translations along ``u``, metres (section 4, condition 2)."""
    return float(np.sqrt(np.mean((A[:, :3, 3] @ u) ** 2)))


def _solve_chain(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration, dof: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """``(X, Y)`` from the scaled Kronecker system over all pairs (section 3), or None if undetermined.

    4-DOF: the unobservable component of ``t_X`` is left out (and 0), and
    without a change of height the vertical row of ``R_X`` is left to the
    SO(3) projection, as :func:`handeye_cli.core.solve.vertical.solve_vertical` does.
    """
    A, B, _ = relative_motions(base_T_flange, cam_T_target, configuration, "all")
    fixed_rows = None
    Q = None
    if dof == 4:
        u = unobservable_direction(base_T_flange, configuration)
        Q = orthonormal_complement(u)
        L = float(np.sqrt(np.mean(np.sum(A[:, :3, 3] ** 2, axis=-1))))
        if _height_change_rms(A, u) <= HEIGHT_CHANGE_RTOL * L:
            fixed_rows = u
    try:
        sol = kronecker_from_motions(A, B, translation_basis=Q, fixed_rotation_rows=fixed_rows)
    except UnsolvableError:
        return None
    if sol.diagnostics["solved_rank"] < sol.diagnostics["solved_unknowns"]:
        return None
    X = se3.make_T(sol.R, sol.t)
    return X, y_from_x(X, base_T_flange, cam_T_target, configuration)


def _scaled_system(A: np.ndarray, B: np.ndarray, Q: np.ndarray, L: float | None = None) -> np.ndarray:
    """Section 3's stacked matrix, translations over ``L`` (default ``RMS |t_A|``), ``t_X`` restricted
    to ``Q``: columns ``[vec R_X; Q^T t_X / L]``, shape ``(12 M, 9 + k)``."""
    M, _ = kronecker_system(A, B, length_scale(A) if L is None else L)
    return np.concatenate([M[:, :9], M[:, 9:] @ Q], axis=1)


# --- 1. screw invariants per motion pair ------------------------------------------------------


@dataclass(frozen=True, eq=False)
class PairConsistency:
    """Screw-invariant checks of motion pairs ``A = X B X^-1`` (handeye-math.md section 5).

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
        return np.abs(self.angle_diff_deg) <= self.angle_tol_deg

    @property
    def pitch_ok(self) -> np.ndarray:
        """Per pair, shape (M,), bool: the pitches agree (or the pair has no axis to check)."""
        return ~(np.abs(self.pitch_diff_mm) > self.pitch_tol_mm)

    @property
    def norm_ok(self) -> np.ndarray:
        """Per pair, shape (M,), bool: the translation lengths agree within their tolerance."""
        return np.abs(self.translation_norm_diff_mm) <= self.translation_norm_tol_mm


def pair_consistency(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    *,
    angle_tol_deg: float = DEFAULT_ANGLE_TOL_DEG,
    pitch_tol_mm: float = DEFAULT_PITCH_TOL_MM,
    pairs: str = "consecutive",
    lever_arm_m: float | None = None,
) -> PairConsistency:
    """Check each motion pair by its screw invariants, without solving (handeye-math.md section 5).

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
    pairs : {"consecutive", "all", "star"}
        Which frame pairs form motions (see :func:`handeye_cli.core.motions.pair_indices`).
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
    A, B, idx = relative_motions(P, C, Configuration(configuration), pairs)
    inv = screw_invariants(A, B)
    tol_rad = np.radians(angle_tol_deg)
    tol_m = pitch_tol_mm / 1e3
    if lever_arm_m is None:
        lever_arm_m = float(
            np.max(np.linalg.norm(P[:, :3, 3], axis=-1) + np.linalg.norm(C[:, :3, 3], axis=-1))
        )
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


# --- 2. RANSAC over frames ----------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FrameFilter:
    """Outcome of :func:`ransac_frames`.

    Attributes
    ----------
    inliers : ndarray, shape (N,), bool
        Frames to keep.
    score : ndarray, shape (N,)
        ``max(loop_rot_deg / angle_tol_deg, loop_trans_mm / pitch_tol_mm)`` against the chain
        solved from the inliers; at most 1 for an inlier.
    loop_rot_deg : ndarray, shape (N,)
        Rotation of each frame's loop residual (handeye-math.md section 8), degrees.
    loop_trans_mm : ndarray, shape (N,)
        Translation of each frame's loop residual, millimetres (target frame).
    consistency : ndarray, shape (N,)
        Fraction of the frame's motions to the other inlier frames that pass
        :func:`pair_consistency` (NaN with no other inlier).
    reasons : tuple of str, length N
        ``""`` for an inlier; for an outlier ``"inconsistent_motion: ..."`` when most of its
        motions to inliers fail one invariant (the check and its median difference), else
        ``"loop_residual: ..."`` (an error the invariants cannot see, e.g. across the motion axes).
    dof : int
        6 or 4, the robot model used for the solves.
    iterations : int
        Samples drawn (the adaptive stop may end before the maximum).
    """

    inliers: np.ndarray
    score: np.ndarray
    loop_rot_deg: np.ndarray
    loop_trans_mm: np.ndarray
    consistency: np.ndarray
    reasons: tuple[str, ...]
    dof: int
    iterations: int


def _pair_matrix(values: np.ndarray, idx: np.ndarray, n: int, diagonal: float | bool) -> np.ndarray:
    """Symmetric (N, N) matrix of per-pair values over ``pairs="all"``."""
    out = np.full((n, n), diagonal, dtype=np.asarray(values).dtype)
    out[idx[:, 0], idx[:, 1]] = values
    out[idx[:, 1], idx[:, 0]] = values
    return out


def _invariant_tests(checks: PairConsistency, n: int) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """Per invariant: words, unit, (N, N) failure matrix and (N, N) |difference| over all pairs."""
    idx = checks.index_pairs
    return [
        (words, unit, ~_pair_matrix(ok, idx, n, True), _pair_matrix(diff, idx, n, np.nan))
        for words, unit, ok, diff in (
            ("rotation angle differs by", "deg", checks.angle_ok, np.abs(checks.angle_diff_deg)),
            (
                "translation along the screw axis differs by",
                "mm",
                checks.pitch_ok,
                np.abs(checks.pitch_diff_mm),
            ),
            ("translation length differs by", "mm", checks.norm_ok, np.abs(checks.translation_norm_diff_mm)),
        )
    ]


def _outlier_reason(
    i: int,
    others: np.ndarray,
    tests: list[tuple[str, str, np.ndarray, np.ndarray]],
    loop: tuple[float, float],
) -> str:
    """Words for one dropped frame: the invariant most of its motions to inliers fail, else its loop."""
    k = int(others.sum())
    if k:
        fail_fraction = [float(np.mean(failed[i, others])) for _, _, failed, _ in tests]
        best = int(np.argmax(fail_fraction))
        if fail_fraction[best] > REASON_MAJORITY:
            words, unit, _, diff = tests[best]
            median = float(np.nanmedian(diff[i, others]))
            return (
                f"inconsistent_motion: {words} a median {median:.2f} {unit} from the robot's "
                f"({fail_fraction[best]:.0%} of its {k} motions to inlier frames fail)"
            )
    return (
        f"loop_residual: {loop[0]:.2f} deg, {loop[1]:.2f} mm against the chain solved from the "
        f"{k} inlier frames (the screw invariants pass on most of its motions)"
    )


#: A frame is an inlier within this many medians of the frames' loop residuals (see ransac_frames):
#: the 99.9 % point of a one-dimensional Gaussian's magnitude, 4.9 medians, rounded up, since a
#: board pose errs mostly in one direction (its tilt, or its depth) and the residual norm then
#: has the tail of one dimension, not of three.
LOOP_MEDIANS = 5.0


def ransac_frames(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    *,
    rng: np.random.Generator,
    iterations: int = 500,
    angle_tol_deg: float = DEFAULT_ANGLE_TOL_DEG,
    pitch_tol_mm: float = DEFAULT_PITCH_TOL_MM,
    min_inliers: int = 6,
    dof: int | None = None,
    lever_arm_m: float | None = None,
) -> FrameFilter:
    """Find the outlier frames by seeded RANSAC (handeye-math.md sections 3, 5 and 8).

    Each iteration draws ``RANSAC_SAMPLE_SIZE`` frames. A sample whose
    motions fail the screw invariants (section 5) is rejected unsolved: an
    invariant cannot pass on a frame with a wrong pairing or a bad detection
    except by chance. Otherwise X is solved from the sample (scaled
    Kronecker, section 3; 4-DOF with the unobservable direction removed,
    section 4), Y averaged over it, and every frame scored by its loop
    residual (section 8). The sample with the lowest truncated cost (MSAC)
    wins, X is refitted on its consensus set until that stops changing, and
    the frames within ``angle_tol_deg`` and ``pitch_tol_mm`` of the final
    chain are the inliers. The loop residual also catches errors the
    invariants cannot see (a 4-DOF camera pose shifted horizontally keeps
    every angle and pitch).

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per frame, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per frame, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    rng : numpy.random.Generator
        Seeded generator for the samples.
    iterations : int
        Maximum number of samples; fewer when the adaptive stop (``RANSAC_CONFIDENCE``) is reached.
    angle_tol_deg : float
        Loop rotation tolerance of an inlier and angle tolerance of the invariants, degrees.
    pitch_tol_mm : float
        Loop translation tolerance of an inlier and pitch tolerance of the invariants, millimetres.
    min_inliers : int
        Fewest inliers accepted.
    dof : {6, 4}, optional
        Robot model; ``None`` detects 4 when every rotation is about base z.
    lever_arm_m : float, optional
        Bound on ``|t_X|`` for the translation-length invariant (see :func:`pair_consistency`).

    Returns
    -------
    FrameFilter
        Inlier mask, per-frame score, loop residuals, invariant consistency and reasons.

    Raises
    ------
    InputError
        On malformed poses or a bad ``dof``.
    UnsolvableError
        With fewer frames than ``max(RANSAC_SAMPLE_SIZE, min_inliers)``, when no sample passes the
        invariants and solves, or when fewer than ``min_inliers`` frames agree.
    """
    P, C = check_pose_pairs(base_T_flange, cam_T_target)
    configuration = Configuration(configuration)
    n = P.shape[0]
    s = RANSAC_SAMPLE_SIZE
    if n < max(s, min_inliers):
        raise UnsolvableError(
            f"RANSAC needs at least {max(s, min_inliers)} frames (--min-inliers {min_inliers}), got {n}; "
            "record more poses"
        )
    dof_used, _, _ = _robot_dof(P, dof)
    checks = pair_consistency(
        P,
        C,
        configuration,
        angle_tol_deg=angle_tol_deg,
        pitch_tol_mm=pitch_tol_mm,
        pairs="all",
        lever_arm_m=lever_arm_m,
    )
    consistent = _pair_matrix(checks.passed, checks.index_pairs, n, True)

    tol = [angle_tol_deg, pitch_tol_mm]

    def score(fit: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rot_deg, trans_mm = loop_residuals(fit[0], fit[1], P, C, configuration)
        return np.maximum(rot_deg / tol[0], trans_mm / tol[1]), rot_deg, trans_mm

    best_cost, best_inliers = np.inf, None
    needed, drawn = iterations, 0
    while drawn < min(iterations, needed):
        drawn += 1
        sample = rng.choice(n, size=s, replace=False)
        if not consistent[np.ix_(sample, sample)].all():
            continue
        fit = _solve_chain(P[sample], C[sample], configuration, dof_used)
        if fit is None:
            continue
        sc = score(fit)[0]
        cost = float(np.sum(np.minimum(sc, 1.0) ** 2))  # MSAC: inliers by residual, outliers by 1
        if cost < best_cost:
            best_cost, best_inliers = cost, sc <= 1.0
            w = best_inliers.mean()
            miss = 1.0 - w**s
            needed = 0 if miss <= 0 else int(np.ceil(np.log(1 - RANSAC_CONFIDENCE) / np.log(miss)))
    if best_inliers is None or best_inliers.sum() < s:
        raise UnsolvableError(
            f"RANSAC: none of {drawn} samples of {s} frames passed the screw invariants and gave a chain "
            f"that {s} frames agree with (within {angle_tol_deg:g} deg, {pitch_tol_mm:g} mm); loosen "
            "--angle-tol-deg / --pitch-tol-mm, or check the pose pairing and units"
        )

    inliers, result = best_inliers, None
    for _ in range(RANSAC_REFITS):
        fit = _solve_chain(P[inliers], C[inliers], configuration, dof_used)
        if fit is None:
            break
        result = score(fit)
        # The loop residual of a good frame carries the whole chain's noise (a small camera far from
        # the board errs by millimetres in depth): widen each tolerance to what the frames show,
        # LOOP_MEDIANS medians over all frames (the median stands while outliers are fewer than
        # half), never narrower than given.
        tol[0] = max(angle_tol_deg, LOOP_MEDIANS * float(np.median(result[1])))
        tol[1] = max(pitch_tol_mm, LOOP_MEDIANS * float(np.median(result[2])))
        result = score(fit)
        refit = result[0] <= 1.0
        if np.array_equal(refit, inliers) or refit.sum() < s:
            break
        inliers = refit
    if result is None:
        raise UnsolvableError(
            f"RANSAC: the {int(inliers.sum())} consensus frames do not determine X; "
            "add poses rotated about a second axis"
        )
    sc, rot_deg, trans_mm = result
    inliers = sc <= 1.0
    n_in = int(inliers.sum())
    if n_in < min_inliers:
        raise UnsolvableError(
            f"RANSAC: only {n_in} of {n} frames agree within {angle_tol_deg:g} deg and {pitch_tol_mm:g} mm "
            f"(--min-inliers {min_inliers}); loosen --angle-tol-deg / --pitch-tol-mm, or check the "
            "pose pairing and units"
        )
    tests = _invariant_tests(checks, n)
    consistency = np.full(n, np.nan)
    reasons = []
    for i in range(n):
        others = inliers.copy()
        others[i] = False
        if others.any():
            consistency[i] = float(np.mean(consistent[i, others]))
        reasons.append(
            "" if inliers[i] else _outlier_reason(i, others, tests, (float(rot_deg[i]), float(trans_mm[i])))
        )
    return FrameFilter(
        inliers=inliers,
        score=sc,
        loop_rot_deg=rot_deg,
        loop_trans_mm=trans_mm,
        consistency=consistency,
        reasons=tuple(reasons),
        dof=dof_used,
        iterations=drawn,
    )


# --- 3. does the set determine X --------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class NontrivialCheck:
    """Outcome of :func:`nontrivial_check` (handeye-math.md sections 4 and 6).

    Attributes
    ----------
    ok : bool
        No condition fails.
    dof : int
        Robot model the test used (given, or detected).
    dof_detected : int
        4 when every rotation is about base z (``rotation_axis_spread``), else 6.
    robot_type : str
        The detected robot type in words, with the axis spread.
    axis_spread_deg : float
        Spread of the robot's rotation axes (:class:`handeye_cli.core.motions.AxisSpread`), degrees.
    index_pairs : ndarray, shape (M, 2), int
        Frames ``(i, j)`` of each motion.
    motion_angles_deg : ndarray, shape (M,)
        Rotation angle of each robot motion, degrees.
    n_clear_motions : int
        Motions rotating between ``min_angle_deg`` and ``max_angle_deg``.
    axis_separation_deg : float
        6-DOF: how far apart the axes of the clear motions are, ``2 asin(sqrt(lambda_2))`` with
        ``lambda_2`` the middle eigenvalue of their mean axis outer product (for two axes: the
        angle between them), degrees; NaN for 4-DOF.
    height_change_rms_mm : float
        4-DOF: RMS robot translation along the rotation axis, millimetres; NaN for 6-DOF.
    common_line_rms_mm : float
        4-DOF: RMS residual of fitting every motion as a screw about one vertical line,
        millimetres (0: all motions turn about one line); NaN for 6-DOF.
    removed_direction : ndarray, shape (3,) or None
        4-DOF: the unobservable direction of ``t_X`` left out of the system (base z in base for
        eye-to-hand, base z in the flange for eye-in-hand); None for 6-DOF.
    singular_values : ndarray, shape (K,)
        Singular values of the scaled stacked Kronecker system (section 3, translations over
        ``L = RMS |t_A|``) with the removed direction left out, descending; K = 12 or 11.
    relative_singular_values : ndarray, shape (K,)
        ``singular_values / singular_values[0]``.
    condition_number : float
        ``singular_values[0] / singular_values[-1]`` (inf when the smallest is 0).
    smallest_relative : float
        ``relative_singular_values[-1]``.
    weakest_direction : str
        The right singular vector of the smallest singular value, in words.
    failures : tuple of str
        Each failed condition in words, with the motion to add.
    """

    ok: bool
    dof: int
    dof_detected: int
    robot_type: str
    axis_spread_deg: float
    index_pairs: np.ndarray
    motion_angles_deg: np.ndarray
    n_clear_motions: int
    axis_separation_deg: float
    height_change_rms_mm: float
    common_line_rms_mm: float
    removed_direction: np.ndarray | None
    singular_values: np.ndarray
    relative_singular_values: np.ndarray
    condition_number: float
    smallest_relative: float
    weakest_direction: str
    failures: tuple[str, ...]


def _robot_type(detected: int, spread: AxisSpread) -> str:
    if detected == 4:
        return (
            f"4-DOF (SCARA / Delta): every rotation is about base z (axis spread {spread.spread_deg:.2f} deg), "
            f"flange z {spread.flange_z}"
        )
    if spread.spread_deg < PARALLEL_SPREAD_DEG:
        return (
            f"6-DOF arm turned about one axis only ({spread.axis_tilt_deg:.1f} deg from base z, "
            f"spread {spread.spread_deg:.2f} deg)"
        )
    return f"6-DOF: rotation axes spread {spread.spread_deg:.1f} deg"


def _describe_weakest(v: np.ndarray, Q: np.ndarray, x_frame: str) -> str:
    """Words for a unit right singular vector ``[vec R_X; Q^T t_X / L]``, with the motion that fixes it."""
    t = Q @ v[9:]
    rot2, trans2 = float(v[:9] @ v[:9]), float(t @ t)
    if trans2 > 0.9:
        d = t / np.sqrt(trans2)
        return (
            f"t_X along [{d[0]:.2f}, {d[1]:.2f}, {d[2]:.2f}] in {x_frame}: add rotations about an axis "
            "away from it"
        )
    if rot2 > 0.9:
        return "R_X: add rotations about a second, non-parallel axis"
    return "R_X and t_X together (X turning about a common screw axis): add rotations about another axis"


def _angle_failure(angles_deg: np.ndarray, min_angle_deg: float, max_angle_deg: float, about: str) -> str:
    largest = float(angles_deg.max(initial=0.0))
    if largest < min_angle_deg:
        return (
            f"no motion rotates by {min_angle_deg:g} deg or more (largest {largest:.2f} deg): the rotation "
            f"rows carry too little; add poses rotated by 30 to 90 deg {about} from the others"
        )
    return (
        f"every motion rotating by {min_angle_deg:g} deg or more is within {180 - max_angle_deg:g} deg of a "
        "half turn, where the rotation axis loses its sign; add poses rotated by 30 to 120 deg "
        f"{about} from the others"
    )


def nontrivial_check(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    *,
    dof: int | None = None,
    min_angle_deg: float = DEFAULT_MIN_ANGLE_DEG,
    max_angle_deg: float = DEFAULT_MAX_ANGLE_DEG,
    min_relative_sv: float = DEFAULT_MIN_RELATIVE_SV,
    pairs: str = "all",
) -> NontrivialCheck:
    """Test whether the pose set determines X (handeye-math.md section 6).

    Geometric conditions, each reported in words with the motion to add:

    * 6-DOF: at least two motions rotating between ``min_angle_deg`` and
      ``max_angle_deg`` about non-parallel axes (Tsai & Lenz), and robot
      rotations not all about parallel axes;
    * 4-DOF (section 4): at least one such rotation, motions not all screws
      about one vertical line (else X turns about it: rank 9), at least one
      change of height (else rank 10).

    Then the method-independent numerical test: the singular values of the
    scaled stacked Kronecker system (section 3) with the known unobservable
    direction removed (4-DOF: ``t_X`` along the rotation axis) must all stay
    above ``min_relative_sv`` times the largest.

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per frame, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per frame, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    dof : {6, 4}, optional
        Robot model claimed; ``None`` uses the detected one.
    min_angle_deg, max_angle_deg : float
        Range of a clear rotation, degrees.
    min_relative_sv : float
        Threshold on the smallest relative singular value.
    pairs : {"all", "consecutive", "star"}
        Motions to stack (``all`` matches ``solve``'s default).

    Returns
    -------
    NontrivialCheck
        Robot type, the conditions' numbers, the singular values and the failures in words.

    Raises
    ------
    InputError
        On malformed poses, a bad ``dof`` or ``pairs``.
    """
    P, C = check_pose_pairs(base_T_flange, cam_T_target)
    configuration = Configuration(configuration)
    x_frame = _X_FRAME[configuration]
    dof_used, detected, spread = _robot_dof(P, dof)
    A, B, idx = relative_motions(P, C, configuration, pairs)
    rotvec = se3.rotvec_from_matrix(A[:, :3, :3])
    angles = np.degrees(np.linalg.norm(rotvec, axis=-1))
    clear = (angles >= min_angle_deg) & (angles <= max_angle_deg)
    L = float(np.sqrt(np.mean(np.sum(A[:, :3, 3] ** 2, axis=-1))))
    failures: list[str] = []
    separation = height_mm = line_mm = float("nan")
    removed = None
    if dof_used == 6:
        if not clear.any():
            failures.append(_angle_failure(angles, min_angle_deg, max_angle_deg, "about two different axes"))
        if spread.spread_deg < PARALLEL_SPREAD_DEG:
            failures.append(
                f"all {len(P)} robot poses rotate about parallel axes (spread {spread.spread_deg:.2f} deg): "
                "the offset along that axis is unobservable; add poses tilted about a second axis, "
                "or if this is a 4-DOF robot give --dof 4"
            )
        if clear.any():
            w = rotvec[clear] / np.radians(angles[clear])[:, None]
            lam = np.linalg.eigvalsh(w.T @ w / w.shape[0])
            separation = float(np.degrees(2.0 * np.arcsin(np.sqrt(np.clip(lam[1], 0.0, 1.0)))))
            if separation < MIN_AXIS_SEPARATION_DEG and spread.spread_deg >= PARALLEL_SPREAD_DEG:
                failures.append(
                    f"the {int(clear.sum())} clear rotations ({min_angle_deg:g} to {max_angle_deg:g} deg) "
                    f"turn about nearly parallel axes ({separation:.1f} deg apart): add a pose rotated by "
                    f"at least {min_angle_deg:g} deg about an axis {MIN_AXIS_SEPARATION_DEG:g} deg or "
                    "more away"
                )
    else:
        if dof == 4 and detected == 6:
            failures.append(
                f"--dof 4 given, but the robot rotates about several axes (spread {spread.spread_deg:.1f} "
                "deg) or about a tilted axis; drop --dof 4"
            )
        if not clear.any():
            failures.append(_angle_failure(angles, min_angle_deg, max_angle_deg, "about base z"))
        removed = unobservable_direction(P, configuration)
        height = _height_change_rms(A, removed)
        height_mm = 1e3 * height
        if not height > HEIGHT_CHANGE_RTOL * L:
            failures.append(
                f"no change of height (RMS {height_mm:.3f} mm along the rotation axis): the vertical row "
                "of R_X is not determined and the raw block's orthogonality means nothing; "
                "add poses at a second height"
            )
        # section 4, condition 1: fit every motion as a screw about one line along u through c,
        # (I - R_A) c = t_A across u; a zero residual lets X turn about that line. Same relative
        # floor as the height test: both are exact zeros on degenerate robot motion.
        Qu = orthonormal_complement(removed)
        lhs = (Qu.T @ (np.eye(3) - A[:, :3, :3]) @ Qu).reshape(-1, 2)
        rhs = (A[:, :3, 3] @ Qu).reshape(-1)
        c = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
        line = float(np.sqrt(np.mean(np.sum((lhs @ c - rhs).reshape(-1, 2) ** 2, axis=-1))))
        line_mm = 1e3 * line
        if not line > HEIGHT_CHANGE_RTOL * L:
            failures.append(
                f"all motions turn about one vertical line (fit residual {line_mm:.3f} mm): X can turn "
                "about it; move the flange horizontally between rotations, or rotate about a second "
                "vertical axis"
            )
    Q = _translation_basis(P, configuration, dof_used)
    if L > 0:
        _, s, Vt = np.linalg.svd(_scaled_system(A, B, Q), full_matrices=False)
        rel = s / s[0]
        weakest = _describe_weakest(Vt[-1], Q, x_frame)
    else:
        s = rel = np.zeros(9 + Q.shape[1])
        weakest = "t_X: no motion translates"
        failures.append(
            "no robot motion translates the flange origin: the translation rows carry nothing; "
            "move the flange between poses"
        )
    smallest = float(rel[-1])
    condition = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    if L > 0 and not smallest >= min_relative_sv:
        failures.append(
            f"smallest relative singular value of the scaled Kronecker system is {smallest:.1e}, below "
            f"{min_relative_sv:g} (condition number {condition:.1e}); weakest direction: {weakest}"
        )
    return NontrivialCheck(
        ok=not failures,
        dof=dof_used,
        dof_detected=detected,
        robot_type=_robot_type(detected, spread),
        axis_spread_deg=spread.spread_deg,
        index_pairs=idx,
        motion_angles_deg=angles,
        n_clear_motions=int(clear.sum()),
        axis_separation_deg=separation,
        height_change_rms_mm=height_mm,
        common_line_rms_mm=line_mm,
        removed_direction=removed,
        singular_values=s,
        relative_singular_values=rel,
        condition_number=condition,
        smallest_relative=smallest,
        weakest_direction=weakest,
        failures=tuple(failures),
    )


# --- 4. the best N frames -----------------------------------------------------------------------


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
    L: float  # RMS |t_A| over all pairs of the full set, m
    Q: np.ndarray  # (3, k) observable directions of t_X
    sv_per_motion: float  # largest singular value of the full system / sqrt(number of motions)

    def smallest(self, frames: np.ndarray) -> float:
        """Smallest singular value of ``frames``' system over its per-motion full-set scale."""
        A, B, _ = relative_motions(self.P[frames], self.C[frames], self.configuration, "all")
        sv = np.linalg.svd(_scaled_system(A, B, self.Q, self.L), compute_uv=False)
        return float(sv[-1] / (self.sv_per_motion * np.sqrt(A.shape[0])))


def _yardstick(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration, dof: int | None
) -> tuple[_Yardstick, np.ndarray, np.ndarray]:
    """The common system, its per-pair rows ``(M, 12, K)`` and the pair indices ``(M, 2)``."""
    P, C = check_pose_pairs(base_T_flange, cam_T_target)
    configuration = Configuration(configuration)
    dof_used, _, _ = _robot_dof(P, dof)
    Q = _translation_basis(P, configuration, dof_used)
    A, B, idx = relative_motions(P, C, configuration, "all")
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
    """Choose the n frames that determine X best, greedily (handeye-math.md section 6).

    The criterion is :func:`subset_conditioning`: the smallest singular
    value of the stacked system on the set's common yardstick. Its Gram
    matrix is ``sum_{i<j in S} M_ij^T M_ij``, so the per-pair blocks are
    built once and adding a frame adds its blocks with the frames already
    chosen. The search starts from the best pair of frames and adds, one at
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
    K = rows.shape[-1]
    # G_pair[pair_id[a, b]] is the Gram block of motion (a, b); the diagonal points at a zero block
    G_pair = np.concatenate([np.einsum("mri,mrj->mij", rows, rows), np.zeros((1, K, K))])
    pair_id = np.full((n_frames, n_frames), len(idx))
    pair_id[idx[:, 0], idx[:, 1]] = np.arange(len(idx))
    pair_id[idx[:, 1], idx[:, 0]] = np.arange(len(idx))

    floor = min_relative_sv * stick.sv_per_motion  # for one motion; a set of m motions: times sqrt(m)
    first = _pick(*_determined(G_pair[:-1], floor), [])
    chosen = [int(idx[first, 0]), int(idx[first, 1])]
    total = G_pair[first]
    with_chosen = G_pair[pair_id[:, chosen[0]]] + G_pair[pair_id[:, chosen[1]]]  # (N, K, K)
    while len(chosen) < n:
        m = len(chosen) * (len(chosen) + 1) // 2  # motions once one more frame is added
        k = _pick(*_determined(total + with_chosen, floor * np.sqrt(m)), chosen)
        total = total + with_chosen[k]
        with_chosen = with_chosen + G_pair[pair_id[:, k]]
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


# --- 5. conventions and units -----------------------------------------------------------------


@dataclass(frozen=True)
class ConventionReading:
    """One reading of the poses and how well the chain fits it.

    Attributes
    ----------
    robot_inverted : bool
        The robot poses were inverted (read as ``flange_T_base``).
    camera_inverted : bool
        The camera poses were inverted (read as ``target_T_cam``).
    description : str
        The reading in words.
    residual : float
        Normalised robot-world residual of the chain solved for this reading: RMS over frames of
        ``sqrt(angle^2 + (|t| / L)^2)`` of the loop residual (angle in radians, ``L = RMS |t_A|``);
        inf when the reading cannot be solved.
    loop_rot_rms_deg : float
        RMS loop rotation, degrees (inf when unsolved).
    loop_trans_rms_mm : float
        RMS loop translation, millimetres (inf when unsolved).
    """

    robot_inverted: bool
    camera_inverted: bool
    description: str
    residual: float
    loop_rot_rms_deg: float
    loop_trans_rms_mm: float


@dataclass(frozen=True, eq=False)
class ConventionDiagnosis:
    """Outcome of :func:`diagnose_conventions`.

    Attributes
    ----------
    readings : tuple of ConventionReading
        The four readings, best (lowest residual) first. They fit in two pairs that no residual
        can separate: as given and both inverted (``A_i X = Y B_i`` inverted on both sides is
        ``A_i Y = X B_i``: X and Y swap), robot inverted and camera inverted (likewise); the
        order within a pair is noise.
    pitch_ratio : float or None
        Median ratio of camera to robot translation along the screw axes (1 when the units agree,
        1000 for a camera in mm); None when no motion translates along its axis.
    unit_note : str
        The unit check in words.
    camera_in_front_fraction : float
        Fraction of frames whose ``cam_T_target`` puts the target in front of the camera
        (``t_z > 0``, camera z forward, handeye-math.md section 1).
    camera_cheirality : str
        What that says about the camera poses, which decides between the two readings of a pair:
        ``"as given"`` (every target in front of the camera, and every inverted pose has the
        camera behind the board, ``t_z < 0`` in the target frame, as with OpenCV's boards whose
        z points away from the camera), ``"inverted"`` (every target behind the camera: those
        are ``target_T_cam``), or ``"undecided"`` (mixed signs, or a board z towards the camera).
    mistakes : tuple of str
        Codes of the likely mistakes: ``camera_in_mm``, ``robot_in_mm``, ``length_units``,
        ``robot_inverted``, ``camera_inverted``, ``robot_or_camera_inverted``, ``both_inverted``;
        empty when the data read as given.
    verdict : str
        ``"as given"``; ``"undetermined: ..."`` when no reading can be solved (no mistake is claimed,
        :func:`nontrivial_check` says why); or the likely mistakes in words with the residuals.
    """

    readings: tuple[ConventionReading, ...]
    pitch_ratio: float | None
    unit_note: str
    camera_in_front_fraction: float
    camera_cheirality: str
    mistakes: tuple[str, ...]
    verdict: str

    @property
    def ok(self) -> bool:
        """True when the data read as given (no mistake found)."""
        return not self.mistakes


def _pitch_ratio(A: np.ndarray, B: np.ndarray) -> float | None:
    """Median ``pitch_B / pitch_A`` over motions with a usable pitch (section 5), or None."""
    inv = screw_invariants(A, B)
    rms_a = np.sqrt(np.mean(np.sum(A[:, :3, 3] ** 2, axis=-1)))
    rms_b = np.sqrt(np.mean(np.sum(B[:, :3, 3] ** 2, axis=-1)))
    use = (
        inv.has_axis
        & ~inv.near_half_turn
        & (np.abs(inv.pitch_a_m) > PITCH_SIGNAL_RTOL * rms_a)
        & (np.abs(inv.pitch_b_m) > PITCH_SIGNAL_RTOL * rms_b)
    )
    if not use.any():
        return None
    return float(np.median(inv.pitch_b_m[use] / inv.pitch_a_m[use]))


def _near(value: float, target: float) -> bool:
    return target / UNIT_RATIO_TOL <= value <= target * UNIT_RATIO_TOL


def _reading(
    P: np.ndarray, C: np.ndarray, configuration: Configuration, dof: int, robot_inv: bool, camera_inv: bool
) -> ConventionReading:
    words = {
        (False, False): "as given",
        (True, False): "robot poses inverted",
        (False, True): "camera poses inverted",
        (True, True): "robot and camera poses inverted",
    }[(robot_inv, camera_inv)]
    P_r = se3.invert_T(P) if robot_inv else P
    C_r = se3.invert_T(C) if camera_inv else C
    fit = _solve_chain(P_r, C_r, configuration, dof)
    if fit is None:
        return ConventionReading(robot_inv, camera_inv, words, np.inf, np.inf, np.inf)
    rot_deg, trans_mm = loop_residuals(fit[0], fit[1], P_r, C_r, configuration)
    L = length_scale(relative_motions(P_r, C_r, configuration, "all")[0])
    residual = float(np.sqrt(np.mean(np.radians(rot_deg) ** 2 + (trans_mm / 1e3 / L) ** 2)))
    return ConventionReading(
        robot_inverted=robot_inv,
        camera_inverted=camera_inv,
        description=words,
        residual=residual,
        loop_rot_rms_deg=float(np.sqrt(np.mean(rot_deg**2))),
        loop_trans_rms_mm=float(np.sqrt(np.mean(trans_mm**2))),
    )


def diagnose_conventions(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    *,
    dof: int | None = None,
) -> ConventionDiagnosis:
    """Find inverted poses, a swapped configuration or millimetres for metres (handeye-math.md section 5).

    The screw invariants cannot tell conventions apart: inverting every
    robot pose, every camera pose, or swapping the configuration leaves each
    angle and pitch identical (and eye-in-hand read as eye-to-hand is exactly
    the robot poses inverted: ``P Y = X C`` is ``inv(P) X C = Y``). So each
    of the four readings (robot poses as given or inverted, times camera
    poses as given or inverted) is solved (scaled Kronecker, section 3) and
    its normalised robot-world residual ``A_i X = Y B_i`` compared: the true
    reading fits to the noise level.

    Section 5 says the others do not; two of them always fit as well.
    Inverting both sides of ``A_i X = Y B_i`` gives ``A_i^-1 Y = X B_i^-1``,
    the same chain with X and Y swapped, so the readings fit in pairs: as
    given with both inverted, and robot inverted with camera inverted. The
    residuals pick the pair (one side inverted when the given reading's
    residual is ``CONVENTION_RATIO`` times the better one-side reading's,
    and above rounding); the cheirality of the camera poses picks within
    it: a detected target lies in front of the camera (``cam_T_target``
    ``t_z > 0``, camera z forward), so camera poses with the target behind
    the camera in every frame are inverted, and camera poses with the target
    in front and the camera behind the board (OpenCV's board z points away
    from the camera) are not. Otherwise the verdict names both candidates.

    The length unit shows in the pitches, which the conventions do not
    change: camera over robot translation along the screw axes is 1 when
    the units agree and 1000 when the camera poses are in millimetres (on a
    4-DOF robot this needs a change of height). A side found in millimetres
    is rescaled before the readings are compared. Degrees for radians is
    checked at parsing, not here.

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per frame as given, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per frame as given, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand`` as given.
    dof : {6, 4}, optional
        Robot model; ``None`` detects 4 when every rotation is about base z.

    Returns
    -------
    ConventionDiagnosis
        Readings ranked by residual, the pitch ratio, the camera cheirality, the mistakes found
        and the verdict in words (the caller turns a mistake into exit code 2).

    Raises
    ------
    InputError
        On malformed poses or a bad ``dof``.
    """
    P, C = check_pose_pairs(base_T_flange, cam_T_target)
    configuration = Configuration(configuration)
    dof_used, _, _ = _robot_dof(P, dof)
    A, B, _ = relative_motions(P, C, configuration, "all")
    ratio = _pitch_ratio(A, B)
    mistakes: list[str] = []
    parts: list[str] = []
    if ratio is None:
        unit_note = (
            "units not checked: no motion translates along its rotation axis "
            "(on a 4-DOF robot: no change of height)"
        )
    elif _near(ratio, 1.0):
        unit_note = f"units agree (pitch ratio camera/robot {ratio:.3f} along the screw axes)"
    elif _near(ratio, MM_PER_M):
        mistakes.append("camera_in_mm")
        unit_note = (
            f"camera translations look like millimetres given for metres (pitch ratio camera/robot "
            f"{ratio:.1f} along the screw axes)"
        )
        C = se3.make_T(C[:, :3, :3], C[:, :3, 3] / MM_PER_M)
    elif _near(ratio, 1.0 / MM_PER_M):
        mistakes.append("robot_in_mm")
        unit_note = (
            f"robot translations look like millimetres given for metres (pitch ratio robot/camera "
            f"{1.0 / ratio:.1f} along the screw axes)"
        )
        P = se3.make_T(P[:, :3, :3], P[:, :3, 3] / MM_PER_M)
    else:
        mistakes.append("length_units")
        unit_note = (
            f"robot and camera translations disagree by a factor {ratio:.4g} along the screw axes; "
            "check the length units of both"
        )
    if mistakes:
        parts.append(unit_note)

    readings = {
        (r, c): _reading(P, C, configuration, dof_used, r, c) for r in (False, True) for c in (False, True)
    }
    given, both = readings[False, False], readings[True, True]
    one_side = min(readings[True, False].residual, readings[False, True].residual)
    in_front = float(np.mean(C[:, 2, 3] > 0))
    if in_front == 0.0:
        cheirality = "inverted"
    elif in_front == 1.0 and np.all(se3.invert_T(C)[:, 2, 3] < 0):
        cheirality = "as given"
    else:
        cheirality = "undecided"
    other = (
        Configuration.eye_to_hand if configuration is Configuration.eye_in_hand else Configuration.eye_in_hand
    )
    swapped = f"or the set-up is {other.value}, not {configuration.value}"
    fixed = " after the unit fix" if mistakes and mistakes[0] != "length_units" else ""
    contrast = f"residual {one_side:.1e} vs {given.residual:.2g} as given{fixed}"
    if given.residual > max(CONVENTION_RATIO * one_side, RESIDUAL_FLOOR):
        # one side is inverted; the residuals cannot say which, the target's side of the camera can
        if cheirality == "inverted":
            mistakes.append("camera_inverted")
            parts.append(
                "camera poses look inverted (target_T_cam given for cam_T_target: the target lies behind "
                f"the camera in every frame): {contrast}"
            )
        elif cheirality == "as given":
            mistakes.append("robot_inverted")
            parts.append(
                f"robot poses look inverted (flange_T_base given for base_T_flange), {swapped} (the "
                "camera poses put the target in front of the camera and the camera behind the board, "
                f"so they read as cam_T_target): {contrast}"
            )
        else:
            mistakes.append("robot_or_camera_inverted")
            parts.append(
                "robot or camera poses look inverted (flange_T_base given for base_T_flange, or "
                f"target_T_cam for cam_T_target; both fit equally), {swapped}: {contrast}"
            )
    elif cheirality == "inverted" and np.isfinite(given.residual):
        mistakes.append("both_inverted")
        parts.append(
            "robot and camera poses both look inverted (flange_T_base given for base_T_flange and "
            "target_T_cam for cam_T_target): the target lies behind the camera in every frame, and "
            f"only inverting both sides keeps the chain consistent (residual {both.residual:.1e} either way)"
        )
    elif not np.isfinite(given.residual) and not np.isfinite(one_side):
        parts.append("undetermined: no reading of the poses could be solved (see nontrivial_check)")
    return ConventionDiagnosis(
        readings=tuple(sorted(readings.values(), key=lambda rd: rd.residual)),
        pitch_ratio=ratio,
        unit_note=unit_note,
        camera_in_front_fraction=in_front,
        camera_cheirality=cheirality,
        mistakes=tuple(mistakes),
        verdict="; ".join(parts) if parts else "as given",
    )
