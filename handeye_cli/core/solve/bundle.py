"""Refinement on the reprojection error of the board corners, with motion-error compensation.

handeye-math.md section 9: the maximum-likelihood estimate when both the
corners and the robot are noisy. Unknowns, all as small corrections around a
start (left perturbations ``R = exp(dr) R0``, ``t = t0 + dt``, the convention
of :mod:`handeye_cli.core.solve.refine`):

* X and Y (6 + 6);
* ``cam0_T_camK`` of every further rig camera (6 each) when ``estimate_rig``;
* the observable directions of a systematic robot model
  (:mod:`handeye_cli.core.solve.systematic`), when one is chosen;
* a correction of every robot pose, ``P_i = [exp(w_i) R'_i | t'_i + d_i]``
  after the systematic model is undone: 6 per pose on a 6-DOF arm, only
  ``d_i`` and the yaw on a 4-DOF robot (4 per pose; section 4).

Residuals, each whitened by its 1-sigma:

* every corner of every camera: ``project(camK_T_target_i p_j) - uv``, with
  ``cam0_T_target_i = inv(X) P_i Y`` (eye-to-hand, ``P_i Y = X C_i``) or
  ``inv(X) inv(P_i) Y`` (eye-in-hand, ``P_i X C_i = Y``; section 2) and
  ``camK_T_target = inv(cam0_T_camK) cam0_T_target``;
* the robot prior ``[w_i, d_i] / sigma`` (section 9, random robot error);
* 4-DOF only: the user's height (section 4) with its own sigma, the only
  term that fixes the height of X that motion cannot see, so the covariance
  carries that sigma in that direction.

A robust loss (scipy's ``rho`` with ``f_scale`` in sigmas) acts on every
whitened residual through ``r -> f sign(r) sqrt(rho((r / f)^2))``, whose
half sum of squares is the robust cost. The Jacobian is by finite
differences on the sparsity pattern (a corner sees X, Y, its camera's rig
transform, the systematic parameters and its own frame's robot correction).
The covariance of X, Y (and rig, systematic) is their block of
``inv(J^T J)`` on the whitened problem, so the robot corrections are
marginalised; with a robust loss, ``J`` is that of the transformed residual,
in which outliers weigh less.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.motions import rotation_axis_spread
from handeye_cli.core.solve import PARALLEL_SPREAD_DEG, solve
from handeye_cli.core.solve.refine import LOSSES, _perturb
from handeye_cli.core.solve.systematic import SystematicAnalysis, analyse_systematic, systematic_model
from handeye_cli.core.solve.vertical import VerticalConstraint, unobservable_direction
from handeye_cli.errors import InputError, UnsolvableError
from handeye_cli.model import Configuration

#: Fewest corners in one view: what PnP needs for the start and the corner sigma.
MIN_CORNERS = 4
#: ``J^T J`` whose smallest eigenvalue is below this fraction of the largest is singular.
SINGULAR_RTOL = 1e-14
#: Change of a parameter that moves a corner by about the same amount: 1 mm (and 1 mm at the board's
#: distance for rotations). Sets ``x_scale``, so that a trust-region step is balanced across units.
STEP_SCALE_M = 1e-3

_HEIGHT_FOR = {
    Configuration.eye_to_hand: ("target_height_m",),
    Configuration.eye_in_hand: ("target_z_in_base_m", "camera_z_on_flange_m"),
}


#: Smallest corner sigma taken from the data, px (a thousandth of a pixel: far below any detector).
MIN_CORNER_SIGMA_PX = 1e-3


@dataclass(frozen=True, eq=False)
class BundleResult:
    """Outcome of :func:`bundle_adjust`.

    Attributes
    ----------
    X, Y : ndarray, shape (4, 4)
        ``flange_T_cam0`` and ``base_T_target`` (eye-in-hand) or
        ``base_T_cam0`` and ``flange_T_target`` (eye-to-hand), metres.
    cam0_T_cams : tuple of ndarray, shape (4, 4)
        ``cam0_T_camK`` per camera (identity for cam0), metres; estimated
        when ``estimate_rig``, else as given.
    covariance : ndarray, shape (n, n)
        Of the parameters named in ``parameter_names``: ``[dr_X (rad), dt_X (m),
        dr_Y (rad), dt_Y (m)]`` (left perturbations), then ``[dr, dt]`` of each
        estimated ``cam0_T_camK``, then the systematic parameters (unitless).
        Robot corrections marginalised.
    parameter_names : tuple of str
        Names of the covariance rows.
    sigma_X_deg, sigma_X_mm, sigma_Y_deg, sigma_Y_mm : ndarray, shape (3,)
        1-sigma per axis of the left frame of X and of Y (base or flange).
    robot_correction_deg, robot_correction_mm : ndarray, shape (N, 3)
        Estimated ``w_i`` (deg, rotation vector in base) and ``d_i`` (mm, in
        base) per pose: true minus reported, after the systematic model. On a
        4-DOF robot ``w_i = (0, 0, yaw)``.
    robot_correction_sigma_deg, robot_correction_sigma_mm : ndarray, shape (N, 3)
        Their posterior 1-sigma (0 where not estimated).
    reproj_rms_px : float
        RMS over all corners of the reprojection error norm at the solution, px.
    reproj_rms_px_per_frame : ndarray, shape (N,)
        The same per frame, over all cameras, px; NaN for a frame without corners.
    cost_before, cost_after : float
        ``0.5 sum rho(r^2)`` of the whitened residual at the start and at the solution.
    n_iterations : int
        Accepted trust-region steps.
    corner_sigma_px : float
        1-sigma per image axis of a corner, px, as used.
    corner_sigma_estimated : bool
        Whether ``corner_sigma_px`` came from the PnP residuals.
    dof : int
        6 or 4.
    unobservable : str or None
        4-DOF: the direction motion cannot see, and what fixed it, in words.
    systematic : SystematicAnalysis or None
        Linear stage of the systematic model (observability, singular values).
    systematic_values, systematic_sigmas : ndarray, shape (n_params,)
        Refined model parameters and their 1-sigma (unitless); 0 and NaN for
        unobservable ones.
    diagnostics : dict
        ``nfev``, ``status``, ``message``, ``chi2_per_dof``, ``loss``,
        ``f_scale``, ``reproj_rms_px_start``, ``n_corners``, ``n_parameters``,
        ``constraint``.
    """

    X: np.ndarray
    Y: np.ndarray
    cam0_T_cams: tuple[np.ndarray, ...]
    covariance: np.ndarray
    parameter_names: tuple[str, ...]
    sigma_X_deg: np.ndarray
    sigma_X_mm: np.ndarray
    sigma_Y_deg: np.ndarray
    sigma_Y_mm: np.ndarray
    robot_correction_deg: np.ndarray
    robot_correction_mm: np.ndarray
    robot_correction_sigma_deg: np.ndarray
    robot_correction_sigma_mm: np.ndarray
    reproj_rms_px: float
    reproj_rms_px_per_frame: np.ndarray
    cost_before: float
    cost_after: float
    n_iterations: int
    corner_sigma_px: float
    corner_sigma_estimated: bool
    dof: int
    unobservable: str | None
    systematic: SystematicAnalysis | None
    systematic_values: np.ndarray
    systematic_sigmas: np.ndarray
    diagnostics: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class _Views:
    """The corners of one camera, flattened over frames."""

    frame: np.ndarray  # (Nk,) int, frame index of each corner
    points: np.ndarray  # (Nk, 3) board points in the target frame, m
    uv: np.ndarray  # (Nk, 2) detected corners, px


def _rho(z: np.ndarray, loss: str) -> np.ndarray:
    """Robust loss ``rho(z)`` of ``z = (r / f_scale)^2``, scipy's definitions."""
    if loss == "linear":
        return z
    if loss == "soft_l1":
        return 2.0 * (np.sqrt(1.0 + z) - 1.0)
    if loss == "huber":
        return np.where(z <= 1.0, z, 2.0 * np.sqrt(z) - 1.0)
    return np.log1p(z)


