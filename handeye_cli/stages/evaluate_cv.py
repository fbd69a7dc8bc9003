"""Refits of a calibration on subsets of its poses: the cross-validation and the error-against-poses curve.

Two ways to refit (``--refit``):

* ``linearised`` (default): a refined calibration's folds are one Gauss-Newton
  step from the full solution (:mod:`handeye_cli.core.influence`, docs/evaluate.md):
  on corners, the bundle with each pose's robot correction eliminated
  (docs/errors.md#linearised-refits); on pose pairs, the errors-in-variables
  refinement from its own analytic Jacobian, its robust weights and estimated
  noise held at the full set's. The normal equations are built once, so every
  fold costs a 12x12 solve. A calibration of a closed-form solver (no
  refinement) is re-solved on each subset; so is one whose refinement the
  linearisation does not model (a robust loss in the corner bundle, a
  systematic robot model).
* ``exact``: every subset re-solved from scratch through
  :func:`handeye_cli.stages.solve.run` with the calibration's own options.

``--cv auto`` (the default) is leave-one-out with linearised refits, at most
:data:`AUTO_MAX_FOLDS` folds where each fold is a whole re-solve.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from handeye_cli.convert import UNKNOWNS
from handeye_cli.core import evaluate as ev
from handeye_cli.core import influence, se3
from handeye_cli.core.solve import VerticalConstraint, loop_residuals, solve
from handeye_cli.errors import HandeyeError, UnsolvableError
from handeye_cli.io.views import Calibration, PoseSet
from handeye_cli.stages import solve as solve_stage
from handeye_cli.stages.evaluate_measure import PoseData, measure, rms

#: The ways to refit on a subset (``--refit``); the first is the default.
REFITS = ("linearised", "exact")
_HEIGHTS = ("target_height_m", "target_z_in_base_m", "camera_z_on_flange_m")
#: A calibration off the linearised model's optimum by more than this many sigmas is first moved there.
RECENTRE_SIGMA = 0.01
#: At most this many such moves (each relinearises).
RECENTRE_ITERATIONS = 3
#: ``--cv auto`` with refits that re-solve: at most this many folds (each a whole solve).
AUTO_MAX_FOLDS = 10
#: ... and this many subset sizes on the error-against-poses curve.
AUTO_CURVE_SIZES = 6


@dataclass(frozen=True, eq=False)
class Refitter:
    """How subsets are solved: ``fit(positions)`` gives X, Y and the RMS loop residual on those poses.

    ``fit`` raises :class:`handeye_cli.errors.HandeyeError` when the subset cannot be solved.
    """

    method: str  # "linearised" or "exact"
    reason: str  # why, in words, for the report
    fit: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, float, float]]

    def describe(self) -> dict:
        return {"method": self.method, "reason": self.reason}


def solve_subset(
    poses: PoseSet, positions, options: solve_stage.SolveOptions
) -> tuple[np.ndarray, np.ndarray, Calibration]:
    """Solve on the poses at ``positions`` (of ``poses``, not decoded again); X, Y and the calibration."""
    calib = solve_stage.run(poses.subset(positions), options=options, provenance={})
    X, Y = calib.unknowns()
    return X, Y, calib


def resolved_with(options: solve_stage.SolveOptions) -> dict:
    return {"solver": options.solver, "refine": bool(options.refine)}


def _exact(data: PoseData, options: solve_stage.SolveOptions, reason: str) -> Refitter:
    import dataclasses

    # a fold's covariance is never read: no frame jackknife inside each fold (docs/noise-estimation.md)
    fold_options = dataclasses.replace(options, covariance="model")

    def fit(positions):
        X, Y, calib = solve_subset(data.arrays, positions, fold_options)
        d = calib.raw["diagnostics"]
        return X, Y, d["loop_rot_rms_deg"], d["loop_trans_rms_mm"]

    return Refitter("exact", reason, fit)


def _closed_form(doc: dict, data: PoseData, options: solve_stage.SolveOptions, source: str) -> Refitter:
    """Re-solve with the calibration's linear solver on the arrays (what `solve` runs, less its document)."""
    a = data.arrays
    constraint = constraint_of(doc, options)
    dof = options.dof if options.dof is not None else doc.get("dof")

    def fit(positions):
        P, C = a.base_T_flange[positions], a.cam_T_target[positions]
        try:
            r = solve(
                P,
                C,
                a.configuration,
                solver=options.solver,
                constraints=constraint,
                dof=dof,
                pairs=options.pairs,
            )
        except HandeyeError as err:  # as `solve` says it: naming the input
            raise type(err)(f"{source}: {err}") from err
        rot, trans = loop_residuals(r.X, r.Y, P, C, a.configuration)
        return r.X, r.Y, rms(rot), rms(trans)

    return Refitter("exact", "closed-form solver without refinement: re-solved, cheaply", fit)


