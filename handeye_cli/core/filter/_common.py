"""Constants and solves shared by the filter modules (docs/invariants-and-conventions.md#solvability).

Poses come in as stacks ``base_T_flange`` (robot, ``(N, 4, 4)``) and ``cam_T_target``
(camera, ``(N, 4, 4)``), metres, with the letters of section 2:

* eye-in-hand: ``X = flange_T_cam``, ``Y = base_T_target``, ``P_i X C_i = Y``;
* eye-to-hand: ``X = base_T_cam``, ``Y = flange_T_target``, ``P_i Y = X C_i``.

On a 4-DOF robot ``t_X`` along the rotation axis is unobservable from motion
(section 4). The solves here leave it at 0, which moves ``Y`` with it and
leaves every loop residual unchanged; the height is fixed later by ``solve``.
"""

from __future__ import annotations

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.filter.pairs import motion_pairs
from handeye_cli.core.motions import AxisSpread, relative_motions, rotation_axis_spread, y_from_x
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve import PARALLEL_SPREAD_DEG
from handeye_cli.core.solve.kronecker import (
    kronecker_from_motions,
    kronecker_system,
    length_scale,
    orthonormal_complement,
)
from handeye_cli.core.solve.vertical import HEIGHT_CHANGE_RTOL, VERTICAL_AXIS_TOL_DEG, unobservable_direction
from handeye_cli.errors import InputError, UnsolvableError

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


def _motions(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    pairs: str | np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`relative_motions` over ``pairs``; None or ``"auto"``: :func:`motion_pairs` (every pair
    up to 100 frames, a bounded set beyond)."""
    if pairs is None or (isinstance(pairs, str) and pairs == "auto"):
        pairs = motion_pairs(base_T_flange, configuration)
    return relative_motions(base_T_flange, cam_T_target, configuration, pairs)


def _solve_chain(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    dof: int,
    pairs: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray] | None:
    """``(X, Y)`` from the scaled Kronecker system over ``pairs`` (default :func:`motion_pairs`: all
    pairs of a small set), or None if undetermined (section 3).

    4-DOF: the unobservable component of ``t_X`` is left out (and 0), and
    without a change of height the vertical row of ``R_X`` is left to the
    SO(3) projection, as :func:`handeye_cli.core.solve.vertical.solve_vertical` does.
    """
    A, B, _ = _motions(base_T_flange, cam_T_target, configuration, pairs)
    fit = _solve_motions(base_T_flange, cam_T_target, A, B, configuration, dof)
    return None if fit is None else fit[:2]


def _solve_motions(
    P: np.ndarray, C: np.ndarray, A: np.ndarray, B: np.ndarray, configuration: Configuration, dof: int
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """``(X, Y, L)`` of the scaled Kronecker system over the motions ``A, B`` of the poses ``P, C``
    (``L`` its length scale, m), or None if undetermined: :func:`_solve_chain` from motions already formed."""
    fixed_rows = None
    Q = None
    if dof == 4:
        u = unobservable_direction(P, configuration)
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
    return X, y_from_x(X, P, C, configuration), sol.length_scale_m


def _scaled_system(A: np.ndarray, B: np.ndarray, Q: np.ndarray, L: float | None = None) -> np.ndarray:
    """Section 3's stacked matrix, translations over ``L`` (default ``RMS |t_A|``), ``t_X`` restricted
    to ``Q``: columns ``[vec R_X; Q^T t_X / L]``, shape ``(12 M, 9 + k)``."""
    M, _ = kronecker_system(A, B, length_scale(A) if L is None else L)
    return np.concatenate([M[:, :9], M[:, 9:] @ Q], axis=1)