def _robust(r: np.ndarray, loss: str, f_scale: float) -> np.ndarray:
    """``f sign(r) sqrt(rho((r / f)^2))``: residuals whose half sum of squares is the robust cost."""
    if loss == "linear":
        return r
    return f_scale * np.sign(r) * np.sqrt(_rho((r / f_scale) ** 2, loss))


def _cost(r: np.ndarray, loss: str, f_scale: float) -> float:
    """``0.5 f_scale^2 sum rho((r / f_scale)^2)``, the cost scipy reports."""
    return float(0.5 * f_scale**2 * np.sum(_rho((r / f_scale) ** 2, loss)))


def _board_pose(camera: CameraModel, points: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """PnP ``camK_T_target`` (4, 4) on the undistorted rays (any distortion model), metres."""
    import cv2

    rays = camera.pixel_rays(uv[:, 0], uv[:, 1])[:, :2]
    good = np.all(np.isfinite(rays), axis=1)
    planar = np.allclose(points[:, 2], 0.0)
    K, dist = np.eye(3), np.zeros(5)
    obj, img = points[good].astype(np.float64), rays[good].astype(np.float64)
    ok, rvec, tvec = cv2.solvePnP(
        obj, img, K, dist, flags=cv2.SOLVEPNP_IPPE if planar else cv2.SOLVEPNP_ITERATIVE
    )
    if not ok:
        raise UnsolvableError("solvePnP failed on a view")
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, dist, rvec, tvec)
    return se3.make_T(se3.matrix_from_rotvec(rvec.ravel()), tvec.ravel())