def constraint_of(doc: dict, options: solve_stage.SolveOptions) -> VerticalConstraint | None:
    merged, _ = solve_stage.merged_constraints(doc, options.constraints)
    fields = {k: merged[k] for k in solve_stage.CONSTRAINT_OPTIONS if k in merged}
    return VerticalConstraint(**fields) if fields else None


def _recentred(blocks_at, X, Y):
    """Blocks at the model's optimum: (blocks, X, Y), or why not (str).

    A calibration from elsewhere (or perturbed) is not this model's optimum: the
    linearisation point is moved there first, at most :data:`RECENTRE_ITERATIONS` times.
    """
    everything = None
    for _ in range(RECENTRE_ITERATIONS):
        blocks = blocks_at(X, Y)
        if everything is None:
            everything = np.ones((1, len(blocks.information)), dtype=bool)
        step, ok = influence.subset_steps(blocks, everything)
        if not ok[0]:
            return "the linearised refinement is singular on all poses"
        if influence.step_size_sigma(blocks, step[0]) <= RECENTRE_SIGMA:
            break
        X, Y = influence.apply_step(X, Y, step[0])
    return blocks, X, Y


def _corner_model(doc: dict, data: PoseData, calibration: dict, options, X, Y):
    """The corner bundle linearised at (X, Y), robot corrections eliminated, or why not (str)."""
    summary = (calibration.get("diagnostics") or {}).get("refinement") or {}
    loss = summary.get("loss") or options.loss or "linear"  # None (older calibrations): linear
    if loss not in ("linear", "huber"):
        return f"the corner bundle has the robust loss {loss!r}, which its linearisation does not model"
    residual_loss = summary.get("residual_loss", "linear")
    if residual_loss != "linear":
        return f"the corner bundle has the per-corner loss {residual_loss!r}, which its linearisation does not model"
    sigma = summary.get("corner_sigma_px")
    if sigma is None or not all(data.views):
        return "the calibration states no corner sigma, or a pose has no corners"
    a = data.arrays
    # each camera's own sigma when the refinement estimated them (variance components)
    noise = (calibration.get("uncertainty") or {}).get("noise") or {}
    ids = {c.camera.camera_id for c in data.corners}
    per_camera = {i: (noise.get(f"corner_sigma_px.{i}") or {}).get("estimate", sigma) for i in ids}
    fn, rows = influence.corner_residuals(data.views, a.configuration, per_camera)
    prior = None
    if data.dof == 4:
        merged, _ = solve_stage.merged_constraints(doc, options.constraints)
        given = [k for k in _HEIGHTS if merged.get(k) is not None]
        if not given or not merged.get("sigma_m"):
            return "a 4-DOF calibration without a height and its sigma"
        prior = influence.height_prior(given[0], merged[given[0]], merged["sigma_m"], a.base_T_flange[0])
    robot_mm = summary.get("robot_sigma_mm", options.robot_sigma_mm)
    robot_deg = summary.get("robot_sigma_deg", options.robot_sigma_deg)
    sigma_xi = influence.robot_sigma(robot_mm, robot_deg, data.dof)
    # the per-frame robust weights of the bundle's robot priors, held at the full set's
    by_index = {c["index"]: c.get("weight", 1.0) for c in calibration.get("robot_corrections") or []}
    weights = np.array([by_index.get(i, 1.0) for i in a.indices])
    return _recentred(
        lambda X_, Y_: influence.pose_blocks(
            fn, rows, X_, Y_, a.base_T_flange, sigma_xi, dof=data.dof, prior_fn=prior, weights=weights
        ),
        X,
        Y,
    )


@dataclass(frozen=True, eq=False)
class PairNoise:
    """The noise of the pose-pair model a calibration ended with (what `solve` estimated, else its options)."""

    cam_cov: np.ndarray  # (N, 6, 6) over the right perturbation [rotvec (rad), t (m)] of cam_T_target
    robot_cov: np.ndarray  # (k, k) robot correction, layout of influence.robot_sigma
    robot_sigma_deg: float
    robot_sigma_mm: float
    cam_sigma_deg: float | None  # None: per-pose covariances
    cam_sigma_mm: float | None
    camera_source: str  # in words


