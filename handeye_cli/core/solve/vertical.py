"""Robots that rotate about base z only: 4-DOF solve and vertical correction (docs/four-dof.md).

On a SCARA, Delta or 4-R(2-SS) robot every rotation is ``R_P = Rz(phi) R0``
(flange z up: ``R0 = I``; flange z down: ``R0 = Rx(pi)``). Then
``(R_A - I) u = 0`` for the rotation axis ``u`` of every robot motion, so
the component of ``t_X`` along ``u`` never enters ``A X = X B``: it is
unobservable from motion. ``u`` is base z for eye-to-hand (``X =
base_T_cam``) and base z seen from the flange, ``R_P^T e_z``, for eye-in-hand
(``X = flange_T_cam``).

The solve here takes the rotation and the two observable translation
components from the Kronecker system with that direction removed (rank 11),
then fixes the last component from one mechanical number the user knows
(the vertical-component correction of the first paper), never from the null
space.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.motions import AxisSpread, relative_motions, rotation_axis_spread, y_from_x
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve.kronecker import (
    RANK_RTOL,
    kronecker_from_motions,
    length_scale,
    orthonormal_complement,
    solve_translation,
)
from handeye_cli.errors import InputError, UnsolvableError

#: The common rotation axis may deviate this much from base z and still count as vertical (deg).
VERTICAL_AXIS_TOL_DEG = 2.0
#: RMS height change along the axis below this fraction of the motion size counts as none.
HEIGHT_CHANGE_RTOL = 1e-3
#: Board normals (``target_flat``) further than this from their mean are refused (deg).
TARGET_FLAT_TOL_DEG = 5.0

_OPTION = {
    "target_height_m": "--target-height-mm",
    "target_z_in_base_m": "--target-z-in-base-mm",
    "camera_z_on_flange_m": "--camera-z-on-flange-mm",
}
_APPLIES_TO = {
    "target_height_m": Configuration.eye_to_hand,
    "target_z_in_base_m": Configuration.eye_in_hand,
    "camera_z_on_flange_m": Configuration.eye_in_hand,
}


@dataclass(frozen=True)
class VerticalConstraint:
    """What the user knows about heights on a 4-DOF robot (docs/four-dof.md#what-the-user-gives).

    Give exactly one of the three heights (the one that matches the
    configuration) and optionally ``target_flat``.

    Attributes
    ----------
    target_height_m : float, optional
        Eye-to-hand: height of the board origin above the reported TCP origin,
        measured along base z, metres (``h = (R_P Y.t)_z``, signed; the same
        for flange z up or down).
    target_z_in_base_m : float, optional
        Eye-in-hand: z of the board origin in the base frame, metres (``Y.t_z``).
    camera_z_on_flange_m : float, optional
        Eye-in-hand: z of the camera origin in the flange frame, metres (``X.t_z``).
    sigma_m : float, optional
        1-sigma of the given height, metres; propagated into the reported
        uncertainty of the unobservable component. ``None``: not stated.
    target_flat : bool
        The plate is mounted flat: its normal is parallel or antiparallel to
        the flange z axis (eye-to-hand) or to base z (eye-in-hand, board lying
        on a level surface). Fixes the tilt of ``R_X``, not its yaw.
    """

    target_height_m: float | None = None
    target_z_in_base_m: float | None = None
    camera_z_on_flange_m: float | None = None
    sigma_m: float | None = None
    target_flat: bool = False

    def __post_init__(self) -> None:
        given = self.given()
        if len(given) > 1:
            raise InputError(f"give one height, got {len(given)}: {', '.join(_OPTION[k] for k in given)}")
        for key in given:
            if not np.isfinite(getattr(self, key)):
                raise InputError(f"{_OPTION[key]}: expected a finite number, got {getattr(self, key)}")
        if self.sigma_m is not None and not (np.isfinite(self.sigma_m) and self.sigma_m >= 0):
            raise InputError(f"height sigma: expected a finite number >= 0, got {self.sigma_m}")

    def given(self) -> list[str]:
        """Names of the height fields that are set."""
        return [k for k in _OPTION if getattr(self, k) is not None]


def _needed_option(configuration: Configuration) -> str:
    if Configuration(configuration) is Configuration.eye_to_hand:
        return "give --target-height-mm (height of the board origin above the TCP along base z)"
    return "give --target-z-in-base-mm (board origin z in base) or --camera-z-on-flange-mm"


def missing_constraint_message(configuration: Configuration, spread: AxisSpread) -> str:
    """The one-line reason why a 4-DOF solve needs a height, naming the option."""
    return (
        f"4-DOF robot (all rotations about base z, spread {spread.spread_deg:.2f} deg): "
        f"the camera height is unobservable from motion; {_needed_option(configuration)}"
    )


def unobservable_direction(base_T_flange: np.ndarray, configuration: Configuration) -> np.ndarray:
    """Direction of ``t_X`` that motion cannot fix on a 4-DOF robot (docs/four-dof.md#the-unobservable-height).

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.

    Returns
    -------
    ndarray, shape (3,)
        Unit vector: base z in base (eye-to-hand, ``t`` of ``base_T_cam``), or
        base z in the flange frame, the mean of ``R_P^T e_z`` (eye-in-hand,
        ``t`` of ``flange_T_cam``; ``+e_z`` flange up, ``-e_z`` flange down).
    """
    if Configuration(configuration) is Configuration.eye_to_hand:
        return np.array([0.0, 0.0, 1.0])
    u = np.asarray(base_T_flange, dtype=float)[:, 2, :3].mean(axis=0)  # rows R_P^T e_z
    result: np.ndarray = u / np.linalg.norm(u)
    return result


def check_vertical_axis(spread: AxisSpread) -> None:
    """Refuse 4-DOF handling when the common axis is not base z.

    Raises
    ------
    UnsolvableError
        If the axis is more than ``VERTICAL_AXIS_TOL_DEG`` from base z.
    """
    if spread.axis_tilt_deg > VERTICAL_AXIS_TOL_DEG:
        raise UnsolvableError(
            f"4-DOF handling expects rotations about base z, but the common axis is "
            f"{spread.axis_tilt_deg:.1f} deg from it; check the base frame of the robot poses"
        )


def flat_target_rotation(
    R_X: np.ndarray, cam_T_target: np.ndarray, u: np.ndarray
) -> tuple[np.ndarray, float]:
    """Correct the tilt of ``R_X`` from a flat-mounted plate (docs/four-dof.md#plate-mounted-flat).

    Every view gives ``R_X^T u = +/- R_C e_z``: the unobservable axis ``u``
    seen by the camera is the board normal. The mean normal replaces
    ``R_X^T u`` by the smallest rotation of ``R_X``; the yaw is kept.

    Parameters
    ----------
    R_X : ndarray, shape (3, 3)
        Rotation of X from the motion solve.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per pose, metres.
    u : ndarray, shape (3,)
        Unobservable direction (see :func:`unobservable_direction`).

    Returns
    -------
    R : ndarray, shape (3, 3)
        Corrected rotation with ``R^T u`` equal to the mean board normal.
    spread_deg : float
        Largest angle of a single view's normal from the mean, degrees.

    Raises
    ------
    InputError
        When the normals disagree by more than ``TARGET_FLAT_TOL_DEG``: the
        plate is not mounted flat.
    """
    normals = np.asarray(cam_T_target, dtype=float)[:, :3, 2]  # R_C e_z per view
    g0 = R_X.T @ u
    mean = normals.sum(axis=0)
    g = np.sign(mean @ g0) * mean / np.linalg.norm(mean)
    spread = float(np.degrees(np.max(np.arccos(np.clip(np.abs(normals @ g), -1.0, 1.0)))))
    if spread > TARGET_FLAT_TOL_DEG:
        raise InputError(
            f"target_flat: the board normal varies by {spread:.1f} deg across views; "
            "the plate is not mounted flat, drop --target-flat"
        )
    axis = np.cross(g, g0)
    angle = np.arctan2(np.linalg.norm(axis), g @ g0)
    n = np.linalg.norm(axis)
    Q = se3.matrix_from_rotvec(axis / n * angle) if n > 0 else np.eye(3)  # Q g = g0
    return R_X @ Q, spread


def vertical_offset(
    R_X: np.ndarray,
    t_perp: np.ndarray,
    u: np.ndarray,
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    constraint: VerticalConstraint,
) -> tuple[float, float, str]:
    """The component ``s`` of ``t_X = t_perp + s u`` from the user's height (section 4).

    Eye-to-hand, board height ``h`` above the TCP: the board origin's base z
    from the robot, ``P_i.t_z + h``, equals that from the camera,
    ``X.t_z + (R_X C_i.t)_z``. Eye-in-hand, board z in base: ``Y.t_z =
    P_i.t_z + (R_Pi t_X)_z + (R_Pi R_X C_i.t)_z`` solved for ``s`` in least
    squares over the poses (the mean formula of section 4 for flange z up or
    down); camera z on the flange: ``X.t_z`` directly.

    Parameters
    ----------
    R_X : ndarray, shape (3, 3)
        Rotation of X.
    t_perp : ndarray, shape (3,)
        Observable part of ``t_X`` (orthogonal to ``u``), metres.
    u : ndarray, shape (3,)
        Unobservable direction, unit.
    base_T_flange, cam_T_target : ndarray, shape (N, 4, 4)
        The poses, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    constraint : VerticalConstraint
        Carries the height matching ``configuration``.

    Returns
    -------
    s : float
        Offset along ``u``, metres.
    scatter_m : float
        Standard error of ``s`` from the spread of the per-pose values, metres.
    source : str
        Name of the constraint field used.

    Raises
    ------
    UnsolvableError
        When ``u`` is orthogonal to flange z and only the camera height is given.
    """
    P = np.asarray(base_T_flange, dtype=float)
    C = np.asarray(cam_T_target, dtype=float)
    R_P, t_P, t_C = P[:, :3, :3], P[:, :3, 3], C[:, :3, 3]
    n = P.shape[0]
    if constraint.target_height_m is not None:
        per_pose = t_P[:, 2] + constraint.target_height_m - (t_C @ R_X.T)[:, 2] - t_perp[2]
        k = np.full(n, u[2])
        source = "target_height_m"
    elif constraint.target_z_in_base_m is not None:
        per_pose = (
            constraint.target_z_in_base_m
            - t_P[:, 2]
            - (R_P @ t_perp)[:, 2]
            - np.einsum("nj,jk,nk->n", R_P[:, 2, :], R_X, t_C)
        )
        k = R_P[:, 2, :] @ u  # (R_Pi u)_z
        source = "target_z_in_base_m"
    else:
        if abs(u[2]) < 0.1:
            raise UnsolvableError(
                "--camera-z-on-flange-mm: the unobservable direction is nearly orthogonal to flange z; "
                "give --target-z-in-base-mm instead"
            )
        per_pose = np.full(n, (constraint.camera_z_on_flange_m - t_perp[2]))
        k = np.full(n, u[2])
        source = "camera_z_on_flange_m"
    s = float(k @ per_pose / (k @ k))
    resid = per_pose - s * k
    scatter = float(np.sqrt(resid @ resid / max(n - 1, 1) / (k @ k)))
    return s, scatter, source


def solve_vertical(
    base_T_flange: np.ndarray,
    cam_T_target: np.ndarray,
    configuration: Configuration,
    constraint: VerticalConstraint | None,
    *,
    pairs: str | np.ndarray = "all",
    spread: AxisSpread | None = None,
    rank_rtol: float = RANK_RTOL,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Full 3D hand-eye solution for a 4-DOF robot (docs/four-dof.md#solve-with-the-direction-removed).

    1. Kronecker system with the unobservable direction ``u`` of ``t_X``
       removed (rank 11): ``R_X`` and the two observable components of
       ``t_X``. Without a change of height along ``u`` the row of ``R_X``
       along ``u`` is left to the SO(3) projection.
    2. Optional plate-flat tilt correction of ``R_X``; ``t_X`` re-solved.
    3. Vertical correction: the component along ``u`` from the user's height.
    4. ``Y`` averaged over the poses.

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose, metres; rotations ``Rz(phi) R0``.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per pose, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    constraint : VerticalConstraint or None
        The known height (and ``target_flat``).
    pairs : {"all", "consecutive", "star"} or ndarray, shape (M, 2)
        Motion pairs, or the (i, j) rows chosen by the caller.
    spread : AxisSpread, optional
        From :func:`handeye_cli.core.motions.rotation_axis_spread`, if already computed.
    rank_rtol : float
        Relative singular-value cut-off of the scaled system.

    Returns
    -------
    X : ndarray, shape (4, 4)
        ``flange_T_cam`` (eye-in-hand) or ``base_T_cam`` (eye-to-hand), metres.
    Y : ndarray, shape (4, 4)
        ``base_T_target`` (eye-in-hand) or ``flange_T_target`` (eye-to-hand), metres.
    diagnostics : dict
        Kronecker diagnostics plus ``unobservable_direction``,
        ``height_change_rms_mm``, ``vertical_correction`` and ``target_flat``.

    Raises
    ------
    UnsolvableError
        Without the height the configuration needs (the message names the
        option); when the common axis is not base z; when the motions are all
        screws about one vertical line (yaw and position of X not fixed).
    InputError
        When a height for the other configuration is given, or ``target_flat``
        contradicts the data.
    """
    configuration = Configuration(configuration)
    spread = rotation_axis_spread(base_T_flange) if spread is None else spread
    check_vertical_axis(spread)
    constraint = VerticalConstraint() if constraint is None else constraint
    for key in constraint.given():
        if _APPLIES_TO[key] is not configuration:
            raise InputError(
                f"{_OPTION[key]} applies to {_APPLIES_TO[key].value}, not {configuration.value}; "
                f"{_needed_option(configuration)}"
            )
    if not constraint.given():
        raise UnsolvableError(missing_constraint_message(configuration, spread))

    A, B, _ = relative_motions(base_T_flange, cam_T_target, configuration, pairs)
    u = unobservable_direction(base_T_flange, configuration)
    Q = orthonormal_complement(u)
    x_frame = "base" if configuration is Configuration.eye_to_hand else "flange"
    L = length_scale(A)
    height_rms = float(np.sqrt(np.mean((A[:, :3, 3] @ u) ** 2)))
    no_height = height_rms <= HEIGHT_CHANGE_RTOL * L
    sol = kronecker_from_motions(
        A,
        B,
        translation_basis=Q,
        fixed_rotation_rows=u if no_height else None,
        rank_rtol=rank_rtol,
        x_frame=x_frame,
    )
    n_solved = sol.diagnostics["solved_unknowns"]
    if sol.diagnostics["solved_rank"] < n_solved:
        raise UnsolvableError(
            f"4-DOF motions leave X undetermined (rank {sol.diagnostics['solved_rank']} of {n_solved}): "
            "all motions turn about one vertical line; rotate about a second vertical axis "
            "(move the flange horizontally between rotations)"
        )
    R = sol.R
    diagnostics = dict(sol.diagnostics)
    diagnostics["unobservable_direction"] = {"frame": x_frame, "vector": [float(c) for c in u]}
    diagnostics["height_change_rms_mm"] = 1e3 * height_rms
    if no_height:
        diagnostics["degenerate_directions"] = [
            *diagnostics["degenerate_directions"],
            {
                "description": "no change of height: the row of R_X along the vertical comes from the "
                "SO(3) projection alone (raw orthogonality is not a quality signal)",
                "vector": [float(c) for c in u],
            },
        ]
    if constraint.target_flat:
        R, flat_spread = flat_target_rotation(R, cam_T_target, u)
        diagnostics["target_flat"] = {
            "applied": True,
            "normal_spread_deg": flat_spread,
            "tilt_change_deg": float(np.degrees(se3.rotation_distance(sol.R, R))),
        }
        t_perp = solve_translation(A, B, R, Q, rank_rtol)
    else:
        diagnostics["target_flat"] = {"applied": False}
        t_perp = sol.t
    s, scatter, source = vertical_offset(R, t_perp, u, base_T_flange, cam_T_target, configuration, constraint)
    sigma = constraint.sigma_m
    diagnostics["vertical_correction"] = {
        "applied": True,
        "source": source,
        "value_m": float(getattr(constraint, source)),
        "sigma_m": None if sigma is None else float(sigma),
        "offset_along_direction_m": s,
        "scatter_m": scatter,
        "offset_sigma_m": None if sigma is None else float(np.hypot(sigma, scatter)),
    }
    diagnostics["degenerate_directions"] = [
        *diagnostics["degenerate_directions"],
        {
            "description": f"t_X along the rotation axis ({x_frame} frame): unobservable from motion, "
            f"fixed by {source}",
            "vector": [float(c) for c in u],
        },
    ]
    X = se3.make_T(R, t_perp + s * u)
    return X, y_from_x(X, base_T_flange, cam_T_target, configuration), diagnostics