def _chain(X: np.ndarray, Y: np.ndarray, P: np.ndarray, configuration: Configuration) -> np.ndarray:
    """``cam0_T_target`` per pose from the chain (handeye-math.md section 2)."""
    if configuration is Configuration.eye_to_hand:
        return se3.invert_T(X) @ P @ Y  # P Y = X C
    return se3.invert_T(X) @ se3.invert_T(P) @ Y  # P X C = Y


def _read_views(
    observations: Sequence[Sequence[Mapping[str, np.ndarray] | None]],
    n_frames: int,
    cameras: Sequence[CameraModel],
    object_points: np.ndarray,
) -> list[list[tuple[np.ndarray, np.ndarray] | None]]:
    """Checked ``(points (n, 3) m, uv (n, 2) px)`` per frame and camera, or None."""
    if len(observations) != n_frames:
        raise InputError(
            f"observations: expected one entry per robot pose ({n_frames}), got {len(observations)}"
        )
    out = []
    for i, per_camera in enumerate(observations):
        if len(per_camera) != len(cameras):
            raise InputError(
                f"observations[{i}]: expected one entry per camera ({len(cameras)}), got {len(per_camera)}"
            )
        row: list[tuple[np.ndarray, np.ndarray] | None] = []
        for k, obs in enumerate(per_camera):
            where = f"observations[{i}][{k}] ({cameras[k].camera_id})"
            if obs is None:
                row.append(None)
                continue
            uv = np.asarray(obs["corners_px"], dtype=float)
            ids = np.asarray(obs["point_ids"])
            if uv.ndim != 2 or uv.shape[1] != 2 or ids.shape != (uv.shape[0],):
                raise InputError(
                    f"{where}: expected corners_px (n, 2) and point_ids (n,), got {uv.shape} and {ids.shape}"
                )
            if not np.issubdtype(ids.dtype, np.integer) or ids.min(initial=0) < 0:
                raise InputError(f"{where}: point_ids must be non-negative integers")
            if ids.max(initial=-1) >= len(object_points):
                raise InputError(
                    f"{where}: point id {int(ids.max())} beyond the board's {len(object_points)} points"
                )
            if not np.all(np.isfinite(uv)):
                raise InputError(f"{where}: corners_px has non-finite values")
            if uv.shape[0] < MIN_CORNERS:
                raise InputError(
                    f"{where}: {uv.shape[0]} corners, need at least {MIN_CORNERS}; drop the view"
                )
            row.append((object_points[ids], uv))
        out.append(row)
    return out