def pair_noise(data: PoseData, calibration: dict, options, X, Y) -> PairNoise:
    """The camera covariance per pose and the robot's, as the pose-pair refinement takes them.

    The pose set's per-pose covariances (``cov_cam_T_target``, scaled by the
    estimated factor) wherever every pose has one, unless the refinement says it
    used per-axis sigmas; else the per-axis sigmas the refinement ended with;
    else, as `solve` takes them, the loop scatter at (X, Y) less the robot's share.
    """
    summary = (calibration.get("diagnostics") or {}).get("refinement") or {}
    noise = (calibration.get("uncertainty") or {}).get("noise") or {}
    a = data.arrays
    robot_mm = float(summary.get("robot_sigma_mm", options.robot_sigma_mm))
    robot_deg = float(summary.get("robot_sigma_deg", options.robot_sigma_deg))
    robot_cov = np.diag(influence.robot_sigma(robot_mm, robot_deg, data.dof) ** 2)
    per_pose = str(summary.get("cam_covariances", "per pose")).startswith("per pose")
    if per_pose and a.cov_cam_T_target is not None:
        scale = (noise.get("cam_covariance_scale") or {}).get("estimate", 1.0)
        cov = scale**2 * np.asarray(a.cov_cam_T_target, dtype=float)
        where = "the pose set's per-pose covariances" + (
            f" x {scale:.3g}^2 (estimated)" if scale != 1.0 else ""
        )
        return PairNoise(cov, robot_cov, robot_deg, robot_mm, None, None, where)
    cam_deg, cam_mm, where = _cam_sigmas(data, summary, options, robot_deg, robot_mm, X, Y)
    axes = _camera_axes_sigmas(noise) if summary.get("cam_model") == "camera_axes" else None
    if axes is not None:
        from handeye_cli.core.solve.crlb import camera_frame_covariance

        tilt, roll, lateral, depth = axes
        cov = camera_frame_covariance(
            a.cam_T_target[:, :3, :3],
            np.radians([tilt, tilt, roll]),
            1e-3 * np.array([lateral, lateral, depth]),
        )
        where = "the refinement's camera-frame sigmas (tilt, roll, lateral, depth)"
    else:
        cam = np.repeat([np.radians(cam_deg), cam_mm / 1e3], 3) ** 2
        cov = np.broadcast_to(np.diag(cam), (len(a.indices), 6, 6))
    return PairNoise(cov, robot_cov, robot_deg, robot_mm, float(cam_deg), float(cam_mm), where)


def _camera_axes_sigmas(noise: dict) -> tuple[float, float, float, float] | None:
    """The refinement's camera-frame sigmas (tilt deg, roll deg, lateral mm, depth mm), or None."""
    keys = ("cam_tilt_sigma_deg", "cam_roll_sigma_deg", "cam_lateral_sigma_mm", "cam_depth_sigma_mm")
    values = [(noise.get(k) or {}).get("estimate") for k in keys]
    numbers = [float(v) for v in values if v is not None]
    if len(numbers) < len(keys):
        return None
    tilt, roll, lateral, depth = numbers
    return tilt, roll, lateral, depth


def _cam_sigmas(data: PoseData, summary: dict, options, robot_deg, robot_mm, X, Y):
    a = data.arrays
    cam_deg = summary.get("cam_sigma_deg", options.cam_sigma_deg)
    cam_mm = summary.get("cam_sigma_mm", options.cam_sigma_mm)
    if cam_deg is not None and cam_mm is not None:
        return cam_deg, cam_mm, "the refinement's camera sigmas" if summary else "the camera sigmas given"
    # as `solve` takes it: the loop scatter less the robot's share (here at the calibration)
    rot, trans = loop_residuals(X, Y, a.base_T_flange, a.cam_T_target, a.configuration)
    cam_deg = cam_deg or max(np.sqrt(max(np.mean(rot**2) / 3.0 - robot_deg**2, 0.0)), 1e-3)
    cam_mm = cam_mm or max(np.sqrt(max(np.mean(trans**2) / 3.0 - robot_mm**2, 0.0)), 1e-3)
    return cam_deg, cam_mm, "the loop scatter at the calibration, less the robot's share"


