"""`handeye solve`: pose set in, calibration document out (no files touched here)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.convert import UNKNOWNS, pose_with_matrix
from handeye_cli.core.se3 import rotation_distance
from handeye_cli.core.solve import VerticalConstraint, loop_residuals, solve
from handeye_cli.errors import HandeyeError, InputError
from handeye_cli.model import Configuration, pose_from_dict, pose_to_dict, schema_id
from handeye_cli.stages.solve_text import noise_words, ros_static_transform, summary  # noqa: F401 (re-exported)

#: Constraint keys of the pose set (docs/four-dof.md#what-the-user-gives) and the CLI options that override them.
CONSTRAINT_OPTIONS = {
    "target_height_m": "--target-height-mm",
    "target_z_in_base_m": "--target-z-in-base-mm",
    "camera_z_on_flange_m": "--camera-z-on-flange-mm",
    "sigma_m": "--constraint-sigma-mm",
    "target_flat": "--target-flat",
}


#: 1-sigma of a height given without one (a caliper or CAD number), m; reported where used.
DEFAULT_HEIGHT_SIGMA_M = 0.0005


@dataclass(frozen=True, kw_only=True)
class SolveOptions:
    """What the user asked for; lengths in metres, angles in degrees as the CLI gives them."""

    solver: str = "kronecker"
    dof: int | None = None
    pairs: str = "all"
    constraints: dict | None = None  # overrides of the pose set's constraints, metres
    refine: bool | None = None  # None: refine when the pose set has corners
    robot_sigma_mm: float = 0.2
    robot_sigma_deg: float = 0.02
    cam_sigma_mm: float | None = None
    cam_sigma_deg: float | None = None
    loss: str = "linear"
    corner_sigma_px: float | None = None  # None: from the PnP residuals
    estimate_rig: bool = False
    systematic: str = "none"
    estimate_noise: bool = True  # variance components from the residuals; False trusts the sigmas given


@dataclass(frozen=True, kw_only=True, eq=False)
class PoseArrays:
    """The reference camera's view of a pose set, as arrays."""

    configuration: Configuration
    indices: list[int]  # frame indices of the pose set
    base_T_flange: np.ndarray  # (N, 4, 4) reported flange in base, m
    cam_T_target: np.ndarray  # (N, 4, 4) board in cam0, m
    cov_cam_T_target: np.ndarray | None = None  # (N, 6, 6) when every cam0 observation carries one


def pose_arrays(doc: dict, source: str) -> PoseArrays:
    """Robot poses and cam0 board poses of every frame that cam0 observed."""
    P, C, idx, cov = [], [], [], []
    for f in doc["frames"]:
        obs = [o for o in f["observations"] if o["camera_id"] == "cam0"]
        if not obs:
            continue
        where = f"{source}: frames[{f['index']}]"
        P.append(pose_from_dict(f["base_T_flange"], f"{where}.base_T_flange"))
        C.append(pose_from_dict(obs[0]["cam_T_target"], f"{where}.cam_T_target"))
        idx.append(int(f["index"]))
        cov.append(obs[0].get("cov_cam_T_target"))
    if not P:
        raise InputError(f"{source}: no frame has an observation by cam0, the reference camera")
    return PoseArrays(
        configuration=Configuration(doc["configuration"]),
        indices=idx,
        base_T_flange=np.stack(P),
        cam_T_target=np.stack(C),
        cov_cam_T_target=np.asarray(cov, dtype=float) if all(c is not None for c in cov) else None,
    )


def merged_constraints(doc: dict, overrides: dict | None) -> tuple[dict, dict]:
    """The pose set's constraints with the command line's on top, and where each came from."""
    merged = {k: v for k, v in (doc.get("constraints") or {}).items() if v is not None}
    source = {k: f"{k} of the pose set" for k in merged}
    for key, value in (overrides or {}).items():
        if value is not None:
            merged[key] = value
            source[key] = CONSTRAINT_OPTIONS[key]
    heights = ("target_height_m", "target_z_in_base_m", "camera_z_on_flange_m")
    if "sigma_m" not in merged and any(k in merged for k in heights):
        # a height needs its accuracy to enter the refinement and the uncertainty; say it was assumed
        merged["sigma_m"] = DEFAULT_HEIGHT_SIGMA_M
        source["sigma_m"] = f"default {DEFAULT_HEIGHT_SIGMA_M * 1e3:g} mm (--constraint-sigma-mm)"
    return merged, source


def _constraint(merged: dict) -> VerticalConstraint | None:
    fields = {k: merged[k] for k in CONSTRAINT_OPTIONS if k in merged}
    return VerticalConstraint(**fields) if fields else None


