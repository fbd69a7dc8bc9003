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
* with ``view_errors``, a correction of every view's ``camK_T_target`` (6 per
  view), held by a per-view pose sigma (docs/noise-estimation.md#per-view-pose-errors).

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

Robust per frame (``loss``, default Huber): each frame's robot prior is
weighted by how far its standardised robot correction lies from the data's
own scale, reweighted inside the variance-component rounds; a frame whose
chain cannot close (its robot or its view pose off) is down-weighted or
dropped instead of moving X (docs/noise-estimation.md#frames-the-chain-cannot-close).
A robust loss per row (``residual_loss``, scipy's ``rho`` with
``residual_f_scale`` in sigmas) acts on every whitened residual through
``r -> f sign(r) sqrt(rho((r / f)^2))``, whose half sum of squares is the
robust cost. The Jacobian is by finite
differences on the sparsity pattern (a corner sees X, Y, its camera's rig
transform, the systematic parameters and its own frame's robot correction).
The covariance of X, Y (and rig, systematic) is their block of
``inv(J^T J)`` on the whitened problem (formed through its block-arrow
structure, :mod:`handeye_cli.core.solve.bundle_normal`), so the robot
corrections are marginalised; with a robust loss, ``J`` is that of the transformed residual,
in which outliers weigh less.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.motions import rotation_axis_spread
from handeye_cli.core.names import Configuration
from handeye_cli.core.solve import PARALLEL_SPREAD_DEG, solve
from handeye_cli.core.solve.bundle_jackknife import (
    CORNER_JACKKNIFE_BLOCKS,
    COVARIANCES,
    JACKKNIFE_FOLDS,
    frame_jackknife,
)
from handeye_cli.core.solve.bundle_linear import ComponentRounds, linearised_refit, sigmas_of
from handeye_cli.core.solve.bundle_problem import (
    SINGULAR_RTOL,
    STEP_SCALE_M,
    Problem,
    inverse_normal,
    minimise,
    pnp_pose_sigma,
    pnp_starts,
)
from handeye_cli.core.solve.bundle_result import BundleResult, result, with_covariance
from handeye_cli.core.solve.bundle_views import (
    HEIGHT_FOR,
    MIN_CORNER_SIGMA_PX,
    MIN_CORNERS,
    flatten_views,
    read_views,
    rig_start,
)
from handeye_cli.core.solve.refine import F_SCALE, LOSSES
from handeye_cli.core.solve.refine_model import OUTLIER_FACTOR
from handeye_cli.core.solve.systematic import analyse_systematic, systematic_model
from handeye_cli.core.solve.variance import (
    estimate_components,
    frame_weights,
    robust_cost,
    single_thread_blas,
)
from handeye_cli.core.solve.vertical import VerticalConstraint
from handeye_cli.errors import InputError, UnsolvableError

__all__ = [
    "MIN_CORNERS",
    "MIN_CORNER_SIGMA_PX",
    "SINGULAR_RTOL",
    "STEP_SCALE_M",
    "BundleResult",
    "bundle_adjust",
]

#: Smallest robot (and per-view pose) sigma taken from the data, as a fraction of the stated (start) one.
MIN_ROBOT_SIGMA_FRACTION = 1e-3
ROBOT_AND_VIEW_GROUPS = ("robot_rad", "robot_m", "cam_rad", "cam_m")


def _check_arguments(
    loss: str,
    residual_loss: str,
    robot_sigma_mm: float,
    robot_sigma_deg: float,
    corner_sigma_px: float | None,
    f_scale: float,
    residual_f_scale: float,
    covariance: str,
) -> None:
    if covariance not in COVARIANCES:
        raise InputError(f"covariance: expected one of {', '.join(COVARIANCES)}, got {covariance!r}")
    for name, word in (("loss", loss), ("residual_loss", residual_loss)):
        if word not in LOSSES:
            raise InputError(f"{name}: expected one of {', '.join(LOSSES)}, got {word!r}")
    given_sigmas = {
        "robot_sigma_mm": robot_sigma_mm,
        "robot_sigma_deg": robot_sigma_deg,
        "f_scale": f_scale,
        "residual_f_scale": residual_f_scale,
    }
    if corner_sigma_px is not None:
        given_sigmas["corner_sigma_px"] = corner_sigma_px
    for name, value in given_sigmas.items():
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"{name}: expected a positive number, got {value}")


def _check_dof(
    dof: int | None, P_seen: np.ndarray, configuration: Configuration, constraint: VerticalConstraint | None
) -> tuple[int, VerticalConstraint | None]:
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
    loss: str = "huber",
    f_scale: float = F_SCALE,
    residual_loss: str = "linear",
    residual_f_scale: float = 3.0,
    estimate_noise: bool = False,
    view_errors: bool = False,
    covariance: str = "model",
    jackknife_blocks: int = CORNER_JACKKNIFE_BLOCKS,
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
    loss : {"huber", "linear", "soft_l1", "cauchy"}
        Robust loss of each frame, on its robot prior: the frame's robot correction, standardised,
        against the data's own scale (docs/noise-estimation.md#frames-the-chain-cannot-close); a frame
        beyond ``OUTLIER_FACTOR * f_scale`` scales is dropped. ``linear``: every frame at weight 1.
    f_scale : float
        Where the frame loss bends, in the data's scales (``mad_sigma``, floored at the model's 1).
    residual_loss : {"linear", "soft_l1", "huber", "cauchy"}
        Robust loss on every whitened residual row (corners and priors) on its own.
    residual_f_scale : float
        Whitened residual at which ``residual_loss`` starts to bend (sigmas).
    estimate_noise : bool
        Estimate the corner sigma of every camera and the robot's rotation
        and translation sigmas from the residuals by variance-component
        estimation (:mod:`handeye_cli.core.solve.variance`), starting from the
        values given; the height's sigma stays as stated.
    view_errors : bool, optional
        Give every view's pose a correction (6 unknowns) held by a per-view pose sigma, a variance
        component of its own (``cam_rad``, ``cam_m``) estimated from the data, started at what the
        corners alone say a PnP pose is good to (docs/noise-estimation.md#per-view-pose-errors).
        Off by default: per frame it has the same six degrees of freedom as the robot correction, and
        the variance components then split a frame's error between the two arbitrarily.
    covariance : {"model", "model_or_jackknife", "model_or_exact_jackknife"}
        The reported covariance: ``inv(J^T J)``, or that scaled up to a delete-a-block jackknife's over
        frames where the jackknife's is larger (:mod:`handeye_cli.core.solve.bundle_jackknife`, up to
        ``jackknife_blocks`` folds). ``model_or_jackknife``: each fold one Gauss-Newton step from the
        solution with the noise re-estimated on the linearised rows
        (:mod:`handeye_cli.core.solve.bundle_linear`; exact refits with a ``residual_loss``);
        ``model_or_exact_jackknife``: each fold an exact refit by this same estimator, warm-started.
    jackknife_blocks : int
        Most blocks of frames in that jackknife (each frame its own block up to this many).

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
    _check_arguments(
        loss,
        residual_loss,
        robot_sigma_mm,
        robot_sigma_deg,
        corner_sigma_px,
        f_scale,
        residual_f_scale,
        covariance,
    )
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
    corner_sigma_px = pnp_sigma if corner_sigma_px is None else float(corner_sigma_px)
    rig0 = rig_start(pnp, n_cam, cam0_T_cams, estimate_rig)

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
        data=flatten_views(views, n, n_cam),
        rig0=rig0,
        X0=X0,
        Y0=Y0,
        model=model,
        basis=basis,
        dof=dof,
        constraint=constraint,
        estimate_rig=estimate_rig,
        view_errors=bool(view_errors),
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
    if problem.n_views:
        given["cam_rad"], given["cam_m"] = pnp_pose_sigma(views, cameras, pnp, corner_sigma_px)
    floors.update({g: MIN_ROBOT_SIGMA_FRACTION * given[g] for g in given if g in ROBOT_AND_VIEW_GROUPS})

    def split(sigmas: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        view = np.repeat([sigmas["cam_rad"], sigmas["cam_m"]], 3) if problem.n_views else np.zeros(6)
        return (
            np.array([sigmas[g] for g in cam_groups]),
            problem.robot_sigma(sigmas["robot_rad"], sigmas["robot_m"]),
            view,
        )

    cost_before = robust_cost(problem.residuals(x0, *split(given)), residual_loss, residual_f_scale)
    current = {"x": x0}

    def solve_once(sigmas: Mapping[str, float]) -> tuple[np.ndarray, Any, Any, tuple[Any, ...]]:
        split_sigmas = split(sigmas)
        for _ in range(MAX_REWEIGHTS):
            res = minimise(
                problem, current["x"], split_sigmas, residual_loss, residual_f_scale, sparsity, distance_m
            )
            current["x"] = res.x  # the next solve starts here (warm start)
            cov_full = inverse_normal(problem, res.jac)
            used = problem.frame_weight.copy()
            frames = frame_weights(
                problem.robot_statistics(res.x, cov_full, split_sigmas[1]),
                loss,
                f_scale,
                floor=FRAME_SCALE_FLOOR,
                outlier_factor=OUTLIER_FACTOR,
            )
            if np.max(np.abs(frames.weights - used)) < WEIGHT_ATOL or _too_few(frames.weights, problem):
                break
            problem.frame_weight = frames.weights  # solve again with the new weights
        return res.fun, res.jac, cov_full, (res, cov_full, split_sigmas, used, frames)

    rounds = ComponentRounds(n, floors)

    with single_thread_blas():
        if estimate_noise:
            noise, state = estimate_components(
                solve_once,
                groups,
                given,
                floors=floors,
                settled=_settled,
                row_weights=lambda state: problem.row_weights_for(state[3]),
                redundancy=rounds.redundancy,
                update=rounds.settle,
            )
        else:
            _, J, cov_full, state = solve_once(given)
            noise = None
    res, cov_full, split_sigmas, used, frames = state
    out = result(
        problem, res, cov_full, split_sigmas, analysis, noise,
        cost_before=cost_before,
        reproj_start=np.concatenate(problem.pixel_errors(x0)),
        sigma_estimated=sigma_estimated or (noise is not None),
        loss=loss,
        f_scale=f_scale,
        residual_loss=residual_loss,
        frame_weights=used,
        frames=frames,
    )  # fmt: skip
    if covariance == "model":
        return with_covariance(out, None, covariance)

    refits = _fold_refits(covariance, residual_loss)
    sums = rounds.sums_of(state) if refits == "linearised" else None

    def refit_linearised(keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # one Gauss-Newton step from the solution on the frames kept, the noise re-estimated on the rows
        assert sums is not None
        return linearised_refit(
            sums, res.x, sigmas_of(problem, split_sigmas), keep, estimate_noise=estimate_noise, floors=floors
        )

    def refit_exact(keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # the same estimator on the frames kept, started at the full solution and (when estimated) its noise
        corner_px = float(np.median(out.corner_sigma_px_per_camera)) if estimate_noise else corner_sigma_px
        fold = bundle_adjust(
            P[keep], [observations[i] for i in keep], cameras, obj, configuration,
            robot_sigma_mm=out.robot_sigma_mm if estimate_noise else robot_sigma_mm,
            robot_sigma_deg=out.robot_sigma_deg if estimate_noise else robot_sigma_deg,
            corner_sigma_px=None if (sigma_estimated and not estimate_noise) else corner_px,
            cam0_T_cams=out.cam0_T_cams if (estimate_rig or cam0_T_cams is not None) else None,
            estimate_rig=estimate_rig, X0=out.X, Y0=out.Y, dof=dof, constraint=constraint,
            systematic=systematic, loss=loss, f_scale=f_scale, residual_loss=residual_loss,
            residual_f_scale=residual_f_scale, estimate_noise=estimate_noise, view_errors=view_errors,
        )  # fmt: skip
        return fold.X, fold.Y

    refit = refit_linearised if refits == "linearised" else refit_exact
    jackknife = frame_jackknife(refit, seen, out.X, out.Y, out.covariance, jackknife_blocks, refits)
    return with_covariance(out, jackknife, covariance)


def _fold_refits(covariance: str, residual_loss: str) -> str:
    """How the frame jackknife's folds are solved: linearised, but exactly with a robust loss on every row
    (which is not a row scaling of the whitened rows) or when asked for."""
    refits = JACKKNIFE_FOLDS[covariance]
    return "exact" if refits == "linearised" and residual_loss != "linear" else refits


#: Reweighting stops when no frame's weight changes by more than this between two solves.
WEIGHT_ATOL = 1e-3
#: At most this many solves at one set of sigmas (the weights of a loss that bends settle in 2 to 4).
MAX_REWEIGHTS = 8
#: The frame loss's scale is at least the model's own: a set whose frames agree better than their
#: sigmas say (a robot better than stated) is not searched for outliers at its own, smaller, spread.
FRAME_SCALE_FLOOR = 1.0


def _too_few(weights: np.ndarray, problem: Problem) -> bool:
    """Fewer than 3 frames with corners would keep weight: keep the weights of the last solve instead."""
    return int(np.sum((weights > 0) & problem.seen)) < 3


#: The noise estimate has settled when X, Y move by less than this fraction of their sigma between rounds
#: and their sigmas change by less than this fraction.
SETTLED_FRACTION = 0.01


def _settled(previous: Any, state: Any) -> bool:
    """X, Y and their sigmas no longer move between two rounds of the noise estimate."""
    (res0, cov0, _, w0, _), (res1, cov1, _, w1, _) = previous, state
    sd0, sd1 = np.sqrt(cov0.diagonal()[:12]), np.sqrt(cov1.diagonal()[:12])
    moved = np.max(np.abs(res1.x[:12] - res0.x[:12]) / sd1)
    reweighted = np.max(np.abs(w1 - w0)) >= WEIGHT_ATOL
    return bool(
        moved < SETTLED_FRACTION and np.max(np.abs(sd1 / sd0 - 1.0)) < SETTLED_FRACTION and not reweighted
    )