def _pair_model(doc: dict, data: PoseData, calibration: dict, options, X, Y):
    """The pose-pair refinement (robot corrections eliminated in its covariance) at (X, Y), or why not."""
    from handeye_cli.core.solve.refine import F_SCALE
    from handeye_cli.core.solve.refine_model import linearise, robust_weights
    from handeye_cli.stages.solve_refine import POSE_PAIR_LOSS

    a = data.arrays
    constraint = constraint_of(doc, options)
    source = None
    if data.dof == 4:
        if constraint is None or not constraint.given() or not constraint.sigma_m:
            return "a 4-DOF calibration without a height and its sigma"
        source = constraint.given()[0]
    summary = (calibration.get("diagnostics") or {}).get("refinement") or {}
    # the loss the refinement ran with (None: `solve`'s pose-pair default), its weights held at the full set's
    loss = summary.get("loss") or options.loss or POSE_PAIR_LOSS
    f_scale = summary.get("f_scale", F_SCALE)
    noise = pair_noise(data, calibration, options, X, Y)
    C_inv = se3.invert_T(a.cam_T_target)

    def blocks_at(X_, Y_):
        lin = linearise(a.base_T_flange, C_inv, a.configuration, X_, Y_, data.dof, constraint, source)
        S = influence.pair_covariance(lin.J_P, noise.cam_cov, noise.robot_cov)
        w, _ = robust_weights(influence.whitened(lin.e, S), loss, f_scale)
        return influence.pair_blocks(lin.e, lin.J, S, w, lin.height, lin.height_grad)

    return _recentred(blocks_at, X, Y)


def _linear_model(doc: dict, data: PoseData, calibration: dict, options, X, Y):
    """The refinement's model linearised at (X, Y) (:class:`influence.PoseBlocks`), or why not (str)."""
    if options.systematic != "none":
        return f"the refinement has the systematic robot model {options.systematic!r}"
    if solve_stage.has_corners(doc):
        return _corner_model(doc, data, calibration, options, X, Y)
    return _pair_model(doc, data, calibration, options, X, Y)


def refitter(
    doc: dict,
    data: PoseData,
    calibration: dict,
    X: np.ndarray,
    Y: np.ndarray,
    options: solve_stage.SolveOptions,
    method: str,
    source: str,
) -> Refitter:
    """The refits ``method`` asks for (:data:`REFITS`), falling back to exact where it must, saying why."""
    if method == "exact":
        return _exact(data, options, "--refit exact: every subset re-solved from scratch")
    if not options.refine:
        return _closed_form(doc, data, options, source)
    model = _linear_model(doc, data, calibration, options, X, Y)
    if isinstance(model, str):
        return _exact(data, options, f"re-solved: {model}")
    model, X0, Y0 = model
    a = data.arrays
    n = len(a.indices)

    def fit(positions):
        mask = np.zeros((1, n), dtype=bool)
        mask[0, np.asarray(positions, dtype=int)] = True
        steps, ok = influence.subset_steps(model, mask)
        if not ok[0]:
            raise UnsolvableError(
                f"{len(positions)} poses leave a direction of X or Y unobserved (linearised refit)"
            )
        X_f, Y_f = influence.apply_step(X0, Y0, steps[0])
        rot, trans = loop_residuals(
            X_f, Y_f, a.base_T_flange[mask[0]], a.cam_T_target[mask[0]], a.configuration
        )
        return X_f, Y_f, rms(rot), rms(trans)

    reason = (
        "one Gauss-Newton step of the refinement from the full solution, robot corrections eliminated "
        "(--refit exact re-solves)"
    )
    return Refitter("linearised", reason, fit)


def resolve_cv(cv: str, refit: Refitter, n_poses: int) -> str:
    """``--cv auto``: leave-one-out when the refits are linearised (a 12x12 solve each), else at most
    :data:`AUTO_MAX_FOLDS` folds, each re-solved; any other value as given."""
    if ev.parse_cv(cv)[0] != "auto":
        return cv
    if refit.method == "linearised" or n_poses <= AUTO_MAX_FOLDS:
        return "loo"
    return f"kfold:{AUTO_MAX_FOLDS}"


def curve_sizes(refit: Refitter, n_poses: int) -> list[int]:
    """Subset sizes of the error-against-poses curve: fewer when each is re-solved."""
    return ev.subset_sizes(n_poses, 12 if refit.method == "linearised" else AUTO_CURVE_SIZES)


