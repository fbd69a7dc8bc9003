"""Refinement on the reprojection error of the board corners, with motion-error compensation.

docs/solvers.md#corner-bundle: the maximum-likelihood estimate when both the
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

With ``estimate_noise`` the corner sigma of each camera and the robot's
rotation and translation sigmas are estimated from the residuals by
variance-component estimation (:mod:`handeye_cli.core.solve.variance`):
the stated robot accuracy is then only a start, so that the covariance is
right when the robot is worse (or better) than stated.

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
from handeye_cli.core.solve.bundle_problem import (
    SINGULAR_RTOL,
    STEP_SCALE_M,
    Problem,
    inverse_normal,
    minimise,
    pnp_starts,
)
from handeye_cli.core.solve.bundle_views import (
    HEIGHT_FOR,
    MIN_CORNER_SIGMA_PX,
    MIN_CORNERS,
    Views,
    read_views,
    start_rig,
    unobservable_words,
)
from handeye_cli.core.solve.refine import LOSSES
from handeye_cli.core.solve.systematic import SystematicAnalysis, analyse_systematic, systematic_model
from handeye_cli.core.solve.variance import (
    ComponentEstimate,
    estimate_components,
    robust_cost,
    single_thread_blas,
)
from handeye_cli.core.solve.vertical import VerticalConstraint
from handeye_cli.errors import InputError, UnsolvableError
from handeye_cli.model import Configuration

__all__ = [
    "MIN_CORNERS",
    "MIN_CORNER_SIGMA_PX",
    "SINGULAR_RTOL",
    "STEP_SCALE_M",
    "BundleResult",
    "bundle_adjust",
]

#: Smallest robot sigma taken from the data, as a fraction of the stated one (noise-free robots).
MIN_ROBOT_SIGMA_FRACTION = 1e-3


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
    robot_sigma_deg, robot_sigma_mm : float
        The robot's 1-sigma as used (estimated with ``estimate_noise``).
    corner_sigma_px_per_camera : tuple of float
        The corner 1-sigma per camera as used, px.
    noise : ComponentEstimate or None
        The variance-component estimate (given, estimated, redundancy per
        group) with ``estimate_noise``, else None.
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
    robot_sigma_deg: float = float("nan")
    robot_sigma_mm: float = float("nan")
    corner_sigma_px_per_camera: tuple = ()
    noise: ComponentEstimate | None = None


def _check_arguments(loss, robot_sigma_mm, robot_sigma_deg, corner_sigma_px, f_scale) -> None:
    if loss not in LOSSES:
        raise InputError(f"loss: expected one of {', '.join(LOSSES)}, got {loss!r}")
    given_sigmas = {"robot_sigma_mm": robot_sigma_mm, "robot_sigma_deg": robot_sigma_deg, "f_scale": f_scale}
    if corner_sigma_px is not None:
        given_sigmas["corner_sigma_px"] = corner_sigma_px
    for name, value in given_sigmas.items():
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"{name}: expected a positive number, got {value}")


def _rig_start(pnp, n_cam, cam0_T_cams, estimate_rig) -> tuple[np.ndarray, ...]:
    if cam0_T_cams is None:
        if n_cam > 1 and not estimate_rig:
            raise InputError("cam0_T_cams: a rig needs each camera's pose in cam0, or estimate_rig=True")
        return start_rig(pnp, n_cam) if n_cam > 1 else (np.eye(4),)
    if len(cam0_T_cams) != n_cam:
        raise InputError(f"cam0_T_cams: expected one per camera ({n_cam}), got {len(cam0_T_cams)}")
    rig0 = tuple(se3.check_se3(T, f"cam0_T_cams[{k}]") for k, T in enumerate(cam0_T_cams))
    if not np.allclose(rig0[0], np.eye(4), atol=1e-12):
        raise InputError("cam0_T_cams[0]: cam0 in cam0 must be the identity")
    return rig0


def _check_dof(dof, P_seen, configuration, constraint):
    if dof is None:
        dof = 4 if rotation_axis_spread(P_seen).spread_deg < PARALLEL_SPREAD_DEG else 6
    if dof not in (4, 6):
        raise InputError(f"dof: expected 4 or 6, got {dof!r}")
    if dof == 4:
        constraint = constraint or VerticalConstraint()
        given = constraint.given()
        if not given or given[0] not in HEIGHT_FOR[configuration] or not constraint.sigma_m:
            raise InputError(
                f"4-DOF bundle ({configuration.value}) needs {' or '.join(HEIGHT_FOR[configuration])} "
                "and its sigma_m: the height is unobservable from motion (docs/four-dof.md)"
            )
    return dof, constraint


def _flatten_views(views, n, n_cam) -> list[Views]:
    data = []
    for k in range(n_cam):
        rows = [(i, v) for i in range(n) if (v := views[i][k]) is not None]
        data.append(
            Views(
                frame=np.concatenate([np.full(len(v[1]), i) for i, v in rows]) if rows else np.zeros(0, int),
                points=np.concatenate([v[0] for _, v in rows]) if rows else np.zeros((0, 3)),
                uv=np.concatenate([v[1] for _, v in rows]) if rows else np.zeros((0, 2)),
            )
        )
    return data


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
    estimate_noise: bool = False,
) -> BundleResult:
    """Refine X and Y on the corners' reprojection error with robot priors (docs/solvers.md#corner-bundle).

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
        (mm) and rotation (deg; the yaw on a 4-DOF robot). With
        ``estimate_noise`` only the start of the estimate.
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
    estimate_noise : bool
        Estimate the corner sigma of every camera and the robot's rotation
        and translation sigmas from the residuals by variance-component
        estimation (:mod:`handeye_cli.core.solve.variance`), starting from the
        values given; the height's sigma stays as stated.

    Returns
    -------
    BundleResult
        Refined X, Y (and rig), covariance, per-axis sigmas, robot corrections,
        reprojection RMS, the noise estimate and the 4-DOF unobservable
        direction in words.

    Raises
    ------
    InputError
        Bad shapes or ids, a view with fewer than 4 corners, non-positive
        sigmas, an unknown loss or model, a rig without ``cam0_T_cams``, a
        4-DOF robot without the height (and its sigma) for this configuration.
    UnsolvableError
        Fewer than 3 frames with corners, or ``J^T J`` singular at the solution.
    """
    configuration = Configuration(configuration)
    _check_arguments(loss, robot_sigma_mm, robot_sigma_deg, corner_sigma_px, f_scale)
    P = se3.check_se3(np.asarray(base_T_flange, dtype=float), "base_T_flange")
    if P.ndim != 3:
        raise InputError(f"base_T_flange: expected shape (N, 4, 4), got {P.shape}")
    n = P.shape[0]
    obj = np.asarray(object_points, dtype=float)
    if obj.ndim != 2 or obj.shape[1] != 3:
        raise InputError(f"object_points: expected shape (M, 3), got {obj.shape}")
    n_cam = len(cameras)
    views = read_views(observations, n, cameras, obj)
    pnp, pnp_sigma = pnp_starts(views, cameras, n)
    sigma_estimated = corner_sigma_px is None
    corner_sigma_px = pnp_sigma if sigma_estimated else float(corner_sigma_px)
    rig0 = _rig_start(pnp, n_cam, cam0_T_cams, estimate_rig)

    seen = np.array([any(v is not None for v in row) for row in views])
    if seen.sum() < 3:
        raise UnsolvableError(f"only {int(seen.sum())} frames show the board; at least 3 are needed")
    C0 = np.stack(
        [
            next(rig0[k] @ T for k, T in enumerate(pnp[i]) if T is not None) if seen[i] else np.eye(4)
            for i in range(n)
        ]
    )
    dof, constraint = _check_dof(dof, P[seen], configuration, constraint)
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

    problem = Problem(
        P=P,
        configuration=configuration,
        cameras=cameras,
        data=_flatten_views(views, n, n_cam),
        rig0=rig0,
        X0=X0,
        Y0=Y0,
        model=model,
        basis=basis,
        dof=dof,
        constraint=constraint,
        estimate_rig=estimate_rig,
    )
    x0 = np.zeros(problem.n_par)
    x0[problem.i_sys : problem.i_rob] = z0
    distance_m = float(np.median(np.linalg.norm(C0[seen, :3, 3], axis=1)))
    sparsity = problem.sparsity()
    groups = problem.groups()
    cam_groups = [g for g in groups if g.startswith("corner_px.")]
    given = {g: corner_sigma_px for g in cam_groups}
    given.update({"robot_rad": np.radians(robot_sigma_deg), "robot_m": robot_sigma_mm / 1e3})
    floors = {g: MIN_CORNER_SIGMA_PX for g in cam_groups}
    floors.update({g: MIN_ROBOT_SIGMA_FRACTION * given[g] for g in ("robot_rad", "robot_m")})

    def split(sigmas: dict) -> tuple[np.ndarray, np.ndarray]:
        return np.array([sigmas[g] for g in cam_groups]), problem.robot_sigma(
            sigmas["robot_rad"], sigmas["robot_m"]
        )

    start_sigmas = split(given)
    cost_before = robust_cost(problem.residuals(x0, *start_sigmas), loss, f_scale)
    current = {"x": x0}

    def solve_once(sigmas: dict):
        corner_sigma, rob_sigma = split(sigmas)
        res = minimise(problem, current["x"], corner_sigma, rob_sigma, loss, f_scale, sparsity, distance_m)
        current["x"] = res.x
        cov_full = inverse_normal(res.jac)
        return res.fun, res.jac, cov_full, (res, cov_full, corner_sigma, rob_sigma)

    with single_thread_blas():
        if estimate_noise:
            noise, state = estimate_components(solve_once, groups, given, floors=floors, settled=_settled)
        else:
            _, J, cov_full, state = solve_once(given)
            noise = None
    res, cov_full, corner_sigma, rob_sigma = state
    return _result(
        problem, res, cov_full, corner_sigma, rob_sigma, analysis, noise,
        cost_before=cost_before,
        reproj_start=np.concatenate(problem.pixel_errors(x0)),
        sigma_estimated=sigma_estimated or (noise is not None),
        loss=loss,
        f_scale=f_scale,
    )  # fmt: skip


#: The noise estimate has settled when X, Y move by less than this fraction of their sigma between rounds
#: and their sigmas change by less than this fraction.
SETTLED_FRACTION = 0.01


def _settled(previous, state) -> bool:
    """X, Y and their sigmas no longer move between two rounds of the noise estimate."""
    (res0, cov0, *_), (res1, cov1, *_) = previous, state
    sd0, sd1 = np.sqrt(np.diag(cov0)[:12]), np.sqrt(np.diag(cov1)[:12])
    moved = np.max(np.abs(res1.x[:12] - res0.x[:12]) / sd1)
    return bool(moved < SETTLED_FRACTION and np.max(np.abs(sd1 / sd0 - 1.0)) < SETTLED_FRACTION)


def _result(problem, res, cov_full, corner_sigma, rob_sigma, analysis, noise, **info) -> BundleResult:
    """Covariance in the reported parameters, per-axis sigmas, corrections and fit of one solution."""
    n, i_sys, i_rob, n_main = problem.n, problem.i_sys, problem.i_rob, problem.i_rob
    model = problem.model
    X, Y, rig, s, xi, _ = problem.unpack(res.x)
    cov = cov_full[:n_main, :n_main]
    if problem.n_sys:
        # z -> s through the basis: the covariance is reported in the model's own parameters
        T = np.zeros((i_sys + model.size, n_main))
        T[:i_sys, :i_sys] = np.eye(i_sys)
        T[i_sys:, i_sys:] = problem.basis
        cov = T @ cov @ T.T
    sys_sigmas = np.full(model.size, np.nan)
    if problem.n_sys:
        sys_sigmas = np.where(analysis.observable, np.sqrt(np.diag(cov[i_sys:, i_sys:])), np.nan)
    sd = np.sqrt(np.diag(cov))
    rob_sd = problem.corrections(np.sqrt(np.diag(cov_full)[i_rob:]).reshape(n, problem.k_dof))
    wcorr = problem.corrections(xi)

    errors = problem.pixel_errors(res.x)
    sq = np.zeros(n)
    counts = np.zeros(n)
    for d, e in zip(problem.data, errors, strict=True):
        sq += np.bincount(d.frame, weights=np.sum(e**2, axis=1), minlength=n)
        counts += np.bincount(d.frame, minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        per_frame = np.sqrt(sq / counts)
    all_e = np.concatenate(errors)
    reproj_start = info["reproj_start"]
    m = problem.n_res - problem.n_par
    whitened = problem.residuals(res.x, corner_sigma, rob_sigma)
    constraint = problem.constraint
    return BundleResult(
        X=X,
        Y=Y,
        cam0_T_cams=tuple(rig),
        covariance=cov,
        parameter_names=tuple(problem.names()),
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
        cost_before=info["cost_before"],
        cost_after=float(res.cost),
        n_iterations=int(res.njev) - 1,
        corner_sigma_px=float(corner_sigma[0]),
        corner_sigma_estimated=info["sigma_estimated"],
        dof=problem.dof,
        unobservable=unobservable_words(problem.P, problem.configuration, constraint)
        if problem.dof == 4
        else None,
        systematic=analysis,
        systematic_values=s,
        systematic_sigmas=sys_sigmas,
        diagnostics={
            "nfev": int(res.nfev),
            "status": int(res.status),
            "message": str(res.message),
            "chi2_per_dof": float(np.sum(whitened**2) / m) if m > 0 else float("nan"),
            "loss": info["loss"],
            "f_scale": float(info["f_scale"]),
            "reproj_rms_px_start": float(np.sqrt(np.mean(np.sum(reproj_start**2, axis=1)))),
            "n_corners": problem.i_prior // 2,
            "n_parameters": problem.n_par,
            "constraint": None
            if problem.dof == 6
            else {"source": constraint.given()[0], "sigma_m": float(constraint.sigma_m)},
        },
        robot_sigma_deg=float(np.degrees(rob_sigma[0 if problem.dof == 6 else 3])),
        robot_sigma_mm=float(1e3 * rob_sigma[3 if problem.dof == 6 else 0]),
        corner_sigma_px_per_camera=tuple(float(v) for v in corner_sigma),
        noise=noise,
    )
