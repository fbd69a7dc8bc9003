"""Seeded RANSAC over frames: invariants pre-screen samples, loop residuals score frames (sections 3, 5, 8)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from handeye_cli.core.filter._common import (
    DEFAULT_ANGLE_TOL_DEG,
    DEFAULT_PITCH_TOL_MM,
    RANSAC_CONFIDENCE,
    RANSAC_REFITS,
    RANSAC_SAMPLE_SIZE,
    REASON_MAJORITY,
    _robot_dof,
    _solve_chain,
)
from handeye_cli.core.filter.invariants import PairConsistency, default_lever_arm, pair_consistency
from handeye_cli.core.filter.pairs import motion_pairs
from handeye_cli.core.motions import check_pose_pairs, pair_indices
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve import loop_residuals
from handeye_cli.errors import UnsolvableError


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
        Rotation of each frame's loop residual (docs/errors.md#loop-residual), degrees.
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


def _invariant_tests(checks: PairConsistency) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """Per invariant: words, unit, per-pair failure flags (M,) and per-pair |difference| (M,)."""
    return [
        ("rotation angle differs by", "deg", ~checks.angle_ok, np.abs(checks.angle_diff_deg)),
        ("translation along the screw axis differs by", "mm", ~checks.pitch_ok, np.abs(checks.pitch_diff_mm)),
        ("translation length differs by", "mm", ~checks.norm_ok, np.abs(checks.translation_norm_diff_mm)),
    ]


def _frame_pairs(idx: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Incidence of frames in pairs: per entry (two per pair) its frame, the other frame and the pair,
    sorted by frame, and the start of each frame's entries (``starts[i]:starts[i + 1]``)."""
    frame = np.concatenate([idx[:, 0], idx[:, 1]])
    other = np.concatenate([idx[:, 1], idx[:, 0]])
    pair = np.tile(np.arange(idx.shape[0]), 2)
    order = np.argsort(frame, kind="stable")
    frame, other, pair = frame[order], other[order], pair[order]
    return frame, other, pair, np.searchsorted(frame, np.arange(n + 1))


def _outlier_reason(
    pairs: np.ndarray,
    n_other_inliers: int,
    tests: list[tuple[str, str, np.ndarray, np.ndarray]],
    loop: tuple[float, float],
) -> str:
    """Words for one dropped frame: the invariant most of its motions to inliers fail, else its loop.

    ``pairs`` are the frame's motions to the other inlier frames (indices into the checked pairs).
    """
    k = int(pairs.size)
    if k:
        fail_fraction = [float(np.mean(failed[pairs])) for _, _, failed, _ in tests]
        best = int(np.argmax(fail_fraction))
        if fail_fraction[best] > REASON_MAJORITY:
            words, unit, _, diff = tests[best]
            median = float(np.nanmedian(diff[pairs]))
            return (
                f"inconsistent_motion: {words} a median {median:.2f} {unit} from the robot's "
                f"({fail_fraction[best]:.0%} of its {k} motions to inlier frames fail)"
            )
    return (
        f"loop_residual: {loop[0]:.2f} deg, {loop[1]:.2f} mm against the chain solved from the "
        f"{n_other_inliers} inlier frames (the screw invariants pass on most of its motions)"
    )


#: A frame left out of the consensus fit but within this many tolerances of it is scored again with
#: itself in the fit (see ransac_frames): a residual shrinks by ``1 - h`` when a frame of leverage
#: ``h`` joins the fit, so only a frame that alone determines most of a direction (``h > 2 / 3``)
#: could come back from beyond 3.
READMIT_SCORE = 3.0
#: A frame is an inlier within this many medians of the frames' loop residuals (see ransac_frames):
#: the 99.9 % point of a one-dimensional Gaussian's magnitude, 4.9 medians, rounded up, since a
#: board pose errs mostly in one direction (its tilt, or its depth) and the residual norm then
#: has the tail of one dimension, not of three.
LOOP_MEDIANS = 5.0