def _start_rig(poses: list[list[np.ndarray | None]], n_cameras: int) -> tuple[np.ndarray, ...]:
    """``cam0_T_camK`` averaged over the frames where cam0 and camK both see the board."""
    rig = [np.eye(4)]
    for k in range(1, n_cameras):
        both = [p[0] @ se3.invert_T(p[k]) for p in poses if p[0] is not None and p[k] is not None]
        if not both:
            raise InputError(f"estimate_rig: cam0 and cam{k} never see the board together; give cam0_T_cams")
        T = np.stack(both)
        rig.append(se3.make_T(se3.average_rotations(T[:, :3, :3]), T[:, :3, 3].mean(axis=0)))
    return tuple(rig)


def _height_residual(X: np.ndarray, Y: np.ndarray, R_P0: np.ndarray, constraint: VerticalConstraint) -> float:
    """Predicted minus given height, metres (handeye-math.md section 4)."""
    if constraint.target_height_m is not None:
        return float(R_P0[2] @ Y[:3, 3] - constraint.target_height_m)  # (R_P Y.t)_z, any pose
    if constraint.target_z_in_base_m is not None:
        return float(Y[2, 3] - constraint.target_z_in_base_m)
    return float(X[2, 3] - constraint.camera_z_on_flange_m)


def _unobservable_words(P: np.ndarray, configuration: Configuration, constraint: VerticalConstraint) -> str:
    u = unobservable_direction(P, configuration)
    source = constraint.given()[0]
    value_mm = 1e3 * float(getattr(constraint, source))
    fix = f"fixed by {source} = {value_mm:.2f} mm +/- {1e3 * constraint.sigma_m:.2f} mm"
    if configuration is Configuration.eye_to_hand:
        return (
            "the height of base_T_cam (t along base z) together with the board's height above the TCP: "
            f"unobservable from motion on a 4-DOF robot (handeye-math.md section 4); {fix}"
        )
    return (
        f"t of flange_T_cam along base z seen from the flange ({u[0]:+.3f}, {u[1]:+.3f}, {u[2]:+.3f}) "
        "together with the board's z in base: unobservable from motion on a 4-DOF robot "
        f"(handeye-math.md section 4); {fix}"
    )