def run(doc: dict, *, source: str, options: SolveOptions, provenance: dict) -> dict:
    """Solve a validated pose set; return the calibration document.

    Raises
    ------
    InputError, UnsolvableError
        From the solver's checks, with the motion or option to add.
    """
    arrays = pose_arrays(doc, source)
    cfg = arrays.configuration
    merged, constraint_source = merged_constraints(doc, options.constraints)
    constraint = _constraint(merged)
    dof = options.dof if options.dof is not None else doc.get("dof")
    try:
        result = solve(
            arrays.base_T_flange,
            arrays.cam_T_target,
            cfg,
            solver=options.solver,
            constraints=constraint,
            dof=dof,
            pairs=options.pairs,
        )
        with_corners = has_corners(doc)
        refine = with_corners if options.refine is None else options.refine
        if refine and with_corners:
            refinement = _refine_corners(doc, source, arrays, result, options, constraint)
        elif refine:
            refinement = _refine_pose_pairs(arrays, result, options, constraint)
        else:
            refinement = None
    except HandeyeError as err:  # the maths knows no file names: say which input it was
        if str(err).startswith(source):
            raise
        raise type(err)(f"{source}: {err}") from err
    X, Y = (refinement["X"], refinement["Y"]) if refinement else (result.X, result.Y)
    diag = dict(result.diagnostics)
    rot_deg, trans_mm = loop_residuals(X, Y, arrays.base_T_flange, arrays.cam_T_target, cfg)
    x_key, y_key = UNKNOWNS[cfg]
    out: dict = {
        "schema": schema_id("calibration"),
        "configuration": cfg.value,
        "solver": options.solver + ("+refine" if refinement else ""),
        "dof": int(result.dof),
        x_key: pose_with_matrix(X),
        y_key: pose_with_matrix(Y),
    }
    if doc.get("cameras"):
        out["cameras"] = doc["cameras"]
    vc = diag.pop("vertical_correction", None)
    if vc is not None and not vc.get("applied") and "not used" not in vc.get("reason", ""):
        vc = None  # 6-DOF without a height given: nothing to say about a height (issue 10 item 7)
    if vc is not None:
        vc = dict(vc)
        if vc.get("source") in constraint_source:
            vc["given_by"] = constraint_source[vc["source"]]
        if "sigma_m" in constraint_source:
            vc["sigma_given_by"] = constraint_source["sigma_m"]
        out["vertical_correction"] = vc
    out["residuals"] = [
        {"index": i, "rot_deg": float(r), "trans_mm": float(t)}
        for i, r, t in zip(arrays.indices, rot_deg, trans_mm, strict=True)
    ]
    out["observability"] = _observability(diag, result.dof)
    out["uncertainty"] = _uncertainty(cfg, refinement, vc)
    if refinement is not None:
        out["robot_corrections"] = refinement["robot_corrections"]
        if "reproj_rms_px" in refinement:
            out["reproj_rms_px"] = refinement["reproj_rms_px"]
    rig = None
    if refinement is not None and "cam0_T_cams" in refinement and len(out.get("cameras", [])) > 1:
        out["cameras"] = _rig_cameras(out["cameras"], refinement["cam0_T_cams"], options.estimate_rig)
        rig = "estimated by the refinement" if options.estimate_rig else "given (fixed in the refinement)"
    out["diagnostics"] = {
        "raw_orthogonality": diag.get("raw_orthogonality"),
        "loop_rot_rms_deg": float(np.sqrt(np.mean(rot_deg**2))),
        "loop_trans_rms_mm": float(np.sqrt(np.mean(trans_mm**2))),
        "n_poses": len(arrays.indices),
        "pairs": options.pairs,
        "rig": rig,
        **({"refinement": refinement["summary"]} if refinement else {}),
    }
    if doc.get("reference"):
        out["diagnostics"]["error_vs_reference"] = _reference_errors(doc["reference"], {x_key: X, y_key: Y})
    out["diagnostics"] = {k: v for k, v in out["diagnostics"].items() if v is not None}
    out["provenance"] = provenance
    return out


def _reference_errors(reference: dict, solved: dict[str, np.ndarray]) -> dict:
    """Rotation and translation error of each solved transform against a given reference."""
    out: dict = {"source": reference.get("source", "reference of the pose set")}
    for key, T in solved.items():
        if key in reference:
            R = pose_from_dict(reference[key], f"reference.{key}")
            out[key] = {
                "rot_deg": float(np.rad2deg(rotation_distance(T[:3, :3], R[:3, :3]))),
                "trans_mm": float(1e3 * np.linalg.norm(T[:3, 3] - R[:3, 3])),
                "z_mm": float(1e3 * (T[2, 3] - R[2, 3])),
            }
    return out


