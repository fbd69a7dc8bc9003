"""The result of the corner bundle: :class:`BundleResult` and its assembly from one solution.

Split from :mod:`handeye_cli.core.solve.bundle` (docs/solvers.md#corner-bundle).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from handeye_cli.core.solve import axis_sigmas
from handeye_cli.core.solve.bundle_jackknife import FrameJackknife
from handeye_cli.core.solve.bundle_views import unobservable_words
from handeye_cli.core.solve.systematic import SystematicAnalysis
from handeye_cli.core.solve.variance import ComponentEstimate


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
    frame_weight : ndarray, shape (N,)
        Robust weight of each frame's robot prior in the final solve (1: in full; 0: dropped, its
        corners then say nothing about X and Y).
    frame_statistic : ndarray, shape (N,)
        Each frame's standardised robot correction (RMS over its components, in the model's sigmas:
        about 1 for a frame of the model), on which the weights were taken; NaN without corners.
    diagnostics : dict
        ``nfev``, ``status``, ``message``, ``chi2_per_dof``, ``loss``,
        ``f_scale``, ``residual_loss``, ``robust_scale`` (the frame loss's scale, floored),
        ``robust_mad_scale`` (before the floor), ``n_downweighted``, ``n_dropped``,
        ``reproj_rms_px_start``, ``n_corners``, ``n_parameters``, ``constraint``; ``covariance`` (how
        it was formed), ``covariance_from`` (in words); with the frame jackknife also ``jackknife_factor``
        (mean variance ratio), ``jackknife_sigma_ratio`` (its root), ``jackknife_max_sigma_ratio`` (the
        largest, along the jackknife's principal direction) and ``jackknife_folds``.
    covariance_model : ndarray or None
        The model's own ``inv(J^T J)`` block, before any jackknife scaling (same layout as ``covariance``).
    jackknife : FrameJackknife or None
        The delete-a-block jackknife over frames (``covariance="model_or_jackknife"``), else None.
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
    diagnostics: dict[str, Any] = field(default_factory=dict)
    robot_sigma_deg: float = float("nan")
    robot_sigma_mm: float = float("nan")
    corner_sigma_px_per_camera: tuple[float, ...] = ()
    noise: ComponentEstimate | None = None
    frame_weight: np.ndarray | None = None
    frame_statistic: np.ndarray | None = None
    covariance_model: np.ndarray | None = None
    jackknife: FrameJackknife | None = None


def with_covariance(out: BundleResult, jackknife: FrameJackknife | None, method: str) -> BundleResult:
    """``out`` with the covariance ``method`` asks for: the model's, or in every direction the larger of it
    and the frame jackknife's (:func:`handeye_cli.core.solve.bundle_jackknife.dominating`).

    The per-axis sigmas of X and Y follow; the rest of the covariance (rig, systematic) is the model's, its
    correlations with X and Y carried through the same map.
    """
    import dataclasses

    from handeye_cli.core.solve.bundle_jackknife import dominating

    cov = out.covariance
    formed = method != "model" and jackknife is not None and jackknife.covariance is not None
    ratios = np.full(12, np.nan)
    if formed:
        assert jackknife is not None and jackknife.covariance is not None
        A, ratios = dominating(cov[:12, :12], jackknife.covariance)
        M = np.eye(cov.shape[0])
        M[:12, :12] = A
        cov = M @ cov @ M.T
        cov = 0.5 * (cov + cov.T)
    if method == "model":
        words = "the model's"
    elif not formed:
        words = "the model's (no frame jackknife: " + (jackknife.reason if jackknife else "not formed") + ")"
    else:
        assert jackknife is not None
        words = (
            f"in every direction the larger of the model's and the frame jackknife's ({jackknife.folds} folds, "
            f"{jackknife.refits} refits): the jackknife's sigma is up to "
            f"{np.sqrt(max(ratios.max(), 0.0)):.3g} x the model's, "
            f"{np.sqrt(jackknife.factor):.3g} x on average"
        )
    diagnostics = {**out.diagnostics, "covariance": method, "covariance_from": words}
    if formed:
        assert jackknife is not None
        diagnostics["jackknife_factor"] = float(jackknife.factor)
        diagnostics["jackknife_sigma_ratio"] = float(np.sqrt(jackknife.factor))
        diagnostics["jackknife_max_sigma_ratio"] = float(np.sqrt(max(float(ratios.max()), 0.0)))
        diagnostics["jackknife_folds"] = int(jackknife.folds)
    return dataclasses.replace(
        out,
        covariance=cov,
        **axis_sigmas(cov),
        diagnostics=diagnostics,
        covariance_model=out.covariance,
        jackknife=jackknife,
    )


def result(
    problem: Any,
    res: Any,
    cov_full: Any,
    sigmas: tuple[np.ndarray, np.ndarray, np.ndarray],
    analysis: SystematicAnalysis | None,
    noise: ComponentEstimate | None,
    **info: Any,
) -> BundleResult:
    """Covariance in the reported parameters, per-axis sigmas, corrections and fit of one solution."""
    n, i_sys, i_rob, n_main = problem.n, problem.i_sys, problem.i_rob, problem.i_rob
    model = problem.model
    corner_sigma, rob_sigma, _ = sigmas
    weight, frames = np.asarray(info["frame_weights"], dtype=float), info["frames"]
    X, Y, rig, s, xi, _ = problem.unpack(res.x)
    cov = cov_full[:n_main, :n_main].toarray()
    if problem.n_sys:
        # z -> s through the basis: the covariance is reported in the model's own parameters
        T = np.zeros((i_sys + model.size, n_main))
        T[:i_sys, :i_sys] = np.eye(i_sys)
        T[i_sys:, i_sys:] = problem.basis
        cov = T @ cov @ T.T
    sys_sigmas = np.full(model.size, np.nan)
    if problem.n_sys:
        assert analysis is not None  # a systematic model is analysed before the bundle
        sys_sigmas = np.where(analysis.observable, np.sqrt(np.diag(cov[i_sys:, i_sys:])), np.nan)
    rob_sd = problem.corrections(
        np.sqrt(cov_full.diagonal()[i_rob : problem.i_view]).reshape(n, problem.k_dof)
    )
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
    whitened = problem.residuals(res.x, *sigmas)
    constraint = problem.constraint
    return BundleResult(
        X=X,
        Y=Y,
        cam0_T_cams=tuple(rig),
        covariance=cov,
        parameter_names=tuple(problem.names()),
        **axis_sigmas(cov),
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
            "residual_loss": info["residual_loss"],
            "robust_scale": float(frames.scale),
            "robust_mad_scale": float(frames.mad_scale),
            "n_downweighted": int(np.sum(weight < 1.0)),
            "n_dropped": int(np.sum(weight == 0.0)),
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
        frame_weight=weight,
        frame_statistic=frames.statistic,
    )
