"""Calibration poses to visit, chosen by the accuracy they predict (docs/solvers.md#planning).

The planning of the first paper: ideal poses spread over the workspace, a
small random rotation and a larger translation near each, only poses that
show the board and that together admit a nontrivial solution. Here the
choice among the poses near the ideal ones is made by the covariance the
calibration would have, so that the plan is the one that predicts the
smallest error:

1. a lattice over the workspace (parallel4: x, y, z in the cylinder and the
   yaw range; arm6: camera positions on the spherical cap of viewing
   directions around the board normal at the distance range, and a roll
   about the optical axis), kept where every camera sees the whole board
   with a margin at a usable angle; the ideal poses are its farthest-point
   spread (the first ideal is the lattice point farthest from the lattice's
   mean), one per pose to plan;
2. candidates near each ideal pose: a translation uniform in a ball of half
   the ideal spacing and a small rotation (yaw for 4-DOF; tilt of the
   viewing direction and roll for 6-DOF), kept under the same view tests;
3. the information each candidate adds about X and Y: the Jacobian of its
   noise-free predicted corners (every camera of the rig, through the rough
   X and Y) with respect to left perturbations of X, Y and of the pose's own
   robot correction (x, y, z, yaw on a 4-DOF robot), whitened by the corner
   and robot sigmas, with the robot correction marginalised (Schur
   complement). This is the linearisation of the reprojection refinement
   (:mod:`handeye_cli.core.solve.bundle`), so the predicted covariance is
   the one that refinement reports; 4-DOF adds the known height's row;
4. a greedy choice, one candidate per ideal pose, each step adding the one
   that minimises the trace of the predicted covariance of X's translation;
   so any first k poses of the plan are themselves a good plan;
5. :func:`handeye_cli.core.filter.nontrivial_check` on the chosen poses.

Steps 1 and 2 (views, lattice, candidates) are :mod:`handeye_cli.core.plan_workspace`.

Transforms follow docs/frames.md#the-two-configurations: eye-to-hand ``X = base_T_cam``,
``Y = flange_T_target``; eye-in-hand ``X = flange_T_cam``,
``Y = base_T_target``; ``P = base_T_flange``, ``C = cam0_T_target``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import chain, se3
from handeye_cli.core import simulate as sim
from handeye_cli.core.filter import NontrivialCheck, nontrivial_check
from handeye_cli.core.names import Configuration
from handeye_cli.core.plan_workspace import (  # noqa: F401  (farthest_points, view_check: part of this API)
    DEFAULT_MARGIN_PX,
    DEFAULT_MAX_VIEW_ANGLE_DEG,
    draw_candidates,
    farthest_points,
    view_check,
    workspace_lattice,
)
from handeye_cli.core.solve import axis_sigmas
from handeye_cli.core.solve.vertical import VerticalConstraint
from handeye_cli.errors import InputError, UnsolvableError

#: Candidates drawn over all ideal poses.
DEFAULT_CANDIDATES = 400
#: Weak prior on X and Y (rad, m) that keeps the greedy's first covariances finite; not in the result.
PRIOR_SIGMA = 1.0
#: Central-difference step of the corner Jacobian (rad, m).
FD_STEP = 1e-6


@dataclass(frozen=True, kw_only=True)
class PlanNoise:
    """Expected measurement noise, 1-sigma per axis (SI).

    Attributes
    ----------
    corner_sigma_px : float
        Detected corner, per image axis, px.
    robot_sigma_m : float
        Reported flange position, per axis, metres.
    robot_sigma_rad : float
        Reported flange rotation, per axis (the yaw on a 4-DOF robot), radians.
    """

    corner_sigma_px: float
    robot_sigma_m: float
    robot_sigma_rad: float

    def __post_init__(self) -> None:
        for name in ("corner_sigma_px", "robot_sigma_m", "robot_sigma_rad"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"{name}: expected a positive number, got {value}")


@dataclass(frozen=True, eq=False)
class Plan:
    """Outcome of :func:`plan_poses`.

    Attributes
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per planned pose, metres, in the greedy's order.
    cam_T_target : ndarray, shape (N, 4, 4)
        Predicted board pose in cam0 per planned pose (through the rough X and Y), metres.
    ideal_base_T_flange : ndarray, shape (N, 4, 4)
        The ideal pose each planned pose was drawn near, metres.
    view_angle_deg : ndarray, shape (N,)
        Largest angle over the cameras between the board normal and the ray to the camera, degrees.
    border_px : ndarray, shape (N,)
        Smallest distance over the cameras of a projected corner from the image border, px.
    covariance : ndarray, shape (12, 12)
        Predicted covariance of ``[dr_X (rad), dt_X (m), dr_Y (rad), dt_Y (m)]`` (left perturbations,
        as :class:`handeye_cli.core.solve.bundle.BundleResult`).
    sigma_X_deg, sigma_X_mm, sigma_Y_deg, sigma_Y_mm : ndarray, shape (3,)
        Predicted 1-sigma per axis of the left frame of X and of Y.
    x_trans_sigma_mm_after : ndarray, shape (N,)
        Predicted ``sqrt(trace)`` of X's translation covariance after the first k + 1 poses, mm; NaN
        while the poses so far do not determine X.
    check : NontrivialCheck
        The nontrivial-solution test of the planned poses (docs/invariants-and-conventions.md#solvability).
    n_drawn : int
        Candidates drawn (ideal poses included).
    n_not_in_view : int
        Candidates dropped because a camera does not see every corner with the margin.
    n_view_angle : int
        Candidates dropped because the board is seen too obliquely.
    """

    base_T_flange: np.ndarray
    cam_T_target: np.ndarray
    ideal_base_T_flange: np.ndarray
    view_angle_deg: np.ndarray
    border_px: np.ndarray
    covariance: np.ndarray
    sigma_X_deg: np.ndarray
    sigma_X_mm: np.ndarray
    sigma_Y_deg: np.ndarray
    sigma_Y_mm: np.ndarray
    x_trans_sigma_mm_after: np.ndarray
    check: NontrivialCheck
    n_drawn: int
    n_not_in_view: int
    n_view_angle: int


# --- predicted information ----------------------------------------------------------------------


def _robot_correction(xi: np.ndarray, dof: int) -> np.ndarray:
    """``[w | d]`` (6,) from the robot correction's parameters: 6, or ``[d_x, d_y, d_z, yaw]`` on 4-DOF."""
    if dof == 6:
        return xi
    return np.array([0.0, 0.0, xi[3], xi[0], xi[1], xi[2]])


def pose_information(sc: sim.Scenario, base_T_flange: np.ndarray, noise: PlanNoise, dof: int) -> np.ndarray:
    """What each pose tells about X and Y: its Fisher information, robot correction marginalised.

    The Jacobian of the pose's whitened corner residuals (every camera) with
    respect to ``p = [dr_X, dt_X, dr_Y, dt_Y]`` and its robot correction
    ``xi`` (central differences at the rough X and Y), split ``J = [J_p, J_xi]``;
    with the robot prior ``Sigma_xi^-1``: ``I = J_p^T J_p - J_p^T J_xi
    (J_xi^T J_xi + Sigma_xi^-1)^-1 J_xi^T J_p`` (docs/solvers.md#planning).

    Parameters
    ----------
    sc : Scenario
        Rough X and Y (``truth``), cameras, rig and board.
    base_T_flange : ndarray, shape (M, 4, 4)
        Flange in base per pose, metres.
    noise : PlanNoise
        Corner and robot 1-sigma.
    dof : {6, 4}
        4: the robot correction is x, y, z and yaw.

    Returns
    -------
    ndarray, shape (M, 12, 12)
        Information matrix per pose, in rad^-2 and m^-2.
    """
    P = np.asarray(base_T_flange, dtype=float)
    obj = sc.board.object_points()
    k = 6 if dof == 6 else 4
    rob_sigma = np.repeat([noise.robot_sigma_rad, noise.robot_sigma_m], 3)
    if dof == 4:
        rob_sigma = np.array([*rob_sigma[3:], rob_sigma[2]])  # [d_x, d_y, d_z, yaw] as in bundle.py

    def corners(delta: np.ndarray) -> np.ndarray:
        X, Y = chain.perturb(sc.X, delta[:6]), chain.perturb(sc.Y, delta[6:12])
        C0 = chain.cam_T_target(sc.configuration, X, Y, chain.perturb(P, _robot_correction(delta[12:], dof)))
        uv = []
        for cam, cam0_T_cam in zip(sc.cameras, sc.cam0_T_cams, strict=True):
            pts = se3.apply_T(se3.invert_T(cam0_T_cam) @ C0, obj)
            uv.append(cam.project(pts.reshape(-1, 3)).reshape(len(P), -1))
        return np.concatenate(uv, axis=1)

    n_par = 12 + k
    J = np.empty((len(P), corners(np.zeros(n_par)).shape[1], n_par))
    for j in range(n_par):
        step = np.zeros(n_par)
        step[j] = FD_STEP
        J[:, :, j] = (corners(step) - corners(-step)) / (2 * FD_STEP)
    J /= noise.corner_sigma_px
    Jp, Jxi = J[:, :, :12], J[:, :, 12:]
    A = np.einsum("mri,mrj->mij", Jp, Jp)
    B = np.einsum("mri,mrj->mij", Jp, Jxi)
    D = np.einsum("mri,mrj->mij", Jxi, Jxi) + np.diag(rob_sigma**-2)
    result: np.ndarray = A - B @ np.linalg.solve(D, np.swapaxes(B, 1, 2))
    return result


def height_information(
    sc: sim.Scenario, base_T_flange: np.ndarray, constraint: VerticalConstraint | None, dof: int
) -> np.ndarray:
    """Information of the known height on a 4-DOF robot (docs/four-dof.md#in-the-refinement), (12, 12).

    Its row is the gradient of the height the refinement compares with the
    given one, over its sigma: eye-to-hand ``(R_P Y.t)_z``, eye-in-hand
    ``Y.t_z`` (``target_z_in_base_m``) or ``X.t_z`` (``camera_z_on_flange_m``).
    Zero on a 6-DOF robot, which sees the height.

    Raises
    ------
    InputError
        On a 4-DOF robot without the height this configuration needs, or without its sigma.
    """
    info = np.zeros((12, 12))
    if dof == 6:
        return info
    keys = {
        Configuration.eye_to_hand: ("target_height_m",),
        Configuration.eye_in_hand: ("target_z_in_base_m", "camera_z_on_flange_m"),
    }[sc.configuration]
    given = [] if constraint is None else constraint.given()
    if constraint is None or not given or given[0] not in keys or not constraint.sigma_m:
        raise InputError(
            f"a 4-DOF robot ({sc.configuration.value}) cannot see the camera height: the plan needs "
            f"constraints.{' or constraints.'.join(keys)} with its sigma_m (docs/four-dof.md#what-the-user-gives)"
        )
    g = np.zeros(12)
    if given[0] == "target_height_m":
        g[9:12] = np.asarray(base_T_flange, dtype=float)[0, 2, :3]  # d (R_P t_Y)_z / d t_Y, any pose
    elif given[0] == "target_z_in_base_m":
        g[11] = 1.0
    else:
        g[5] = 1.0
    g /= constraint.sigma_m
    return np.outer(g, g)


def _covariance(info: np.ndarray) -> np.ndarray | None:
    """``inv(info)``, or None when a direction is not determined."""
    eig = np.linalg.eigvalsh(info)
    if not eig[0] > 1e-12 * eig[-1]:
        return None
    return np.linalg.inv(info)


def predicted_covariance(
    sc: sim.Scenario,
    base_T_flange: np.ndarray,
    noise: PlanNoise,
    *,
    dof: int,
    constraint: VerticalConstraint | None = None,
) -> np.ndarray:
    """Predicted covariance of X and Y from any poses, at the given noise (section 9).

    Parameters
    ----------
    sc : Scenario
        Rough X and Y, cameras, rig and board.
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose, metres.
    noise : PlanNoise
        Corner and robot 1-sigma.
    dof : {6, 4}
        Robot degrees of freedom.
    constraint : VerticalConstraint, optional
        4-DOF (required): the known height and its ``sigma_m``.

    Returns
    -------
    ndarray, shape (12, 12)
        Of ``[dr_X (rad), dt_X (m), dr_Y (rad), dt_Y (m)]``, left perturbations.

    Raises
    ------
    InputError
        On a 4-DOF robot without the height.
    UnsolvableError
        When the poses do not determine X and Y.
    """
    P = np.asarray(base_T_flange, dtype=float)
    total = pose_information(sc, P, noise, dof).sum(axis=0) + height_information(sc, P, constraint, dof)
    cov = _covariance(total)
    if cov is None:
        raise UnsolvableError(f"the {len(P)} poses do not determine X and Y (the information is singular)")
    return cov


def _trans_trace(cov: np.ndarray) -> np.ndarray:
    result: np.ndarray = np.trace(cov[..., 3:6, 3:6], axis1=-2, axis2=-1)
    return result


def plan_poses(
    sc: sim.Scenario,
    n_poses: int,
    rng: np.random.Generator,
    noise: PlanNoise,
    *,
    constraint: VerticalConstraint | None = None,
    n_candidates: int = DEFAULT_CANDIDATES,
    margin_px: float = DEFAULT_MARGIN_PX,
    max_view_angle_deg: float = DEFAULT_MAX_VIEW_ANGLE_DEG,
) -> Plan:
    """Plan ``n_poses`` calibration poses that minimise the predicted error of X (module docstring).

    Parameters
    ----------
    sc : Scenario
        Robot workspace (parallel4: cylinder and yaw range; arm6: distance range and view cone),
        rough X and Y (``truth``), cameras, rig and board.
    n_poses : int
        Poses to plan, at least 3.
    rng : numpy.random.Generator
        Seeded; draws the candidates near the ideal poses.
    noise : PlanNoise
        Expected corner and robot 1-sigma.
    constraint : VerticalConstraint, optional
        4-DOF (required): the known height and its ``sigma_m``.
    n_candidates : int
        Candidates drawn in all, at least ``n_poses`` (the ideal poses count).
    margin_px : float
        Every corner at least this far inside every image, px.
    max_view_angle_deg : float
        Board normal within this of the ray to every camera, degrees.

    Returns
    -------
    Plan
        The poses in the greedy's order, their predicted board views, the predicted covariance of X
        and Y and the nontrivial-solution test.

    Raises
    ------
    InputError
        On fewer than 3 poses, fewer candidates than poses, a bad margin or angle, a 4-DOF robot
        without the height.
    UnsolvableError
        When fewer than ``n_poses`` lattice poses show the board, or the planned poses cannot
        determine X.
    """
    if n_poses < 3:
        raise InputError(f"--poses: at least 3 poses are needed, got {n_poses}")
    if n_candidates < n_poses:
        raise InputError(f"--candidates: expected at least --poses ({n_poses}), got {n_candidates}")
    if not (np.isfinite(margin_px) and margin_px >= 0):
        raise InputError(f"--margin-px: expected a number >= 0, got {margin_px}")
    if not 0 < max_view_angle_deg <= 90:
        raise InputError(f"--max-view-angle-deg: expected 0 to 90, got {max_view_angle_deg}")
    dof = 4 if sc.robot.kind == "parallel4" else 6
    ws, lattice = workspace_lattice(sc)

    def usable(q: np.ndarray) -> tuple[np.ndarray, ...]:
        P = ws.poses(q)
        C = chain.cam_T_target(sc.configuration, sc.X, sc.Y, P)
        in_view, angle_ok, angle, border = view_check(
            sc, C, margin_px=margin_px, max_view_angle_deg=max_view_angle_deg
        )
        return P, C, in_view, angle_ok, angle, border

    _, _, in_view, angle_ok, _, _ = usable(lattice)
    seen = lattice[in_view & angle_ok]
    if len(seen) < n_poses:
        raise UnsolvableError(
            f"only {len(seen)} of {len(lattice)} workspace lattice poses show the whole board to every "
            f"camera ({margin_px:g} px margin, view angle up to {max_view_angle_deg:g} deg), {n_poses} "
            "needed; plan fewer --poses, lower --margin-px, or move the camera"
        )
    ideal_q = seen[farthest_points(seen * ws.scale, n_poses)]
    q, owner = draw_candidates(ws, ideal_q, n_candidates, rng)
    P, C, in_view, angle_ok, angle, border = usable(q)
    keep = in_view & angle_ok
    info = pose_information(sc, P[keep], noise, dof)
    height = height_information(sc, P, constraint, dof)
    owner_kept = owner[keep]

    prior = np.eye(12) / PRIOR_SIGMA**2
    total = height
    # every ideal pose is a candidate of its own that passed the view tests, so one is always left
    free = np.ones(len(owner_kept), dtype=bool)
    chosen: list[int] = []
    after = []
    while len(chosen) < n_poses:
        options = np.flatnonzero(free)
        score = _trans_trace(np.linalg.inv(total + prior + info[options]))
        pick = int(options[np.argmin(score)])
        chosen.append(pick)
        total = total + info[pick]
        free &= owner_kept != owner_kept[pick]
        so_far = _covariance(total)
        after.append(np.nan if so_far is None else 1e3 * np.sqrt(_trans_trace(so_far)))

    rows = np.flatnonzero(keep)[chosen]
    cov = _covariance(total)
    if cov is None:
        raise UnsolvableError(
            f"the {n_poses} planned poses do not determine X and Y (the information is singular)"
        )
    check = nontrivial_check(P[rows], C[rows], sc.configuration, dof=dof)
    if not check.ok:
        raise UnsolvableError(f"the planned poses cannot determine X: {'; '.join(check.failures)}")
    return Plan(
        base_T_flange=P[rows],
        cam_T_target=C[rows],
        ideal_base_T_flange=ws.poses(ideal_q)[owner[rows]],
        view_angle_deg=angle[rows],
        border_px=border[rows],
        covariance=cov,
        **axis_sigmas(cov),
        x_trans_sigma_mm_after=np.array(after),
        check=check,
        n_drawn=len(q),
        n_not_in_view=int((~in_view).sum()),
        n_view_angle=int((in_view & ~angle_ok).sum()),
    )