_OBSERVABILITY_KEYS = (
    "singular_values",
    "condition_number",
    "rank",
    "degenerate_directions",
    "axis_spread_deg",
    "common_axis_in_base",
    "flange_z",
    "height_change_rms_mm",
    "unobservable_direction",
)


def _observability(diag: dict, dof: int) -> dict:
    obs = {"dof": int(dof), "robot": "4-DOF (all rotations about one vertical axis)" if dof == 4 else "6-DOF"}
    obs.update({k: diag[k] for k in _OBSERVABILITY_KEYS if k in diag})
    return obs


def _uncertainty(cfg: Configuration, refinement: dict | None, vc: dict | None) -> dict:
    x_key, y_key = UNKNOWNS[cfg]
    unc: dict = {}
    if refinement is not None:
        unc["method"] = refinement["summary"]["method"]
        unc["transforms"] = refinement["sigmas"]
    else:
        unc["method"] = "none: the linear solvers give no covariance; use --refine"
    if refinement is not None and refinement.get("noise"):
        unc["noise"] = refinement["noise"]
    if vc is not None and vc.get("applied"):
        unc["unobservable"] = [
            f"{x_key} height along base z: not seen by the motion; fixed by {vc.get('source')} "
            f"with 1-sigma {1e3 * (vc.get('sigma_m') or 0.0):.3g} mm"
        ]
    return unc


def _refine_pose_pairs(arrays: PoseArrays, result, options: SolveOptions, constraint) -> dict:
    """Robot-world refinement with robot priors (docs/solvers.md#pose-pairs-only)."""
    from handeye_cli.core.solve.refine import refine

    cam_covariances = arrays.cov_cam_T_target
    cam_deg, cam_mm, estimated = options.cam_sigma_deg, options.cam_sigma_mm, False
    if cam_deg is None or cam_mm is None:
        # no stated camera accuracy: take it from the linear solution's loop scatter, less the robot's share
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
        loss=options.loss,
        cam_covariances=cam_covariances,
        estimate_noise=options.estimate_noise,
    )
    if r.noise is not None:
        robot_deg = float(np.degrees(r.noise.sigmas["robot_rad"]))
        robot_mm = float(1e3 * r.noise.sigmas["robot_m"])
        if "cam_rad" in r.noise.sigmas:
            cam_deg = float(np.degrees(r.noise.sigmas["cam_rad"]))
            cam_mm = float(1e3 * r.noise.sigmas["cam_m"])
    else:
        robot_deg, robot_mm = options.robot_sigma_deg, options.robot_sigma_mm
    x_key, y_key = UNKNOWNS[arrays.configuration]
    sig = _transform_sigmas(x_key, y_key, r)
    corrections = [
        {
            "index": i,
            "rot_deg": [float(v) for v in np.rad2deg(c[:3])],
            "trans_mm": [float(v) for v in 1e3 * c[3:]],
        }
        for i, c in zip(arrays.indices, r.robot_corrections, strict=True)
    ]
    info = {
        "method": "robot-world refinement of the pose pairs with robot priors (docs/solvers.md#pose-pairs-only)",
        "cam_sigma_deg": float(cam_deg),
        "cam_sigma_mm": float(cam_mm),
        "cam_sigma_estimated": estimated or r.noise is not None,
        "cam_covariances": "per pose, from the pose set"
        if cam_covariances is not None
        else "per-axis sigmas",
        "robot_sigma_deg": robot_deg,
        "robot_sigma_mm": robot_mm,
        "loss": options.loss,
        **{k: v for k, v in r.diagnostics.items() if isinstance(v, (int, float, str, bool))},
    }
    return {
        "sigmas": sig,
        "robot_corrections": corrections,
        "summary": info,
        "X": r.X,
        "Y": r.Y,
        "noise": noise_report(r.noise, options),
    }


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


def has_corners(doc: dict) -> bool:
    """Corners, board points and intrinsics: what the reprojection refinement needs."""
    return bool(
        doc.get("object_points_m")
        and doc.get("cameras")
        and all("corners_px" in f["observations"][0] for f in doc["frames"])
    )


