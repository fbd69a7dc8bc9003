"""``handeye solve``: one entry point over every solver (docs/solvers.md).

:func:`solve` checks the poses, decides whether the robot is 6-DOF or
4-DOF (all rotations about base z, section 4), runs the chosen solver and
returns X and Y in our names together with plain-Python diagnostics.

On 4-DOF data only ``kronecker`` is accepted: the Kronecker system with the
unobservable direction removed plus the vertical correction from a known
height is the method of the first paper. The classic solvers are not
defined there (their rotation is ill-posed or their height arbitrary;
section 4 lists what OpenCV returns), and correcting their height afterwards
would not repair a wrong rotation, so :func:`solve` refuses them with a
message naming ``--solver kronecker`` and the height option.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypedDict

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.motions import AxisSpread, check_pose_pairs, rotation_axis_spread
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve import classic, robotworld
from handeye_cli.core.solve.kronecker import solve_kronecker
from handeye_cli.core.solve.sylvester import solve_sylvester
from handeye_cli.core.solve.vertical import VERTICAL_AXIS_TOL_DEG, VerticalConstraint, solve_vertical
from handeye_cli.errors import InputError, UnsolvableError

__all__ = [
    "SOLVERS",
    "AxisSigmas",
    "HandEyeResult",
    "VerticalConstraint",
    "axis_sigmas",
    "loop_residuals",
    "solve",
]

SOLVERS: tuple[str, ...] = (
    "kronecker",
    "tsai",
    "park",
    "horaud",
    "andreff",
    "daniilidis",
    "shah",
    "li",
    "sylvester",
)

#: Robot rotations whose axes spread less than this (deg) count as parallel (one common axis).
PARALLEL_SPREAD_DEG = 1.0
#: The robot must rotate by at least this (deg, from the mean orientation) somewhere.
MIN_ROTATION_DEG = 0.5
#: Two robot poses whose [R | t] entries all agree to this (m, and unitless) are the same pose.
IDENTICAL_TOL = 1e-9

_MOTION_SOLVERS: dict[str, Callable[..., tuple[np.ndarray, np.ndarray, dict[str, Any]]]] = {
    "kronecker": solve_kronecker,
    "tsai": classic.tsai,
    "park": classic.park,
    "horaud": classic.horaud,
    "andreff": classic.andreff,
    "daniilidis": classic.daniilidis,
    "sylvester": solve_sylvester,
}
_ROBOT_WORLD_SOLVERS = {"shah": robotworld.shah, "li": robotworld.li}


@dataclass(frozen=True, eq=False)
class HandEyeResult:
    """Outcome of :func:`solve`.

    Attributes
    ----------
    X : ndarray, shape (4, 4)
        ``flange_T_cam`` (eye-in-hand) or ``base_T_cam`` (eye-to-hand), metres.
    Y : ndarray, shape (4, 4)
        ``base_T_target`` (eye-in-hand) or ``flange_T_target`` (eye-to-hand),
        metres; solved directly by the robot-world solvers, otherwise
        averaged over the poses on SO(3).
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    solver : str
        One of :data:`SOLVERS`.
    dof : int
        6 or 4 (detected, or as given).
    diagnostics : dict
        Plain Python values: the solver's own (e.g. ``raw_orthogonality``,
        ``singular_values``, ``condition_number``, ``rank``,
        ``degenerate_directions`` with words and vectors), plus
        ``axis_spread_deg``, ``common_axis_in_base``, ``flange_z``,
        ``vertical_correction`` (applied, source), ``loop_rot_deg`` and
        ``loop_trans_mm`` per pose and their RMS.
    """

    X: np.ndarray
    Y: np.ndarray
    configuration: Configuration
    solver: str
    dof: int
    diagnostics: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("X", "Y"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def x_name(self) -> str:
        """Frame name of X: ``flange_T_cam`` or ``base_T_cam``."""
        return "flange_T_cam" if self.configuration is Configuration.eye_in_hand else "base_T_cam"

    @property
    def y_name(self) -> str:
        """Frame name of Y: ``base_T_target`` or ``flange_T_target``."""
        return "base_T_target" if self.configuration is Configuration.eye_in_hand else "flange_T_target"


class AxisSigmas(TypedDict):
    """1-sigma per axis of the left frames of X and Y, each (3,): the fields of the results reporting them."""

    sigma_X_deg: np.ndarray
    sigma_X_mm: np.ndarray
    sigma_Y_deg: np.ndarray
    sigma_Y_mm: np.ndarray


def axis_sigmas(covariance: np.ndarray) -> AxisSigmas:
    """:class:`AxisSigmas` of a covariance whose first 12 parameters are ``[dr_X, dt_X, dr_Y, dt_Y]``
    (rad, m; left perturbations), as the refinement, the bundle, the bound and the plan report it."""
    sd = np.sqrt(np.diag(covariance))
    return AxisSigmas(
        sigma_X_deg=np.degrees(sd[:3]),
        sigma_X_mm=1e3 * sd[3:6],
        sigma_Y_deg=np.degrees(sd[6:9]),
        sigma_Y_mm=1e3 * sd[9:12],
    )


def loop_residuals(
    X: np.ndarray,
    Y: np.ndarray,
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-pose closure error of the chain (docs/errors.md#loop-residual).

    Eye-to-hand ``inv(P_i Y) X C_i``; eye-in-hand ``inv(Y) P_i X C_i``; the
    identity for a perfect calibration.

    Parameters
    ----------
    X, Y : ndarray, shape (4, 4)
        As in :class:`HandEyeResult`, metres.
    base_T_flange, cam_T_target : ndarray, shape (N, 4, 4)
        The poses, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.

    Returns
    -------
    rot_deg : ndarray, shape (N,)
        Rotation angle of the loop, degrees.
    trans_mm : ndarray, shape (N,)
        Translation of the loop, millimetres (in the target frame).
    """
    P = np.asarray(base_T_flange, dtype=float)
    C = np.asarray(cam_T_target, dtype=float)
    if Configuration(configuration) is Configuration.eye_to_hand:
        E = se3.invert_T(P @ Y) @ X @ C
    else:
        E = se3.invert_T(Y) @ P @ X @ C
    return np.degrees(se3.rotation_angle(E[:, :3, :3])), 1e3 * np.linalg.norm(E[:, :3, 3], axis=-1)


