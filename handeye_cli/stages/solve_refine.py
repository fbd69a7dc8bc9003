"""`handeye solve`'s refinements: the pose-pair maximum likelihood and the corner bundle, as calibration blocks."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from handeye_cli.convert import UNKNOWNS
from handeye_cli.core.solve import loop_residuals
from handeye_cli.io.views import PoseSet

if TYPE_CHECKING:
    from handeye_cli.stages.solve import SolveOptions

PoseArrays = PoseSet
#: The pose-pair refinement's loss when none is asked for: robust by default (issue 11), bending at the
#: data's own scale (``refine.F_SCALE`` MAD scales) and dropping gross outliers.
POSE_PAIR_LOSS = "huber"
#: The corner bundle's loss when none is asked for: per frame, on its robot prior (a frame whose chain cannot
#: close is down-weighted or dropped; docs/noise-estimation.md#frames-the-chain-cannot-close).
CORNER_LOSS = "huber"
#: The camera's noise model on pose pairs without per-pose covariances (``refine.CAM_MODELS``).
POSE_PAIR_CAM_MODEL = "camera_axes"
#: The reported covariance: the model's, scaled up to the linearised block jackknife's where that is larger
#: (real streams whose neighbouring poses share errors; docs/solvers.md#pose-pairs-only).
POSE_PAIR_COVARIANCE = "model_or_jackknife"
#: The corner bundle's reported covariance: in every direction the larger of the model's and a delete-a-block
#: jackknife's over frames, linearised folds with their noise re-estimated; ``model_or_exact_jackknife``
#: refits each fold exactly (docs/noise-estimation.md#honest-uncertainty-the-frame-jackknife).
CORNER_COVARIANCE = "model_or_jackknife"


def refine_pose_pairs(arrays: PoseArrays, result, options: SolveOptions, constraint) -> dict:
    """Robot-world refinement with robot priors (docs/solvers.md#pose-pairs-only)."""
    from handeye_cli.core.solve.refine import refine

    cam_covariances = arrays.cov_cam_T_target
    loss = options.loss or POSE_PAIR_LOSS
    cam_model = POSE_PAIR_CAM_MODEL
    cam_deg, cam_mm, estimated = options.cam_sigma_deg, options.cam_sigma_mm, False
    if cam_deg is None or cam_mm is None:
        # no stated camera accuracy: take it from the linear solution's loop scatter, less the robot's share
        diag = result.diagnostics  # the linear solve's loop residuals, when it kept them (not formed twice)
        if len(diag.get("loop_rot_deg", ())) == len(arrays.indices) == len(diag.get("loop_trans_mm", ())):
            rot, trans = np.asarray(diag["loop_rot_deg"]), np.asarray(diag["loop_trans_mm"])
        else:
            rot, trans = loop_residuals(
                result.X, result.Y, arrays.base_T_flange, arrays.cam_T_target, arrays.configuration
            )
        rms_deg = float(np.sqrt(np.mean(rot**2) / 3.0))
        rms_mm = float(np.sqrt(np.mean(trans**2) / 3.0))
        cam_deg = cam_deg or max(np.sqrt(max(rms_deg**2 - options.robot_sigma_deg**2, 0.0)), 1e-3)
        cam_mm = cam_mm or max(np.sqrt(max(rms_mm**2 - options.robot_sigma_mm**2, 0.0)), 1e-3)
        estimated = True
    r = refine(
        arrays.base_T_flange,
        arrays.cam_T_target,
        arrays.configuration,
        result.X,
        result.Y,
        cam_sigma_deg=cam_deg,
        cam_sigma_mm=cam_mm,
        robot_sigma_deg=options.robot_sigma_deg,
        robot_sigma_mm=options.robot_sigma_mm,
        dof=result.dof,
        constraint=constraint,
        loss=loss,
        cam_covariances=cam_covariances,
        estimate_noise=options.estimate_noise,
        cam_model=cam_model,
        covariance=POSE_PAIR_COVARIANCE,
    )
    if r.noise is not None:
        robot_deg = float(np.degrees(r.noise.sigmas["robot_rad"]))
        robot_mm = float(1e3 * r.noise.sigmas["robot_m"])
        cam_deg, cam_mm = _isotropic_equivalent(r.noise.sigmas, cam_deg, cam_mm)
    else:
        robot_deg, robot_mm = options.robot_sigma_deg, options.robot_sigma_mm
    x_key, y_key = UNKNOWNS[arrays.configuration]
    sig = _transform_sigmas(x_key, y_key, r)
    weights = r.weights if r.weights is not None else np.ones(len(arrays.indices))
    rc = np.asarray(r.robot_corrections)
    # rows [rot_deg (3), trans_mm (3)] per pose: `solve` lists those it lists (stages/solve.listed_poses)
    corrections = np.concatenate([np.rad2deg(rc[:, :3]), 1e3 * rc[:, 3:]], axis=1)
    info = {
        "method": "maximum likelihood on the pose pairs, robot noise in the residual covariance "
        "(docs/solvers.md#pose-pairs-only)",
        "cam_sigma_deg": float(cam_deg),
        "cam_sigma_mm": float(cam_mm),
        "cam_sigma_estimated": estimated or r.noise is not None,
        "cam_covariances": "per pose, from the pose set"
        if cam_covariances is not None
        else "per-axis sigmas",
        "cam_model": "per-pose covariances" if cam_covariances is not None else cam_model,
        "robot_sigma_deg": robot_deg,
        "robot_sigma_mm": robot_mm,
        "loss": loss,
        "covariance_from": "the model's, x "
        f"{np.sqrt(max(r.diagnostics['jackknife_factor'], 1.0)):.3g} in sigma: the "
        f"{_CHECK_WORDS.get(r.diagnostics.get('covariance_check', ''), 'data')}'s "
        f"{np.sqrt(r.diagnostics['jackknife_factor']):.3g} x the model's where above 1"
        if POSE_PAIR_COVARIANCE == "model_or_jackknife"
        else "the model's",
        "jackknife_sigma_ratio": float(np.sqrt(r.diagnostics["jackknife_factor"])),
        **{k: v for k, v in r.diagnostics.items() if isinstance(v, (int, float, str, bool))},
        "dropped_poses": [arrays.indices[k] for k in np.flatnonzero(weights == 0.0).tolist()],
        "downweighted_poses": [
            arrays.indices[k] for k in np.flatnonzero((weights > 0.0) & (weights < 1.0)).tolist()
        ],
    }
    return {
        "sigmas": sig,
        "robot_corrections": corrections,
        "summary": info,
        "X": r.X,
        "Y": r.Y,
        "noise": noise_report(r.noise, options),
    }


#: The refinement's check of its covariance against the data (core/solve/refine_model.data_covariance).
_CHECK_WORDS = {"jackknife": "linearised block jackknife", "sandwich": "block sandwich (large set)"}


def _isotropic_equivalent(sigmas: dict, cam_deg: float, cam_mm: float) -> tuple[float, float]:
    """The camera's per-axis RMS sigmas (deg, mm) from the estimated components (``camera_axes``: 2 tilts, 1 roll)."""
    if "cam_rad" in sigmas:
        return float(np.degrees(sigmas["cam_rad"])), float(1e3 * sigmas["cam_m"])
    if "cam_rad_tilt" in sigmas:
        rad = np.sqrt((2 * sigmas["cam_rad_tilt"] ** 2 + sigmas["cam_rad_roll"] ** 2) / 3)
        m = np.sqrt((2 * sigmas["cam_m_lateral"] ** 2 + sigmas["cam_m_depth"] ** 2) / 3)
        return float(np.degrees(rad)), float(1e3 * m)
    return cam_deg, cam_mm


def _transform_sigmas(x_key: str, y_key: str, r) -> list[dict]:
    """1-sigma per axis of X and Y and each one's 6x6 covariance block.

    The covariance is of ``[rotation vector (rad), translation (m)]`` as left
    perturbations (``R = exp(dr) R_hat``, ``t = t_hat + dt``), the order of
    ``refine`` and ``bundle_adjust``; `grasp` propagates it with the
    rotation-translation correlation that per-axis sigmas lose.
    """
    cov = np.asarray(r.covariance)
    return [
        {
            "name": name,
            "rot_sigma_deg": [float(v) for v in rot],
            "trans_sigma_mm": [float(v) for v in trans],
            "covariance": cov[k : k + 6, k : k + 6].tolist(),
        }
        for name, rot, trans, k in (
            (x_key, r.sigma_X_deg, r.sigma_X_mm, 0),
            (y_key, r.sigma_Y_deg, r.sigma_Y_mm, 6),
        )
    ]


def refine_corners(
    doc: dict, source: str, arrays: PoseArrays, result, options: SolveOptions, constraint
) -> dict:
    """Reprojection refinement of every camera's corners with robot corrections (section 9)."""
    from handeye_cli.core.solve.bundle import bundle_adjust

    view = arrays if arrays.raw is doc else PoseSet.from_doc(doc, source)
    rig, corners = view.rig, view.corners
    if not options.estimate_rig:
        rig.require_complete("pass --estimate-rig")
    cams = rig.entries
    index = {cid: k for k, cid in enumerate(rig.camera_ids)}
    cameras = [rig.model(cid) for cid in rig.camera_ids]
    # all of them without --estimate-rig (require_complete above); unused with it
    cam0_T_cams = [T for T in rig.poses_in_order() if T is not None]
    observations = []
    for i in arrays.indices:
        row: list = [None] * len(cams)
        for v in corners.of(i):
            row[index[v.camera_id]] = {"corners_px": v.corners_px, "point_ids": v.point_ids}
        observations.append(row)
    r = bundle_adjust(
        arrays.base_T_flange,
        observations,
        cameras,
        corners.object_points_m,
        arrays.configuration,
        robot_sigma_mm=options.robot_sigma_mm,
        robot_sigma_deg=options.robot_sigma_deg,
        corner_sigma_px=options.corner_sigma_px,
        cam0_T_cams=None if options.estimate_rig else cam0_T_cams,
        estimate_rig=options.estimate_rig,
        X0=result.X,
        Y0=result.Y,
        dof=result.dof,
        constraint=constraint,
        systematic=options.systematic,
        loss=options.loss or CORNER_LOSS,
        estimate_noise=options.estimate_noise,
        covariance=options.covariance or CORNER_COVARIANCE,
    )
    x_key, y_key = UNKNOWNS[arrays.configuration]
    assert r.frame_weight is not None and r.frame_statistic is not None  # bundle_adjust sets both
    sources = {f["index"]: f["source"] for f in doc["frames"] if "source" in f}
    corrections = [
        {
            "index": i,
            "rot_deg": [float(v) for v in r.robot_correction_deg[k]],
            "trans_mm": [float(v) for v in r.robot_correction_mm[k]],
            "rot_sigma_deg": [float(v) for v in r.robot_correction_sigma_deg[k]],
            "trans_sigma_mm": [float(v) for v in r.robot_correction_sigma_mm[k]],
            "reproj_rms_px": float(r.reproj_rms_px_per_frame[k]),
            "weight": float(r.frame_weight[k]),
        }
        for k, i in enumerate(arrays.indices)
    ]
    weighed = [
        {
            "index": i,
            "weight": float(r.frame_weight[k]),
            "robot_statistic": float(r.frame_statistic[k]),
            **({"source": sources[i]} if i in sources else {}),
        }
        for k, i in enumerate(arrays.indices)
        if r.frame_weight[k] < 1.0
    ]
    info: dict[str, Any] = {
        "method": "reprojection refinement of every camera's corners with robot priors (docs/solvers.md#corner-bundle)",
        "corner_sigma_px": float(r.corner_sigma_px),
        "corner_sigma_estimated": bool(r.corner_sigma_estimated),
        "robot_sigma_deg": float(r.robot_sigma_deg),
        "robot_sigma_mm": float(r.robot_sigma_mm),
        "loss": options.loss or CORNER_LOSS,
        "downweighted_frames": [f for f in weighed if f["weight"] > 0.0],
        "dropped_frames": [f for f in weighed if f["weight"] == 0.0],
        "iterations": int(r.n_iterations),
        "cost_before": float(r.cost_before),
        "cost_after": float(r.cost_after),
        "cameras": len(cams),
        **{k: v for k, v in r.diagnostics.items() if isinstance(v, (int, float, str, bool))},
    }
    if r.systematic is not None and options.systematic != "none":
        names = r.systematic.model.parameter_names
        info["systematic"] = {
            "model": options.systematic,
            "values": {n: float(v) for n, v in zip(names, r.systematic_values, strict=True)},
            "sigmas": {
                n: (None if np.isnan(v) else float(v))
                for n, v in zip(names, r.systematic_sigmas, strict=True)
            },
            "unobservable": list(r.systematic.unobservable),
        }
    sig = _transform_sigmas(x_key, y_key, r)
    return {
        "sigmas": sig,
        "robot_corrections": corrections,
        "summary": info,
        "X": r.X,
        "Y": r.Y,
        "reproj_rms_px": float(r.reproj_rms_px),
        "cam0_T_cams": r.cam0_T_cams,
        "noise": noise_report(r.noise, options),
    }


_NOISE_UNITS = {
    "robot_m": ("robot_sigma_mm", 1e3),
    "robot_rad": ("robot_sigma_deg", float(np.degrees(1.0))),
    "cam_m": ("cam_sigma_mm", 1e3),
    "cam_rad": ("cam_sigma_deg", float(np.degrees(1.0))),
    "cam_m_lateral": ("cam_lateral_sigma_mm", 1e3),  # across the optical axis (x, y of the camera)
    "cam_m_depth": ("cam_depth_sigma_mm", 1e3),  # along it
    "cam_rad_tilt": ("cam_tilt_sigma_deg", float(np.degrees(1.0))),  # about the camera's x, y
    "cam_rad_roll": ("cam_roll_sigma_deg", float(np.degrees(1.0))),  # about its optical axis
    "cam_scale": ("cam_covariance_scale", 1.0),  # 1-sigma factor on the pose set's covariances
}


def noise_report(noise, options: SolveOptions) -> dict | None:
    """The variance-component estimate in human units (``_mm``, ``_deg``, ``_px``), or None."""
    if noise is None:
        return None
    out: dict = {
        "method": "variance-component estimation from the residuals (Foerstner; docs/solvers.md)",
        "iterations": int(noise.iterations),
        "converged": bool(noise.converged),
    }
    for group, sigma in noise.sigmas.items():
        if group.startswith("corner_px."):
            key, factor = f"corner_sigma_px.{group.split('.', 1)[1]}", 1.0
        else:
            key, factor = _NOISE_UNITS[group]
        out[key] = {
            "estimate": float(sigma * factor),
            "given": float(noise.given[group] * factor),
            "from_data": bool(noise.estimated[group]),
            "redundancy": float(noise.redundancy[group]),
        }
    return out
