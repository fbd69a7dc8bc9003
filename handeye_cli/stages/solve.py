"""`handeye solve`: pose set in, calibration document out (no files touched here)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.convert import UNKNOWNS, pose_with_matrix
from handeye_cli.core.se3 import rotation_distance, rotvec_from_matrix
from handeye_cli.core.solve import VerticalConstraint, loop_residuals, solve
from handeye_cli.errors import HandeyeError, InputError
from handeye_cli.model import Configuration, pose_from_dict, pose_to_dict, schema_id

#: Constraint keys of the pose set (pose-pairs.md) and the CLI options that override them.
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


@dataclass(frozen=True, kw_only=True, eq=False)
class PoseArrays:
    """The reference camera's view of a pose set, as arrays."""

    configuration: Configuration
    indices: list[int]  # frame indices of the pose set
    base_T_flange: np.ndarray  # (N, 4, 4) reported flange in base, m
    cam_T_target: np.ndarray  # (N, 4, 4) board in cam0, m


def pose_arrays(doc: dict, source: str) -> PoseArrays:
    """Robot poses and cam0 board poses of every frame that cam0 observed."""
    P, C, idx = [], [], []
    for f in doc["frames"]:
        obs = [o for o in f["observations"] if o["camera_id"] == "cam0"]
        if not obs:
            continue
        where = f"{source}: frames[{f['index']}]"
        P.append(pose_from_dict(f["base_T_flange"], f"{where}.base_T_flange"))
        C.append(pose_from_dict(obs[0]["cam_T_target"], f"{where}.cam_T_target"))
        idx.append(int(f["index"]))
    if not P:
        raise InputError(f"{source}: no frame has an observation by cam0, the reference camera")
    return PoseArrays(
        configuration=Configuration(doc["configuration"]),
        indices=idx,
        base_T_flange=np.stack(P),
        cam_T_target=np.stack(C),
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
    if vc is not None:
        unc["unobservable"] = [
            f"{x_key} height along base z: not seen by the motion; fixed by {vc.get('source')} "
            f"with 1-sigma {1e3 * (vc.get('sigma_m') or 0.0):.3g} mm"
        ]
    return unc


def _refine_pose_pairs(arrays: PoseArrays, result, options: SolveOptions, constraint) -> dict:
    """Robot-world refinement with robot priors (handeye-math.md section 9, pose pairs only)."""
    from handeye_cli.core.solve.refine import refine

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
    )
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
    summary = {
        "method": "robot-world refinement of the pose pairs with robot priors (handeye-math.md section 9)",
        "cam_sigma_deg": float(cam_deg),
        "cam_sigma_mm": float(cam_mm),
        "cam_sigma_estimated": estimated,
        "robot_sigma_deg": options.robot_sigma_deg,
        "robot_sigma_mm": options.robot_sigma_mm,
        "loss": options.loss,
        **{k: v for k, v in r.diagnostics.items() if isinstance(v, (int, float, str, bool))},
    }
    return {"sigmas": sig, "robot_corrections": corrections, "summary": summary, "X": r.X, "Y": r.Y}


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
    summary = {
        "method": "reprojection refinement of every camera's corners with robot priors (handeye-math.md section 9)",
        "corner_sigma_px": float(r.corner_sigma_px),
        "corner_sigma_estimated": bool(r.corner_sigma_estimated),
        "robot_sigma_deg": options.robot_sigma_deg,
        "robot_sigma_mm": options.robot_sigma_mm,
        "loss": options.loss,
        "iterations": int(r.n_iterations),
        "cost_before": float(r.cost_before),
        "cost_after": float(r.cost_after),
        "cameras": len(cams),
        **{k: v for k, v in r.diagnostics.items() if isinstance(v, (int, float, str, bool))},
    }
    if r.systematic is not None and options.systematic != "none":
        names = r.systematic.model.parameter_names
        summary["systematic"] = {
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
        "summary": summary,
        "X": r.X,
        "Y": r.Y,
        "reproj_rms_px": float(r.reproj_rms_px),
        "cam0_T_cams": r.cam0_T_cams,
    }