def _refine_corners(
    doc: dict, source: str, arrays: PoseArrays, result, options: SolveOptions, constraint
) -> dict:
    """Reprojection refinement of every camera's corners with robot corrections (section 9)."""
    from handeye_cli.convert import camera_from_dict
    from handeye_cli.core.solve.bundle import bundle_adjust

    cams = doc["cameras"]
    index = {c["camera_id"]: k for k, c in enumerate(cams)}
    cameras = [camera_from_dict(c) for c in cams]
    cam0_T_cams = [np.eye(4)] + [
        pose_from_dict(c["cam0_T_cam"], f"{source}: cameras[{k}].cam0_T_cam") if "cam0_T_cam" in c else None
        for k, c in enumerate(cams[1:], start=1)
    ]
    if any(T is None for T in cam0_T_cams) and not options.estimate_rig:
        missing = [c["camera_id"] for c, T in zip(cams, cam0_T_cams, strict=True) if T is None]
        raise InputError(f"{source}: cameras {', '.join(missing)} have no cam0_T_cam; pass --estimate-rig")
    observations = []
    frames = [f for f in doc["frames"] if f["index"] in set(arrays.indices)]
    for f in frames:
        row: list = [None] * len(cams)
        for o in f["observations"]:
            if "corners_px" in o:
                row[index[o["camera_id"]]] = {
                    "corners_px": np.asarray(o["corners_px"], dtype=float),
                    "point_ids": np.asarray(o["point_ids"], dtype=int),
                }
        observations.append(row)
    r = bundle_adjust(
        arrays.base_T_flange,
        observations,
        cameras,
        np.asarray(doc["object_points_m"], dtype=float),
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
        loss=options.loss,
        estimate_noise=options.estimate_noise,
    )
    x_key, y_key = UNKNOWNS[arrays.configuration]
    corrections = [
        {
            "index": i,
            "rot_deg": [float(v) for v in r.robot_correction_deg[k]],
            "trans_mm": [float(v) for v in r.robot_correction_mm[k]],
            "rot_sigma_deg": [float(v) for v in r.robot_correction_sigma_deg[k]],
            "trans_sigma_mm": [float(v) for v in r.robot_correction_sigma_mm[k]],
            "reproj_rms_px": float(r.reproj_rms_px_per_frame[k]),
        }
        for k, i in enumerate(arrays.indices)
    ]
    info = {
        "method": "reprojection refinement of every camera's corners with robot priors (docs/solvers.md#corner-bundle)",
        "corner_sigma_px": float(r.corner_sigma_px),
        "corner_sigma_estimated": bool(r.corner_sigma_estimated),
        "robot_sigma_deg": float(r.robot_sigma_deg),
        "robot_sigma_mm": float(r.robot_sigma_mm),
        "loss": options.loss,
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


def _rig_cameras(cameras: list[dict], cam0_T_cams, estimated: bool) -> list[dict]:
    """The cameras with the rig's cam0_T_camK as refined, when it was estimated (docs/frames.md#rigs)."""
    cams = [dict(c) for c in cameras]
    if estimated:
        for cam, T in zip(cams[1:], cam0_T_cams[1:], strict=True):
            cam["cam0_T_cam"] = pose_to_dict(T)
    return cams


CONVENTION_FIXES = {
    "length_units": "--length-unit mm",
    "robot_inverted": "--robot-poses flange_T_base",
    "camera_inverted": "--camera-poses-are target_T_cam",
    "both_inverted": "--robot-poses flange_T_base --camera-poses-are target_T_cam",
    "robot_or_camera_inverted": "--robot-poses flange_T_base or --camera-poses-are target_T_cam",
}


def check_conventions(doc: dict, source: str, dof: int | None = None) -> None:
    """`filter`'s convention diagnosis, for a pose set that has not been through it (a pose-pair table).

    Raises
    ------
    InputError
        When another reading of the poses (inverted, mm for m) fits clearly better: the
        mistake, the option that fixes it, and ``--no-convention-check``.
    """
    from handeye_cli.core.filter import diagnose_conventions

    arrays = pose_arrays(doc, source)
    if len(arrays.indices) < 3:
        return  # too few for the diagnosis; the solver says what is missing
    dof = dof if dof is not None else doc.get("dof")
    diag = diagnose_conventions(arrays.base_T_flange, arrays.cam_T_target, arrays.configuration, dof=dof)
    if diag.ok:
        return
    fixes = [CONVENTION_FIXES[m] for m in diag.mistakes if m in CONVENTION_FIXES]
    hint = f"; pass {' and '.join(fixes)}" if fixes and "--" not in diag.verdict else ""
    raise InputError(f"{source}: {diag.verdict}{hint} (or --no-convention-check to solve as given)")


MAX_DISTANCE_M = 20.0


def check_distances(calib: dict, source: str, max_distance_m: float | None = MAX_DISTANCE_M) -> None:
    """Refuse a calibration whose camera or board lies beyond any real set-up (units or conventions).

    Raises
    ------
    InputError
        Naming the input, the transform, its distance and ``--max-distance-m``.
    """
    if not max_distance_m:
        return
    for key in UNKNOWNS[Configuration(calib["configuration"])]:
        distance = float(np.linalg.norm(calib[key]["translation_m"]))
        if distance > max_distance_m:
            raise InputError(
                f"{source}: the solution puts {key} {distance:.1f} m away, beyond --max-distance-m "
                f"{max_distance_m:g}: the poses' length units or conventions look wrong (give "
                "--max-distance-m to accept it)"
            )