class _Scorer:
    """Loop-residual scores of every frame against a chain, in units of the (possibly widened) tolerances."""

    def __init__(
        self,
        P: np.ndarray,
        C: np.ndarray,
        configuration: Configuration,
        angle_tol_deg: float,
        pitch_tol_mm: float,
    ) -> None:
        self.P, self.C, self.configuration = P, C, configuration
        self.given = (angle_tol_deg, pitch_tol_mm)
        self.tol = [angle_tol_deg, pitch_tol_mm]

    def score(self, fit: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(score, rot_deg, trans_mm)`` per frame against the current tolerances."""
        rot_deg, trans_mm = loop_residuals(fit[0], fit[1], self.P, self.C, self.configuration)
        return np.maximum(rot_deg / self.tol[0], trans_mm / self.tol[1]), rot_deg, trans_mm

    def adapted(self, fit: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Scores against tolerances widened to what the frames show (see below)."""
        rot_deg, trans_mm = loop_residuals(fit[0], fit[1], self.P, self.C, self.configuration)
        # The loop residual of a good frame carries the whole chain's noise (a small camera far from
        # the board errs by millimetres in depth): widen each tolerance to what the frames show,
        # LOOP_MEDIANS medians over all frames (the median stands while outliers are fewer than
        # half), never narrower than given.
        self.tol[0] = max(self.given[0], LOOP_MEDIANS * float(np.median(rot_deg)))
        self.tol[1] = max(self.given[1], LOOP_MEDIANS * float(np.median(trans_mm)))
        return np.maximum(rot_deg / self.tol[0], trans_mm / self.tol[1]), rot_deg, trans_mm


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
    """Find the outlier frames by seeded RANSAC (docs/invariants-and-conventions.md#ransac-over-frames).

    Each iteration draws ``RANSAC_SAMPLE_SIZE`` frames. A sample whose
    motions fail the screw invariants (section 5) is rejected unsolved: an
    invariant cannot pass on a frame with a wrong pairing or a bad detection
    except by chance. Otherwise X is solved from the sample (scaled
    Kronecker, section 3; 4-DOF with the unobservable direction removed,
    section 4), Y averaged over it, and every frame scored by its loop
    residual (section 8). The sample with the lowest truncated cost (MSAC)
    wins, X is refitted on its consensus set until that stops changing, and
    the frames within ``angle_tol_deg`` and ``pitch_tol_mm`` of the final
    chain (widened to ``LOOP_MEDIANS`` medians of the frames' residuals) are
    the inliers; a frame just outside (up to ``READMIT_SCORE``) is scored
    again with itself in the fit and kept when it and every inlier then pass.
    The motions are those of :func:`handeye_cli.core.filter.pairs.motion_pairs`
    (every pair up to 100 frames), so memory stays linear in N. The loop residual also catches errors the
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
    lever = default_lever_arm(P, C) if lever_arm_m is None else lever_arm_m
    tolerances = {"angle_tol_deg": angle_tol_deg, "pitch_tol_mm": pitch_tol_mm, "lever_arm_m": lever}
    checks = pair_consistency(P, C, configuration, pairs=motion_pairs(P, configuration), **tolerances)
    scorer = _Scorer(P, C, configuration, angle_tol_deg, pitch_tol_mm)
    best_inliers, drawn = _draw_samples(scorer, dof_used, rng, iterations, tolerances)
    if best_inliers is None or best_inliers.sum() < s:
        raise UnsolvableError(
            f"RANSAC: none of {drawn} samples of {s} frames passed the screw invariants and gave a chain "
            f"that {s} frames agree with (within {angle_tol_deg:g} deg, {pitch_tol_mm:g} mm); loosen "
            "--angle-tol-deg / --pitch-tol-mm, or check the pose pairing and units"
        )
    inliers, result = _refit_consensus(scorer, dof_used, best_inliers)
    inliers, result = _readmit_near_misses(scorer, dof_used, inliers, result)
    sc, rot_deg, trans_mm = result
    n_in = int(inliers.sum())
    if n_in < min_inliers:
        raise UnsolvableError(
            f"RANSAC: only {n_in} of {n} frames agree within {angle_tol_deg:g} deg and {pitch_tol_mm:g} mm "
            f"(--min-inliers {min_inliers}); loosen --angle-tol-deg / --pitch-tol-mm, or check the "
            "pose pairing and units"
        )
    consistency, reasons = _consistency_and_reasons(checks, inliers, rot_deg, trans_mm)
    return FrameFilter(
        inliers=inliers,
        score=sc,
        loop_rot_deg=rot_deg,
        loop_trans_mm=trans_mm,
        consistency=consistency,
        reasons=reasons,
        dof=dof_used,
        iterations=drawn,
    )


def _draw_samples(
    scorer: _Scorer, dof_used: int, rng: np.random.Generator, iterations: int, tolerances: dict[str, Any]
) -> tuple[np.ndarray | None, int]:
    """The MSAC loop: the inlier mask of the best sample (None if none passed) and the samples drawn.

    A sample whose motions fail the screw invariants is rejected unsolved; the loop stops early once
    ``RANSAC_CONFIDENCE`` says a clean sample has been drawn.
    """
    P, C, configuration = scorer.P, scorer.C, scorer.configuration
    n, s = P.shape[0], RANSAC_SAMPLE_SIZE
    all_in_sample = pair_indices(s, "all")
    best_cost, best_inliers = np.inf, None
    needed, drawn = iterations, 0
    while drawn < min(iterations, needed):
        drawn += 1
        sample = rng.choice(n, size=s, replace=False)
        ss = np.sort(sample)  # every motion between the sample's frames passes the invariants
        if not pair_consistency(P[ss], C[ss], configuration, pairs=all_in_sample, **tolerances).passed.all():
            continue
        fit = _solve_chain(P[sample], C[sample], configuration, dof_used)
        if fit is None:
            continue
        sc = scorer.score(fit)[0]
        cost = float(np.sum(np.minimum(sc, 1.0) ** 2))  # MSAC: inliers by residual, outliers by 1
        if cost < best_cost:
            best_cost, best_inliers = cost, sc <= 1.0
            miss = 1.0 - best_inliers.mean() ** s
            if miss <= 0.0:
                needed = 0
            elif miss < 1.0:  # else no frame agrees with this sample, not even its own: keep drawing
                needed = int(min(iterations, np.ceil(np.log(1 - RANSAC_CONFIDENCE) / np.log(miss))))
    return best_inliers, drawn


def _refit_consensus(
    scorer: _Scorer, dof_used: int, inliers: np.ndarray
) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Refit X on the consensus set until it stops changing (at most ``RANSAC_REFITS`` times).

    Returns the inliers of the final chain and its adapted scores (see :meth:`_Scorer.adapted`).
    """
    P, C, configuration = scorer.P, scorer.C, scorer.configuration
    result = None
    for _ in range(RANSAC_REFITS):
        fit = _solve_chain(P[inliers], C[inliers], configuration, dof_used)
        if fit is None:
            break
        result = scorer.adapted(fit)
        refit = result[0] <= 1.0
        if np.array_equal(refit, inliers) or refit.sum() < RANSAC_SAMPLE_SIZE:
            break
        inliers = refit
    if result is None:
        raise UnsolvableError(
            f"RANSAC: the {int(inliers.sum())} consensus frames do not determine X; "
            "add poses rotated about a second axis"
        )
    return result[0] <= 1.0, result


def _readmit_near_misses(
    scorer: _Scorer, dof_used: int, inliers: np.ndarray, result: tuple[Any, ...]
) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Score each near miss again with itself in the fit; keep it when it and every inlier then pass.

    A frame left out of the fit is scored by a residual its own pose did not pull down, while the
    tolerance comes from frames that were in: on small sets that alone can push a good frame out
    (a clean 8-image set lost one and its answer moved by 3.8 mm). A frame whose own leverage is
    below 2/3 cannot come back from beyond READMIT_SCORE, and a real outlier stays out.
    """
    P, C, configuration = scorer.P, scorer.C, scorer.configuration
    for i in np.flatnonzero(~inliers)[np.argsort(result[0][~inliers], kind="stable")]:
        if result[0][i] > READMIT_SCORE:
            break
        trial = inliers.copy()
        trial[i] = True
        fit = _solve_chain(P[trial], C[trial], configuration, dof_used)
        if fit is None:
            continue
        saved = list(scorer.tol)
        again = scorer.adapted(fit)
        if np.all(again[0][trial] <= 1.0):
            inliers, result = trial, again
        else:
            scorer.tol[:] = saved
    return inliers, result


def _consistency_and_reasons(
    checks: PairConsistency, inliers: np.ndarray, rot_deg: np.ndarray, trans_mm: np.ndarray
) -> tuple[np.ndarray, tuple[str, ...]]:
    """Per frame, the fraction of its motions to other inliers that pass the invariants, and the
    reason of each outlier (see :func:`_outlier_reason`)."""
    n, n_in = inliers.size, int(inliers.sum())
    tests = _invariant_tests(checks)
    frame, other, pair, starts = _frame_pairs(checks.index_pairs, n)
    to_inlier = inliers[other]
    counted = np.bincount(frame, weights=to_inlier, minlength=n)
    passing = np.bincount(frame, weights=to_inlier & checks.passed[pair], minlength=n)
    consistency = np.where(counted > 0, passing / np.where(counted > 0, counted, 1.0), np.nan)
    reasons = [""] * n
    for i in np.flatnonzero(~inliers):
        entries = slice(starts[i], starts[i + 1])
        mine = pair[entries][to_inlier[entries]]
        reasons[i] = _outlier_reason(mine, n_in, tests, (float(rot_deg[i]), float(trans_mm[i])))
    return consistency, tuple(reasons)
