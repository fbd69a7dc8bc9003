"""Does the pose set determine X: geometric conditions and singular values (sections 4 and 6)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.filter._common import (
    _X_FRAME,
    DEFAULT_MAX_ANGLE_DEG,
    DEFAULT_MIN_ANGLE_DEG,
    DEFAULT_MIN_RELATIVE_SV,
    MIN_AXIS_SEPARATION_DEG,
    _height_change_rms,
    _motions,
    _robot_dof,
    _translation_basis,
)
from handeye_cli.core.motions import AxisSpread, check_pose_pairs
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve import PARALLEL_SPREAD_DEG
from handeye_cli.core.solve.kronecker import orthonormal_complement, reduced_scaled_system
from handeye_cli.core.solve.vertical import HEIGHT_CHANGE_RTOL, unobservable_direction

#: How the numerical test's failure begins; the others are conditions on the robot motion alone.
SV_FAILURE = "smallest relative singular value"


@dataclass(frozen=True, eq=False)
class NontrivialCheck:
    """Outcome of :func:`nontrivial_check` (docs/invariants-and-conventions.md#solvability).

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
    pairs: str = "auto",
) -> NontrivialCheck:
    """Test whether the pose set determines X (docs/invariants-and-conventions.md#solvability).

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
    pairs : {"auto", "all", "consecutive", "star"}
        Motions to stack; ``auto`` (:func:`handeye_cli.core.filter.pairs.motion_pairs`) is every pair,
        as ``solve`` stacks them, up to 100 frames, and a bounded well-conditioned set beyond.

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
    A, B, idx = _motions(P, C, configuration, pairs)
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
        _, s, Vt = np.linalg.svd(reduced_scaled_system(A, B, Q), full_matrices=False)  # 12 rows, not 12 M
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
            f"{SV_FAILURE} of the scaled Kronecker system is {smallest:.1e}, below "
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