def bundle_adjust(
    base_T_flange: np.ndarray,
    observations: Sequence[Sequence[Mapping[str, np.ndarray] | None]],
    cameras: Sequence[CameraModel],
    object_points: np.ndarray,
    configuration: Configuration,
    *,
    robot_sigma_mm: float,
    robot_sigma_deg: float,
    corner_sigma_px: float | None = None,
    cam0_T_cams: Sequence[np.ndarray] | None = None,
    estimate_rig: bool = False,
    X0: np.ndarray | None = None,
    Y0: np.ndarray | None = None,
    dof: int | None = None,
    constraint: VerticalConstraint | None = None,
    systematic: str = "none",
    loss: str = "linear",
    f_scale: float = 3.0,
) -> BundleResult:
    """Refine X and Y on the corners' reprojection error with robot priors (handeye-math.md section 9).

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per frame as the controller reports it, metres.
    observations : sequence of sequence of mapping or None
        ``observations[i][k]``: what camera ``k`` saw at frame ``i``, a mapping
        with ``corners_px`` (n, 2), px, and ``point_ids`` (n,), int rows of
        ``object_points`` (the output of
        :func:`handeye_cli.core.simulate.observe_corners` fits); None when the
        camera did not see the board.
    cameras : sequence of CameraModel
        Intrinsics of cam0, cam1, ... (fixed).
    object_points : ndarray, shape (M, 3)
        Board points in the target frame, metres (``BoardSpec.object_points()``).
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    robot_sigma_mm, robot_sigma_deg : float
        The robot's stated accuracy: 1-sigma per axis of a reported position
        (mm) and rotation (deg; the yaw on a 4-DOF robot).
    corner_sigma_px : float, optional
        1-sigma per image axis of a detected corner, px; None estimates it
        from the per-view PnP residuals (``sum r^2 / (2 n - 6)`` pooled).
    cam0_T_cams : sequence of ndarray, shape (4, 4), optional
        ``cam0_T_camK`` per camera (identity first), metres. Required for a
        rig unless ``estimate_rig``, where None starts from the PnP poses.
    estimate_rig : bool
        Estimate every ``cam0_T_camK`` (K >= 1) as 6 more parameters.
    X0, Y0 : ndarray, shape (4, 4), optional
        Start; None runs ``solve(..., solver="kronecker")`` on the PnP poses.
    dof : {6, 4}, optional
        Robot degrees of freedom; None detects 4 when all rotations share one axis.
    constraint : VerticalConstraint, optional
        4-DOF (required): the height matching the configuration and its ``sigma_m``.
    systematic : str
        Systematic robot model (:data:`handeye_cli.core.solve.systematic.SYSTEMATIC_MODELS`).
    loss : {"linear", "soft_l1", "huber", "cauchy"}
        Robust loss on every whitened residual.
    f_scale : float
        Whitened residual at which a robust loss starts to bend (sigmas).

    Returns
    -------
    BundleResult
        Refined X, Y (and rig), covariance, per-axis sigmas, robot corrections,
        reprojection RMS and the 4-DOF unobservable direction in words.

    Raises
    ------
    InputError
        Bad shapes or ids, a view with fewer than 4 corners, non-positive
        sigmas, an unknown loss or model, a rig without ``cam0_T_cams``, a
        4-DOF robot without the height (and its sigma) for this configuration.
    UnsolvableError
        Fewer than 3 frames with corners, or ``J^T J`` singular at the solution.
    """
    from scipy.optimize import least_squares
    from scipy.sparse import coo_matrix

    configuration = Configuration(configuration)
    if loss not in LOSSES:
        raise InputError(f"loss: expected one of {', '.join(LOSSES)}, got {loss!r}")
    given_sigmas = {"robot_sigma_mm": robot_sigma_mm, "robot_sigma_deg": robot_sigma_deg, "f_scale": f_scale}
    if corner_sigma_px is not None:
        given_sigmas["corner_sigma_px"] = corner_sigma_px
    for name, value in given_sigmas.items():
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"{name}: expected a positive number, got {value}")
    P = se3.check_se3(np.asarray(base_T_flange, dtype=float), "base_T_flange")
    if P.ndim != 3:
        raise InputError(f"base_T_flange: expected shape (N, 4, 4), got {P.shape}")
    n = P.shape[0]
    obj = np.asarray(object_points, dtype=float)
    if obj.ndim != 2 or obj.shape[1] != 3:
        raise InputError(f"object_points: expected shape (M, 3), got {obj.shape}")
    n_cam = len(cameras)
    views = _read_views(observations, n, cameras, obj)

    # per-view PnP: the linear start and the corner sigma
    pnp: list[list[np.ndarray | None]] = [[None] * n_cam for _ in range(n)]
    sq_sum, n_coords, n_views = 0.0, 0, 0
    for i in range(n):
        for k, view in enumerate(views[i]):
            if view is None:
                continue
            T = _board_pose(cameras[k], *view)
            pnp[i][k] = T
            r = cameras[k].project(se3.apply_T(T, view[0])) - view[1]
            sq_sum, n_coords, n_views = sq_sum + float(np.sum(r**2)), n_coords + r.size, n_views + 1
    sigma_estimated = corner_sigma_px is None
    if sigma_estimated:
        # floored: exact (simulated) corners would otherwise whiten by zero and make J^T J singular
        corner_sigma_px = max(float(np.sqrt(sq_sum / max(n_coords - 6 * n_views, 1))), MIN_CORNER_SIGMA_PX)

    if cam0_T_cams is None:
        if n_cam > 1 and not estimate_rig:
            raise InputError("cam0_T_cams: a rig needs each camera's pose in cam0, or estimate_rig=True")
        rig0 = _start_rig(pnp, n_cam) if n_cam > 1 else (np.eye(4),)
    else:
        if len(cam0_T_cams) != n_cam:
            raise InputError(f"cam0_T_cams: expected one per camera ({n_cam}), got {len(cam0_T_cams)}")
        rig0 = tuple(se3.check_se3(T, f"cam0_T_cams[{k}]") for k, T in enumerate(cam0_T_cams))
        if not np.allclose(rig0[0], np.eye(4), atol=1e-12):
            raise InputError("cam0_T_cams[0]: cam0 in cam0 must be the identity")

    seen = np.array([any(v is not None for v in row) for row in views])
    if seen.sum() < 3:
        raise UnsolvableError(f"only {int(seen.sum())} frames show the board; at least 3 are needed")
    C0 = np.stack(
        [
            next(rig0[k] @ T for k, T in enumerate(pnp[i]) if T is not None) if seen[i] else np.eye(4)
            for i in range(n)
        ]
    )
    if dof is None:
        dof = 4 if rotation_axis_spread(P[seen]).spread_deg < PARALLEL_SPREAD_DEG else 6
    if dof not in (4, 6):
        raise InputError(f"dof: expected 4 or 6, got {dof!r}")
    if dof == 4:
        constraint = constraint or VerticalConstraint()
        given = constraint.given()
        if not given or given[0] not in _HEIGHT_FOR[configuration] or not constraint.sigma_m:
            raise InputError(
                f"4-DOF bundle ({configuration.value}) needs {' or '.join(_HEIGHT_FOR[configuration])} "
                "and its sigma_m: the height is unobservable from motion (handeye-math.md section 4)"
            )
    if X0 is None or Y0 is None:
        start = solve(P[seen], C0[seen], configuration, solver="kronecker", constraints=constraint, dof=dof)
        X0, Y0 = start.X, start.Y
    X0, Y0 = se3.check_se3(X0, "X0"), se3.check_se3(Y0, "Y0")

    model = systematic_model(systematic, dof)
    analysis = None
    basis = np.zeros((0, 0))
    z0 = np.zeros(0)
    if model.size:
        analysis = analyse_systematic(P[seen], C0[seen], configuration, X0, Y0, model)
        X0, Y0, basis = analysis.X, analysis.Y, analysis.basis
        z0 = np.linalg.lstsq(basis, analysis.values, rcond=None)[0]

    # parameter layout: [X 6 | Y 6 | rig 6 per camera K >= 1 | systematic | robot k per pose]
    k_dof = 6 if dof == 6 else 4
    n_rig = 6 * (n_cam - 1) if estimate_rig else 0
    n_sys = basis.shape[1]
    i_rig, i_sys = 12, 12 + n_rig
    i_rob = i_sys + n_sys
    n_main = i_rob
    n_par = i_rob + k_dof * n
    rob_sigma = np.repeat([np.radians(robot_sigma_deg), robot_sigma_mm / 1e3], 3)
    if dof == 4:
        rob_sigma = np.array([*rob_sigma[3:], rob_sigma[2]])  # [d_x, d_y, d_z, yaw] as in refine.py

    data = []
    for k in range(n_cam):
        rows = [(i, v) for i in range(n) if (v := views[i][k]) is not None]
        data.append(
            _Views(
                frame=np.concatenate([np.full(len(v[1]), i) for i, v in rows]) if rows else np.zeros(0, int),
                points=np.concatenate([v[0] for _, v in rows]) if rows else np.zeros((0, 3)),
                uv=np.concatenate([v[1] for _, v in rows]) if rows else np.zeros((0, 2)),
            )
        )
    n_corner_rows = 2 * sum(len(d.frame) for d in data)

    def corrections(xi: np.ndarray) -> np.ndarray:
        if dof == 6:
            return xi
        return np.concatenate([np.zeros((n, 2)), xi[:, 3:4], xi[:, :3]], axis=1)  # [w | d]

    def unpack(p: np.ndarray):
        X = _perturb(X0, p[:6])
        Y = _perturb(Y0, p[6:12])
        rig = [rig0[0]] + [
            _perturb(rig0[k], p[i_rig + 6 * (k - 1) : i_rig + 6 * k]) if estimate_rig else rig0[k]
            for k in range(1, n_cam)
        ]
        s = basis @ p[i_sys:i_rob] if n_sys else np.zeros(model.size)
        xi = p[i_rob:].reshape(n, k_dof)
        P_true = _perturb(model.true_poses(P, s), corrections(xi))
        return X, Y, rig, s, xi, P_true

    def pixel_errors(p: np.ndarray) -> list[np.ndarray]:
        X, Y, rig, _, _, P_true = unpack(p)
        C0_pred = _chain(X, Y, P_true, configuration)
        out = []
        for k, d in enumerate(data):
            C = (se3.invert_T(rig[k]) @ C0_pred)[d.frame]  # camK_T_target per corner
            pts = np.einsum("nij,nj->ni", C[:, :3, :3], d.points) + C[:, :3, 3]
            out.append(cameras[k].project(pts) - d.uv)
        return out

    def residuals(p: np.ndarray) -> np.ndarray:
        X, Y, _, _, xi, _ = unpack(p)
        parts = [(e / corner_sigma_px).ravel() for e in pixel_errors(p)]
        parts.append((xi / rob_sigma).ravel())
        if dof == 4:
            parts.append(np.array([_height_residual(X, Y, P[0, :3, :3], constraint) / constraint.sigma_m]))
        return np.concatenate(parts)

    # sparsity: corner rows see X, Y, the systematic directions, their camera's rig and frame's correction
    rows, cols = [], []
    row0 = 0
    shared = np.r_[0:12, i_sys:i_rob]
    for k, d in enumerate(data):
        r = row0 + np.arange(2 * len(d.frame))
        f = np.repeat(d.frame, 2)
        own = list(shared) + (list(range(i_rig + 6 * (k - 1), i_rig + 6 * k)) if estimate_rig and k else [])
        rows.append(np.repeat(r, len(own)))
        cols.append(np.tile(own, len(r)))
        rows.append(np.repeat(r, k_dof))
        cols.append((i_rob + k_dof * f[:, None] + np.arange(k_dof)).ravel())
        row0 += len(r)
    rows.append(row0 + np.arange(k_dof * n))
    cols.append(i_rob + np.arange(k_dof * n))
    n_res = row0 + k_dof * n
    if dof == 4:
        rows.append(np.full(12, n_res))
        cols.append(np.arange(12))
        n_res += 1
    rows_a, cols_a = np.concatenate(rows), np.concatenate(cols)
    sparsity = coo_matrix((np.ones(rows_a.size), (rows_a, cols_a)), shape=(n_res, n_par)).tocsr()
    sparsity.data[:] = 1

    distance_m = float(np.median(np.linalg.norm(C0[seen, :3, 3], axis=1)))
    x_scale = np.concatenate(
        [
            np.tile(np.repeat([STEP_SCALE_M / distance_m, STEP_SCALE_M], 3), 2 + n_rig // 6),
            np.full(n_sys, STEP_SCALE_M),  # a unit of z moves the stacked robot-world residual by 1 m
            np.tile(rob_sigma, n),
        ]
    )
    x0 = np.zeros(n_par)
    x0[i_sys:i_rob] = z0

    reproj_start = np.concatenate(pixel_errors(x0))
    cost_before = _cost(residuals(x0), loss, f_scale)
    # The robust loss goes into the residual itself, r -> f sign(r) sqrt(rho((r / f)^2)), whose squares
    # sum to the robust cost exactly, and scipy runs plain Gauss-Newton on it. scipy's own loss= applies
    # Triggs' correction, which zeroes the curvature of every residual beyond f_scale (huber, cauchy);
    # its lsmr trust-region steps then crawl (thousands of iterations measured here).
    res = least_squares(
        lambda p: _robust(residuals(p), loss, f_scale),
        x0,
        jac_sparsity=sparsity,
        method="trf",
        x_scale=x_scale,
        ftol=1e-10,
        xtol=1e-10,
        gtol=1e-10,
        # lsmr's default tolerances (1e-6) leave each step inexact: 4000 iterations measured on noisy data
        tr_options={"atol": 1e-12, "btol": 1e-12},
    )
    J = res.jac
    JtJ = (J.T @ J).toarray()
    eig = np.linalg.eigvalsh(JtJ)
    if not eig[0] > SINGULAR_RTOL * eig[-1]:
        raise UnsolvableError(
            "bundle: J^T J is singular; a direction of X or Y is unobservable "
            "(4-DOF: give the height; rig: every camera must see the board)"
        )
    cov_full = np.linalg.inv(JtJ)
    X, Y, rig, s, xi, _ = unpack(res.x)
    cov = cov_full[:n_main, :n_main]
    if n_sys:
        # z -> s through the basis: the covariance is reported in the model's own parameters
        T = np.zeros((i_sys + model.size, n_main))
        T[:i_sys, :i_sys] = np.eye(i_sys)
        T[i_sys:, i_sys:] = basis
        cov = T @ cov @ T.T
    sys_sigmas = np.full(model.size, np.nan)
    if n_sys:
        sys_sigmas = np.where(analysis.observable, np.sqrt(np.diag(cov[i_sys:, i_sys:])), np.nan)
    sd = np.sqrt(np.diag(cov))
    rob_sd = corrections(np.sqrt(np.diag(cov_full)[i_rob:]).reshape(n, k_dof))
    wcorr = corrections(xi)

    errors = pixel_errors(res.x)
    sq = np.zeros(n)
    counts = np.zeros(n)
    for d, e in zip(data, errors, strict=True):
        sq += np.bincount(d.frame, weights=np.sum(e**2, axis=1), minlength=n)
        counts += np.bincount(d.frame, minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        per_frame = np.sqrt(sq / counts)
    all_e = np.concatenate(errors)
    names = ["X.rx", "X.ry", "X.rz", "X.tx", "X.ty", "X.tz", "Y.rx", "Y.ry", "Y.rz", "Y.tx", "Y.ty", "Y.tz"]
    if estimate_rig:
        names += [f"cam0_T_cam{k}.{a}" for k in range(1, n_cam) for a in ("rx", "ry", "rz", "tx", "ty", "tz")]
    if n_sys:
        names += list(model.parameter_names)
    m = n_res - n_par
    return BundleResult(
        X=X,
        Y=Y,
        cam0_T_cams=tuple(rig),
        covariance=cov,
        parameter_names=tuple(names),
        sigma_X_deg=np.degrees(sd[:3]),
        sigma_X_mm=1e3 * sd[3:6],
        sigma_Y_deg=np.degrees(sd[6:9]),
        sigma_Y_mm=1e3 * sd[9:12],
        robot_correction_deg=np.degrees(wcorr[:, :3]),
        robot_correction_mm=1e3 * wcorr[:, 3:],
        robot_correction_sigma_deg=np.degrees(rob_sd[:, :3]),
        robot_correction_sigma_mm=1e3 * rob_sd[:, 3:],
        reproj_rms_px=float(np.sqrt(np.mean(np.sum(all_e**2, axis=1)))),
        reproj_rms_px_per_frame=per_frame,
        cost_before=cost_before,
        cost_after=float(res.cost),
        n_iterations=int(res.njev) - 1,
        corner_sigma_px=float(corner_sigma_px),
        corner_sigma_estimated=sigma_estimated,
        dof=dof,
        unobservable=_unobservable_words(P, configuration, constraint) if dof == 4 else None,
        systematic=analysis,
        systematic_values=s,
        systematic_sigmas=sys_sigmas,
        diagnostics={
            "nfev": int(res.nfev),
            "status": int(res.status),
            "message": str(res.message),
            "chi2_per_dof": float(np.sum(residuals(res.x) ** 2) / m) if m > 0 else float("nan"),
            "loss": loss,
            "f_scale": float(f_scale),
            "reproj_rms_px_start": float(np.sqrt(np.mean(np.sum(reproj_start**2, axis=1)))),
            "n_corners": n_corner_rows // 2,
            "n_parameters": n_par,
            "constraint": None
            if dof == 6
            else {"source": constraint.given()[0], "sigma_m": float(constraint.sigma_m)},
        },
    )
