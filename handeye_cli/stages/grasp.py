"""`handeye grasp`: calibration and object observations in, grasp targets out (no files touched here).

Each object seen by a camera becomes a grasp pose in the base frame through the
calibration's camera pose (``handeye_cli.core.grasp``): x, y, z and yaw on a
4-DOF robot, a full pose on a 6-DOF arm, with an approach pose, the move from
the current flange pose, a first-order 1-sigma, and a flag with its reason for
every target the robot cannot reach (never clipped).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from handeye_cli.core import grasp as core
from handeye_cli.core import se3
from handeye_cli.errors import InputError
from handeye_cli.io.views import Calibration, camera_from_dict
from handeye_cli.model import Configuration, pose_from_dict, pose_to_dict, schema_id
from handeye_cli.stages.grasp_workspace import (  # noqa: F401 (WORKSPACE_KEYS re-exported)
    WORKSPACE_KEYS,
    Workspace,
    violations,
    workspace_dict,
    workspace_from_doc,
    workspace_from_options,
)

#: Straight down in the base frame: the approach of a 4-DOF robot and of a top grasp.
DOWN = np.array([0.0, 0.0, -1.0])


#: No robot reaches a target farther than this from its base origin, m (the largest industrial arms
#: reach about 4 m): beyond it the calibration or the objects are wrong (units, a swapped pose).
MAX_DISTANCE_M = 20.0


@dataclass(frozen=True, kw_only=True, eq=False)
class GraspOptions:
    """What the user asked for, in SI units (the CLI converts mm once)."""

    approach_m: float = 0.05  # approach pose distance from the grasp, m
    dof: int | None = None  # 4 or 6; the calibration's by default
    flange_z: str | None = None  # 4-DOF: "up" | "down"; from the calibration or current pose by default
    workspace: Workspace = field(default_factory=Workspace)
    base_T_current: np.ndarray | None = None  # (4, 4) current flange pose in base, m
    object_sigma_m: float = 0.0  # 1-sigma of observed positions per camera axis, m
    max_distance_m: float | None = MAX_DISTANCE_M  # sanity limit from the base origin; None: none


def current_pose_from_doc(doc: dict, source: str) -> np.ndarray:
    """The current flange pose of a pose YAML: ``{translation_m, quat_xyzw}`` or ``base_T_flange: ...``.

    Raises
    ------
    InputError
        If the document holds neither form, or not a rigid transform.
    """
    if "base_T_flange" in doc:
        return pose_from_dict(doc["base_T_flange"], f"{source}: base_T_flange")
    return pose_from_dict(doc, f"{source} (expected base_T_flange or translation_m + quat_xyzw)")


@dataclass(frozen=True, kw_only=True, eq=False)
class _Seen:
    """One object observation, moved into the reference camera cam0."""

    object_id: str
    camera_id: str
    stamp_ns: int | None
    point_in_cam0: np.ndarray  # (3,) m
    axis_in_cam0: np.ndarray | None  # (3,) unit principal axis
    approach_in_cam0: np.ndarray | None  # (3,) unit, -z of cam_T_object (6-DOF approach)
    orientation_from: str | None  # "principal_axis" | "object_orientation" | None
    base_T_flange: np.ndarray | None  # (4, 4) robot pose at the observation, m


def _seen(o: dict, where: str, objects_doc: dict, cal: Calibration) -> _Seen:
    cid = o["camera_id"]
    cam0_T_cam = cal.rig.pose(cid)
    if cam0_T_cam is None:
        known = ", ".join(sorted(cal.rig.cam0_T_cam))
        raise InputError(
            f"{where}: camera {cid} is not among {cal.source}'s cameras with a cam0_T_cam ({known}); "
            "add it to the calibration or observe with one of those"
        )
    has = {k: k in o for k in ("position_in_cam_m", "cam_T_object", "pixel", "depth_m", "axis_in_cam")}
    if has["pixel"] != has["depth_m"]:
        raise InputError(
            f"{where}: pixel and depth_m go together; got only {'pixel' if has['pixel'] else 'depth_m'}"
        )
    given = [k for k in ("position_in_cam_m", "cam_T_object", "pixel") if has[k]]
    if len(given) != 1:
        raise InputError(
            f"{where}: give exactly one of position_in_cam_m, cam_T_object or pixel + depth_m; got "
            + (", ".join(given) if given else "none")
        )
    if has["cam_T_object"] and has["axis_in_cam"]:
        raise InputError(
            f"{where}: give the principal axis as axis_in_cam or as cam_T_object's x axis, not both"
        )
    axis = approach = None
    orientation_from = None
    if has["cam_T_object"]:
        cam_T_object = pose_from_dict(o["cam_T_object"], f"{where}.cam_T_object")
        point = cam_T_object[:3, 3]
        axis, approach = cam_T_object[:3, 0], -cam_T_object[:3, 2]
        orientation_from = "object_orientation"
    elif has["pixel"]:
        point = _pixel_point(o, where, objects_doc, cal)
    else:
        point = np.asarray(o["position_in_cam_m"], dtype=float)
    if has["axis_in_cam"]:
        axis = np.asarray(o["axis_in_cam"], dtype=float)
        n = float(np.linalg.norm(axis))
        if not n > 1e-9:
            raise InputError(f"{where}: axis_in_cam has zero length; omit it for an object without an axis")
        axis, orientation_from = axis / n, "principal_axis"
    base_T_flange = (
        pose_from_dict(o["base_T_flange"], f"{where}.base_T_flange") if "base_T_flange" in o else None
    )
    if cal.configuration is Configuration.eye_in_hand and base_T_flange is None:
        raise InputError(f"{where}: eye-in-hand needs base_T_flange, the robot pose when the object was seen")
    R = cam0_T_cam[:3, :3]
    return _Seen(
        object_id=o["object_id"],
        camera_id=cid,
        stamp_ns=o.get("stamp_ns"),
        point_in_cam0=se3.apply_T(cam0_T_cam, point[None])[0],
        axis_in_cam0=None if axis is None else R @ axis,
        approach_in_cam0=None if approach is None else R @ approach,
        orientation_from=orientation_from,
        base_T_flange=base_T_flange,
    )


def _pixel_point(o: dict, where: str, objects_doc: dict, cal: Calibration) -> np.ndarray:
    """Back-project pixel + depth (``depth_m`` along the optical axis, as a depth image holds it)."""
    cid = o["camera_id"]
    entry = {c["camera_id"]: c for c in objects_doc.get("cameras") or []}.get(cid)
    if entry is not None:  # the objects file's own intrinsics win
        camera = camera_from_dict(entry)
    elif cid in cal.rig.models:  # decoded with the calibration
        camera = cal.rig.models[cid]
    else:
        raise InputError(
            f"{where}: pixel + depth_m needs the intrinsics of {cid}, in the objects file's or {cal.source}'s cameras"
        )
    ray = camera.pixel_rays(np.array([o["pixel"][0]]), np.array([o["pixel"][1]]))[0]
    if not np.all(np.isfinite(ray)):
        raise InputError(f"{where}: pixel {o['pixel']} lies beyond the lens's valid field of {cid}")
    return ray * float(o["depth_m"])


def _flange_z(options: GraspOptions, cal: Calibration) -> str:
    if options.flange_z is not None:
        return options.flange_z
    if cal.flange_z is not None:
        return cal.flange_z
    if options.base_T_current is not None and abs(options.base_T_current[2, 2]) > 0.5:
        return "up" if options.base_T_current[2, 2] > 0 else "down"
    return "down"  # what most SCARA and Delta controllers report (docs/four-dof.md#one-vertical-axis)


def run(
    calibration: Calibration,
    objects: dict,
    *,
    objects_source: str,
    options: GraspOptions,
    provenance: dict,
) -> dict:
    """Grasp targets of validated object observations through a calibration.

    Parameters
    ----------
    calibration : Calibration
        The calibration's view: its camera pose X, rig (``cam0_T_cam``,
        intrinsics), ``flange_z`` and X's covariance (6x6 of its left perturbation
        ``[dr (rad), dt (m)]``: given, or diagonal from per-axis 1-sigma); its
        source names it in the messages.
    objects : dict
        ``objects`` artefact: per object a camera id, a position (or
        ``cam_T_object``, or pixel + depth) and, eye-in-hand, ``base_T_flange``.
    objects_source : str
        The objects file's name for the messages.
    options : GraspOptions
        Approach distance, DOF, flange direction, workspace, current pose, sigma.
    provenance : dict
        The artefact's provenance.

    Returns
    -------
    dict
        The ``grasp_targets`` artefact.

    Raises
    ------
    InputError
        When the inputs disagree (configuration, a camera the calibration
        lacks, a missing robot pose or intrinsics) or an observation is malformed.
    """
    if options.dof not in (None, 4, 6):
        raise InputError(f"--dof: expected 4 or 6, got {options.dof}")
    if not (options.approach_m >= 0 and options.object_sigma_m >= 0):
        raise InputError(
            f"--approach-mm and --object-sigma-mm must not be negative, got {1e3 * options.approach_m:g} "
            f"and {1e3 * options.object_sigma_m:g}"
        )
    cal = calibration
    calib_source = cal.source
    if cal.X is None:
        raise InputError(
            f"{calib_source}: no {cal.x_key}, the camera pose of an {cal.configuration.value} calibration"
        )
    dof = int(options.dof if options.dof is not None else cal.dof)
    cfg_objects = objects.get("configuration")
    if cfg_objects is not None and cfg_objects != cal.configuration.value:
        raise InputError(
            f"{objects_source}: configuration {cfg_objects} does not match {calib_source} ({cal.configuration.value})"
        )
    ws = options.workspace
    if dof == 6 and ws.yaw_range_deg is not None and ws.given_by.get("yaw_range_deg") == "--yaw-range-deg":
        raise InputError("--yaw-range-deg: a yaw range is for 4-DOF robots; this calibration is 6-DOF")
    flange_z = _flange_z(options, cal) if dof == 4 else None
    seen = [
        _seen(o, f"{objects_source}: objects[{i}] ({o['object_id']})", objects, cal)
        for i, o in enumerate(objects["objects"])
    ]
    has_sigma = cal.covariance_X is not None or options.object_sigma_m > 0
    targets = [_target(s, cal, dof, options, flange_z, has_sigma) for s in seen]
    out: dict = {
        "schema": schema_id("grasp_targets"),
        "configuration": cal.configuration.value,
        "dof": dof,
    }
    if flange_z is not None:
        out["flange_z"] = flange_z
    out["approach_mm"] = 1e3 * options.approach_m
    workspace = workspace_dict(ws, dof)
    if workspace:
        out["workspace"] = workspace
    out["uncertainty"] = _uncertainty_dict(cal, options)
    out["targets"] = targets
    out["provenance"] = provenance
    return out


def _target(
    s: _Seen, cal: Calibration, dof: int, options: GraspOptions, flange_z: str | None, has_sigma: bool
) -> dict:
    """One grasp target (the maths is in ``handeye_cli.core.grasp``)."""
    eye_in_hand = cal.configuration is Configuration.eye_in_hand
    base_T_left = s.base_T_flange if eye_in_hand else np.eye(4)
    X = cal.X
    assert X is not None and base_T_left is not None  # refused in run() and _seen() before any target
    base_T_cam0 = base_T_left @ X
    p = se3.apply_T(base_T_cam0, s.point_in_cam0[None])[0]
    R = base_T_cam0[:3, :3]
    axis = None if s.axis_in_cam0 is None else R @ s.axis_in_cam0
    current = options.base_T_current if options.base_T_current is not None else s.base_T_flange
    reasons: list[str] = []
    orientation_from = s.orientation_from
    ws = options.workspace
    yaw_deg = None
    if dof == 4:
        assert flange_z is not None  # run() chooses it for 4-DOF robots
        yaw, orientation_from = _yaw(axis, ws, current, orientation_from, reasons)
        yaw_deg = float(np.rad2deg(yaw))  # as chosen: a multi-turn range keeps its turn
        base_T_grasp = core.grasp_pose_4dof(p, yaw, flange_z)
        approach = DOWN
    else:
        approach = DOWN if s.approach_in_cam0 is None else R @ s.approach_in_cam0
        reference = None if current is None else current[:3, 0]
        base_T_grasp, axis_used = core.grasp_pose_6dof(p, approach, axis, reference)
        if not axis_used:
            orientation_from = "current_pose" if current is not None else "default"
    base_T_approach = core.approach_pose(base_T_grasp, options.approach_m, approach)
    reasons += violations(ws, base_T_grasp, base_T_approach)
    distance_m = float(np.linalg.norm(p))
    if options.max_distance_m is not None and distance_m > options.max_distance_m:
        reasons.append(
            f"{distance_m:.1f} m from the base origin, beyond --max-distance-m {options.max_distance_m:g} "
            "(check the calibration's and the objects' units)"
        )
    t: dict = {"object_id": s.object_id, "camera_id": s.camera_id}
    if s.stamp_ns is not None:
        t["stamp_ns"] = s.stamp_ns
    t["status"] = "flagged" if reasons else "ok"
    if reasons:
        t["reason"] = "; ".join(reasons)
    t.update({"x_m": float(p[0]), "y_m": float(p[1]), "z_m": float(p[2])})
    if yaw_deg is not None:
        t["yaw_deg"] = yaw_deg
    if has_sigma:
        J = core.position_jacobian(base_T_left, X, s.point_in_cam0)
        cov = cal.covariance_X if cal.covariance_X is not None else np.zeros((6, 6))
        t["sigma_mm"] = [float(v) for v in 1e3 * core.position_sigma(J, cov, options.object_sigma_m)]
    t["orientation_from"] = orientation_from or ("current_pose" if current is not None else "default")
    t["base_T_grasp"] = pose_to_dict(base_T_grasp)
    t["base_T_approach"] = pose_to_dict(base_T_approach)
    if current is not None:
        t["base_T_flange"] = pose_to_dict(current)
        t["flange_T_grasp"] = pose_to_dict(se3.invert_T(current) @ base_T_grasp)
    return t


def _yaw(
    axis_in_base: np.ndarray | None,
    ws: Workspace,
    current: np.ndarray | None,
    orientation_from: str | None,
    reasons: list[str],
) -> tuple[float, str | None]:
    """4-DOF yaw from the principal axis inside the yaw range; a reason is added when none fits."""
    rng = None if ws.yaw_range_deg is None else tuple(np.deg2rad(ws.yaw_range_deg))
    prefer = None if current is None else core.yaw_of_pose(current)
    axis_yaw = None if axis_in_base is None else core.yaw_of_axis(axis_in_base)
    if axis_yaw is not None:
        yaw, inside = core.select_yaw(axis_yaw, rng, prefer)
        if not inside and ws.yaw_range_deg is not None:  # without a range every yaw is inside
            other = core.wrap_angle(yaw + np.pi)
            lo, hi = ws.yaw_range_deg
            reasons.append(
                f"yaw {np.rad2deg(core.wrap_angle(yaw)):.1f} deg (or {np.rad2deg(other):.1f} deg) "
                f"outside the yaw range [{lo:g}, {hi:g}] deg"
            )
        return yaw, orientation_from
    if axis_in_base is not None:
        reasons.append("principal axis within 5 deg of vertical: it gives no yaw")
    # no usable axis: any yaw grasps it, so keep the current one (least motion) where the range allows
    lo, hi = rng if rng is not None else (-np.pi, np.pi)
    if prefer is not None:
        return float(np.clip(prefer, lo, hi)), "current_pose"
    return 0.5 * (lo + hi), "default"


def _uncertainty_dict(cal: Calibration, options: GraspOptions) -> dict:
    source = f"the calibration's uncertainty.transforms entry for {cal.x_key}"
    if cal.sigma_from == "covariance":
        method = f"first order from the 6x6 covariance in {source}"
    elif cal.sigma_from == "sigmas":
        method = (
            f"first order from the per-axis 1-sigma in {source}, taken as independent "
            "(conservative: a covariance there would be tighter)"
        )
    else:
        method = f"none from the calibration: no {source} (solve --refine gives one)"
    return {"method": method, "object_sigma_mm": 1e3 * options.object_sigma_m}


def summary(doc: dict) -> str:
    """A table of the targets for stderr: position (mm), yaw (deg), 1-sigma (mm), status and reason."""
    four = doc["dof"] == 4
    head = f"{'object':<10} {'x mm':>9} {'y mm':>9} {'z mm':>9} {'yaw deg' if four else '':>8} {'sigma mm':>9}  status"
    lines = [head]
    for t in doc["targets"]:
        yaw = f"{t['yaw_deg']:8.1f}" if four else " " * 8
        sigma = f"{np.linalg.norm(t['sigma_mm']):9.2f}" if "sigma_mm" in t else f"{'-':>9}"
        status = t["status"] + (f": {t['reason']}" if "reason" in t else "")
        lines.append(
            f"{t['object_id']:<10} {1e3 * t['x_m']:9.1f} {1e3 * t['y_m']:9.1f} {1e3 * t['z_m']:9.1f} "
            f"{yaw} {sigma}  {status}"
        )
    n_flagged = sum(t["status"] == "flagged" for t in doc["targets"])
    lines.append(f"{len(doc['targets'])} targets, {n_flagged} flagged")
    return "\n".join(lines)