def _rig_cameras(cameras: list[dict], cam0_T_cams, estimated: bool) -> list[dict]:
    """The cameras with the rig's cam0_T_camK as refined, when it was estimated (recordings.md)."""
    cams = [dict(c) for c in cameras]
    if estimated:
        for cam, T in zip(cams[1:], cam0_T_cams[1:], strict=True):
            cam["cam0_T_cam"] = pose_to_dict(T)
    return cams


def ros_static_transform(calibration: dict, parent_frame: str, child_frame: str) -> str:
    """A ROS 2 launch file publishing the camera transform with tf2's static_transform_publisher."""
    cfg = Configuration(calibration["configuration"])
    x_key = UNKNOWNS[cfg][0]
    pose = pose_to_dict(pose_from_dict(calibration[x_key], x_key))
    (x, y, z), (qx, qy, qz, qw) = pose["translation_m"], pose["quat_xyzw"]
    args = [
        "--x", repr(x), "--y", repr(y), "--z", repr(z),
        "--qx", repr(qx), "--qy", repr(qy), "--qz", repr(qz), "--qw", repr(qw),
        "--frame-id", parent_frame, "--child-frame-id", child_frame,
    ]  # fmt: skip
    quoted = ", ".join(f'"{a}"' for a in args)
    return (
        f'"""Static transform {parent_frame} -> {child_frame} ({x_key}) from handeye.\n\n'
        f"Same as: ros2 run tf2_ros static_transform_publisher {' '.join(args)}\n"
        '"""\n\n'
        "from launch import LaunchDescription\n"
        "from launch_ros.actions import Node\n\n\n"
        "def generate_launch_description():\n"
        "    return LaunchDescription(\n"
        "        [\n"
        "            Node(\n"
        '                package="tf2_ros",\n'
        '                executable="static_transform_publisher",\n'
        f'                name="handeye_{x_key.lower()}",\n'
        f"                arguments=[{quoted}],\n"
        "            )\n"
        "        ]\n"
        "    )\n"
    )


def summary(calibration: dict) -> str:
    """A few lines for stderr: the result, what was assumed, how well it fits."""
    cfg = Configuration(calibration["configuration"])
    obs = calibration["observability"]
    lines = [f"{cfg.value}, {obs['robot']}, solver {calibration['solver']}"]
    if "axis_spread_deg" in obs and obs["dof"] == 4:
        lines[0] += f" (rotation axis spread {obs['axis_spread_deg']:.2f} deg)"
    for key in UNKNOWNS[cfg]:
        T = pose_from_dict(calibration[key], key)
        t_mm = ", ".join(f"{v:.2f}" for v in 1e3 * T[:3, 3])
        rv = ", ".join(f"{v:.3f}" for v in np.rad2deg(rotvec_from_matrix(T[:3, :3])))
        lines.append(f"{key}: t = [{t_mm}] mm, rotvec = [{rv}] deg")
    vc = calibration.get("vertical_correction")
    if vc and vc.get("applied"):
        given = vc.get("given_by", vc.get("source"))
        lines.append(
            f"  unobservable height fixed by {given} = {1e3 * vc['value_m']:.2f} mm "
            f"(1-sigma {1e3 * (vc.get('sigma_m') or 0.0):.2f} mm)"
        )
    for t in calibration["uncertainty"].get("transforms", []):
        r = ", ".join(f"{v:.3f}" for v in t["rot_sigma_deg"])
        s = ", ".join(f"{v:.2f}" for v in t["trans_sigma_mm"])
        lines.append(f"  1-sigma {t['name']}: rot [{r}] deg, trans [{s}] mm")
    d = calibration["diagnostics"]
    rms = f"{d['loop_rot_rms_deg']:.3f} deg, {d['loop_trans_rms_mm']:.2f} mm"
    lines.append(f"loop residual RMS: {rms} over {d['n_poses']} poses")
    if "reproj_rms_px" in calibration:
        n_cams = d.get("refinement", {}).get("cameras", 1)
        lines.append(f"reprojection RMS: {calibration['reproj_rms_px']:.3f} px ({n_cams} camera(s), refined)")
    ref = d.get("error_vs_reference")
    for key in UNKNOWNS[cfg] if ref else ():
        if key in ref:
            e = ref[key]
            lines.append(
                f"error vs {ref['source']}: {key} {e['rot_deg']:.3f} deg, {e['trans_mm']:.2f} mm (z {e['z_mm']:+.2f} mm)"
            )
    return "\n".join(lines)