def cross_validation(
    data: PoseData, X: np.ndarray, refit: Refitter, options: solve_stage.SolveOptions, cv: str, seed: int
) -> tuple[dict, dict[int, dict]]:
    """Held-out loop residuals per pose, the poses that stand out, and the folds' spread of X."""
    requested = cv
    cv = resolve_cv(cv, refit, len(data.arrays.indices))
    scheme, k = ev.parse_cv(cv)
    a = data.arrays
    n = len(a.indices)
    folds = ev.fold_indices(n, scheme, k, np.random.default_rng(seed))
    held = {key: np.full(n, np.nan) for key in ("rot", "trans", "px", "train_rot", "train_trans")}
    fold_rows, deviations = [], []
    for f, out_of_fold in enumerate(folds):
        row: dict = {"fold": f, "held_out": [a.indices[i] for i in out_of_fold]}
        try:
            X_f, Y_f, train_rot, train_trans = refit.fit(np.setdiff1d(np.arange(n), out_of_fold))
        except HandeyeError as err:
            fold_rows.append({**row, "refused": str(err)})
            continue
        m = measure(X_f, Y_f, data)
        held["rot"][out_of_fold] = m["loop_rot_deg"][out_of_fold]
        held["trans"][out_of_fold] = m["loop_trans_mm"][out_of_fold]
        held["train_rot"][out_of_fold] = train_rot
        held["train_trans"][out_of_fold] = train_trans
        for i in out_of_fold:
            if m.get("reproj_px") and m["reproj_px"][i] is not None:
                held["px"][i] = m["reproj_px"][i]
        deviations.append(ev.transform_error(X_f, X))
        row.update({"train_rot_rms_deg": train_rot, "train_trans_rms_mm": train_trans})
        fold_rows.append(row)
    out: dict = {
        "method": "leave-one-out" if scheme == "loo" else f"{k}-fold",
        **({"requested": "auto"} if requested.strip().lower() == "auto" else {}),
        **({"seed": seed} if scheme == "kfold" else {}),
        "resolved_with": resolved_with(options),
        "refit": refit.describe(),
    }
    per_pose: dict[int, dict] = {}
    ok = np.nonzero(~np.isnan(held["rot"]))[0]
    if len(ok):
        z = ev.held_out_z(held["rot"][ok], held["trans"][ok], held["train_rot"][ok], held["train_trans"][ok])
        out["held_out_rot_rms_deg"] = rms(held["rot"][ok])
        out["held_out_trans_rms_mm"] = rms(held["trans"][ok])
        rot = np.array([e["rot_deg"] for e in deviations])
        trans = np.array([e["trans_mm"] for e in deviations])
        out["fold_deviation"] = {
            "transform": UNKNOWNS[a.configuration][0],
            "rot_rms_deg": rms(rot),
            "rot_max_deg": float(rot.max()),
            "trans_rms_mm": rms(trans),
            "trans_max_mm": float(trans.max()),
        }
        out["outlier_z"] = ev.OUTLIER_Z
        out["flagged"] = []
        for i, zi in zip(ok, z, strict=True):
            entry = {"held_out_rot_deg": float(held["rot"][i]), "held_out_trans_mm": float(held["trans"][i])}
            if not np.isnan(held["px"][i]):
                entry["held_out_reproj_rms_px"] = float(held["px"][i])
            entry["held_out_z"] = float(zi)
            per_pose[a.indices[i]] = entry
            if zi > ev.OUTLIER_Z:
                out["flagged"].append({"index": a.indices[i], **entry})
    out["folds"] = fold_rows
    return out, per_pose


def convergence(data: PoseData, refit: Refitter, options: solve_stage.SolveOptions, seed: int) -> dict:
    """Errors after solving on the first n poses of a seeded random order, for growing n."""
    n = len(data.arrays.indices)
    order = np.random.default_rng(seed).permutation(n)
    rows: list[dict[str, object]] = []
    for size in curve_sizes(refit, n):
        try:
            X, Y, _, _ = refit.fit(order[:size])
        except HandeyeError as err:
            rows.append({"n_poses": size, "refused": str(err)})
            continue
        m = measure(X, Y, data)
        row: dict[str, object] = {"n_poses": size, "loop_rot_rms_deg": rms(m["loop_rot_deg"])}
        row["loop_trans_rms_mm"] = rms(m["loop_trans_mm"])
        if "truth" in m:
            row["error_vs_truth"] = m["truth"]
        rows.append(row)
    return {
        "order": f"the first n poses of a random order (seed {seed}); loop residuals over all {n} poses",
        "resolved_with": resolved_with(options),
        "refit": refit.describe(),
        "rows": rows,
    }