def _check_poses(base_T_flange: np.ndarray, cam_T_target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shapes, finiteness, rigidity, count and distinctness of the poses."""
    P, C = check_pose_pairs(base_T_flange, cam_T_target)
    n = P.shape[0]
    if n < 3:
        raise UnsolvableError(f"need at least 3 poses, got {n}; add poses rotated about two different axes")
    # identical within IDENTICAL_TOL in every entry of [R | t]: same key after rounding
    keys = np.round(P[:, :3, :].reshape(n, 12) / IDENTICAL_TOL)
    other = np.any(keys != keys[0], axis=1)  # three distinct keys found in two passes: no sort of n rows
    if other.any() and np.any(other & np.any(keys != keys[int(np.argmax(other))], axis=1)):
        return P, C
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    if len(first) < 3:
        origin = first[inverse.reshape(-1)]
        repeat = int(np.nonzero(origin != np.arange(n))[0][0])
        raise UnsolvableError(
            f"only {len(first)} distinct robot poses among {n} (base_T_flange[{repeat}] repeats "
            f"[{int(origin[repeat])}]); at least 3 different poses are needed, "
            "rotated about two different axes"
        )
    return P, C


def _parallel_message(n_poses: int, spread: AxisSpread) -> str:
    return (
        f"all {n_poses - 1} motions rotate about parallel axes (spread {spread.spread_deg:.1f} deg); "
        "a rotation about another axis is needed, or this is a 4-DOF robot: "
        "give --dof 4 and a height constraint"
    )


def _decide_dof(spread: AxisSpread, dof: int | None, n_poses: int) -> int:
    if dof not in (None, 4, 6):
        raise InputError(f"dof: expected 4 or 6, got {dof!r}")
    if spread.max_rotation_deg < MIN_ROTATION_DEG:
        raise UnsolvableError(
            f"the robot never rotates (largest rotation {spread.max_rotation_deg:.2f} deg); rotate the "
            "flange between poses, about two different axes (or about base z on a 4-DOF robot)"
        )
    parallel = spread.spread_deg < PARALLEL_SPREAD_DEG
    if dof == 6:
        if parallel:
            raise UnsolvableError(_parallel_message(n_poses, spread))
        return 6
    if dof == 4:
        if not parallel:
            raise InputError(
                "--dof 4 given, but the robot rotates about several axes "
                f"(spread {spread.spread_deg:.1f} deg); drop --dof 4"
            )
        return 4
    if parallel:
        if spread.axis_tilt_deg > VERTICAL_AXIS_TOL_DEG:
            raise UnsolvableError(_parallel_message(n_poses, spread))
        return 4
    return 6


def _plain(value: Any) -> Any:
    """Numpy scalars and arrays inside dicts and lists to plain Python."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()  # plain Python scalars already (no call per element: 100,000 poses)
    if isinstance(value, np.generic):
        return value.item()
    return value


def solve(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    *,
    solver: str = "kronecker",
    constraints: VerticalConstraint | None = None,
    dof: int | None = None,
    pairs: str | np.ndarray = "all",
) -> HandEyeResult:
    """Solve hand-eye calibration for X and Y (docs/solvers.md).

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose, metres (as the robot reports it, not inverted).
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per pose, metres (as PnP gives it, not inverted).
    configuration : Configuration
        ``eye_in_hand`` (camera on the flange) or ``eye_to_hand`` (camera fixed).
    solver : str
        One of :data:`SOLVERS`.
    constraints : VerticalConstraint, optional
        The known height (and ``target_flat``) for 4-DOF robots; on 6-DOF
        data the height is observable and the constraint is not used (the
        diagnostics say so).
    dof : {6, 4}, optional
        Robot degrees of freedom; ``None`` detects 4 when every rotation is
        about one vertical axis (spread below ``PARALLEL_SPREAD_DEG``).
    pairs : {"all", "consecutive", "star"} or ndarray, shape (M, 2), int
        Motion pairs for the ``A X = X B`` solvers (robot-world solvers use
        absolute poses), or the ``(i, j)`` rows themselves. ``all`` on more than ``ALL_PAIRS_MAX_FRAMES`` poses forms a
        bounded, well-conditioned set of pairs instead (a few per pose, chosen as
        ``filter`` chooses them), so memory and time stay linear in N.

    Returns
    -------
    HandEyeResult
        ``X`` (``flange_T_cam`` or ``base_T_cam``), ``Y`` (``base_T_target`` or
        ``flange_T_target``), ``dof`` and diagnostics.

    Raises
    ------
    InputError
        Unknown solver or dof, wrong shapes, NaN or non-rigid poses, ``--dof 4``
        on data that rotate about several axes, a height for the other
        configuration.
    UnsolvableError
        Fewer than 3 (distinct) poses; no rotation; all rotations about
        parallel axes with 6-DOF claimed (or about a non-vertical axis); a
        4-DOF robot without the height the configuration needs, or with a
        solver other than ``kronecker``.
    """
    configuration = Configuration(configuration)
    if solver not in SOLVERS:
        raise InputError(f"solver: expected one of {', '.join(SOLVERS)}, got {solver!r}")
    P, C = _check_poses(base_T_flange, cam_T_target)
    spread = rotation_axis_spread(P)
    dof_used = _decide_dof(spread, dof, P.shape[0])
    pairs_label = pairs
    if isinstance(pairs, np.ndarray):  # the (i, j) rows, chosen by the caller (motion_pairs, shared)
        n = P.shape[0]
        pairs_label = f"bounded ({len(pairs)} of {n * (n - 1) // 2} pairs)"
    elif pairs == "all":
        from handeye_cli.core.filter.pairs import ALL_PAIRS_MAX_FRAMES, motion_pairs

        n = P.shape[0]
        if n > ALL_PAIRS_MAX_FRAMES:  # n (n - 1) / 2 motions would not fit: 5e9 at 100,000 poses
            pairs = motion_pairs(P, configuration)
            pairs_label = f"bounded ({len(pairs)} of {n * (n - 1) // 2} pairs)"
    vertical_note: dict[str, Any] | None = None
    if dof_used == 4:
        if solver != "kronecker":
            hint = (
                "--target-height-mm"
                if configuration is Configuration.eye_to_hand
                else "--target-z-in-base-mm"
            )
            raise UnsolvableError(
                f"solver {solver!r} is not defined for a 4-DOF robot (all rotations about base z, spread "
                f"{spread.spread_deg:.2f} deg): the camera height is unobservable from motion; "
                f"use --solver kronecker with {hint}"
            )
        X, Y, diagnostics = solve_vertical(P, C, configuration, constraints, pairs=pairs, spread=spread)
    else:
        if solver in _ROBOT_WORLD_SOLVERS:
            X, Y, diagnostics = _ROBOT_WORLD_SOLVERS[solver](P, C, configuration)
        else:
            X, Y, diagnostics = _MOTION_SOLVERS[solver](P, C, configuration, pairs=pairs)
        given = [] if constraints is None else constraints.given()
        vertical_note = {
            "applied": False,
            "reason": "6-DOF motion observes the height" + (f"; {given[0]} not used" if given else ""),
        }
    rot_deg, trans_mm = loop_residuals(X, Y, P, C, configuration)
    diagnostics = dict(diagnostics)
    if vertical_note is not None:
        diagnostics["vertical_correction"] = vertical_note
    diagnostics.update(
        {
            "n_poses": int(P.shape[0]),
            "pairs": pairs_label if solver not in _ROBOT_WORLD_SOLVERS else "absolute",
            "axis_spread_deg": spread.spread_deg,
            "common_axis_in_base": spread.axis_in_base,
            "axis_tilt_deg": spread.axis_tilt_deg,
            "flange_z": spread.flange_z,
            "loop_rot_deg": rot_deg,
            "loop_trans_mm": trans_mm,
            "loop_rot_rms_deg": float(np.sqrt(np.mean(rot_deg**2))),
            "loop_trans_rms_mm": float(np.sqrt(np.mean(trans_mm**2))),
        }
    )
    return HandEyeResult(
        X=X, Y=Y, configuration=configuration, solver=solver, dof=dof_used, diagnostics=_plain(diagnostics)
    )
