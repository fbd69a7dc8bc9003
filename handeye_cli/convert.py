"""Between artefact dicts and the core's numpy objects (cameras, boards, scenarios).

With :mod:`handeye_cli.io.views` (the artefacts read, decoded once: rig, corners,
pose set, calibration), the place where on-disk names and units (``_mm``,
``_deg``) meet the core's SI values, so the conversion is done once, at the edge.
"""

from __future__ import annotations

import numpy as np

from handeye_cli.core.board import BoardSpec
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.simulate import ErrorSpec, RobotSpec, Scenario
from handeye_cli.errors import InputError
from handeye_cli.io.views import UNKNOWNS, Rig, camera_from_dict  # noqa: F401 (re-exported for the stages)
from handeye_cli.model import Configuration, pose_from_dict, pose_to_dict


def camera_to_dict(cam: CameraModel, *, cam0_T_cam: np.ndarray | None = None, **extra: object) -> dict:
    """Artefact camera entry; ``extra`` adds optional keys such as ``role`` and ``bit_depth``."""
    d: dict = {
        "camera_id": cam.camera_id,
        "width_px": int(cam.width_px),
        "height_px": int(cam.height_px),
        "K": np.asarray(cam.K, dtype=float).tolist(),
        "distortion_model": cam.distortion_model,
        "dist": [float(v) for v in cam.dist],
    }
    d.update({k: v for k, v in extra.items() if v is not None})
    if cam0_T_cam is not None:
        d["cam0_T_cam"] = pose_to_dict(cam0_T_cam)
    return d


def board_from_dict(d: dict) -> BoardSpec:
    """Board spec from an artefact's ``board`` entry."""
    return BoardSpec.from_dict(d)


def _deg_pair(value: list | None, default: tuple[float, float]) -> tuple[float, float]:
    if value is None:
        return default
    lo, hi = (float(np.deg2rad(v)) for v in value)
    return (lo, hi)


def scenario_from_dict(d: dict, source: str) -> Scenario:
    """Decode a validated scenario document (``schemas/scenario.v1.json``).

    Raises
    ------
    InputError
        When the truth transforms do not match the configuration, or the
        cameras are not ``cam0 ... camK`` in order with a ``cam0_T_cam`` each.
    """
    cfg = Configuration(d["configuration"])
    x_key, y_key = UNKNOWNS[cfg]
    truth = d["truth"]
    missing = [k for k in (x_key, y_key) if k not in truth]
    if missing:
        raise InputError(
            f"{source}: truth: {cfg.value} needs {x_key} and {y_key}; missing {', '.join(missing)}"
        )
    r = d["robot"]
    dof_default = 15
    poses = None
    if "poses" in r:
        if r["type"] != "arm6":
            raise InputError(f"{source}: robot.poses: an explicit pose list is for robot type arm6")
        poses = np.stack([pose_from_dict(p, f"{source}: robot.poses[{i}]") for i, p in enumerate(r["poses"])])
    cyl = r.get("cylinder", {})
    robot = RobotSpec(
        kind=r["type"],
        n_poses=int(r.get("n_poses", dof_default)) if poses is None else len(poses),
        flange_z=r.get("flange_z", "down"),
        cylinder_center_m=np.asarray(cyl.get("center_m", [0.0, 0.0, 0.0]), dtype=float),
        cylinder_radius_m=float(cyl.get("radius_m", 0.2)),
        cylinder_height_m=float(cyl.get("height_m", 0.1)),
        yaw_range_rad=_deg_pair(r.get("yaw_range_deg"), (-np.pi / 3, np.pi / 3)),
        distance_range_m=tuple(r.get("distance_range_m", (0.35, 0.6))),
        tilt_max_rad=float(np.deg2rad(r.get("tilt_max_deg", 35.0))),
        poses=poses,
        dwell_s=float(r.get("dwell_s", 0.6)),
        move_s=float(r.get("move_s", 1.0)),
        pose_rate_hz=float(r.get("pose_rate_hz", 50.0)),
    )
    rig = Rig.from_cameras(d["cameras"], source)
    rig.require_ordered()
    e = d.get("errors", {})
    errors = ErrorSpec(
        robot_noise_m=float(e.get("robot_noise_mm", 0.0)) / 1e3,
        robot_noise_rad=float(np.deg2rad(e.get("robot_noise_deg", 0.0))),
        robot_scale=np.asarray(e.get("robot_scale", [0.0, 0.0, 0.0]), dtype=float),
        robot_yaw_scale=float(e.get("robot_yaw_scale", 0.0)),
        corner_noise_px=float(e.get("corner_noise_px", 0.3)),
        time_offset_s=float(e.get("time_offset_ms", 0.0)) / 1e3,
        time_jitter_s=float(e.get("time_jitter_ms", 0.0)) / 1e3,
        outliers=tuple((o["kind"], int(o.get("count", 1))) for o in e.get("outliers", [])),
    )
    objects = d.get("objects", {})
    return Scenario(
        name=d.get("name", source),
        configuration=cfg,
        robot=robot,
        X=pose_from_dict(truth[x_key], f"{source}: truth.{x_key}"),
        Y=pose_from_dict(truth[y_key], f"{source}: truth.{y_key}"),
        cameras=tuple(rig.models[cid] for cid in rig.camera_ids),
        cam0_T_cams=tuple(np.array(T) for T in rig.poses_in_order()),
        board=board_from_dict(d["board"]),
        errors=errors,
        n_objects=int(objects.get("count", 0)),
        objects_z_m=objects.get("z_m"),
        object_noise_m=float(objects.get("position_noise_mm", 0.0)) / 1e3,
    )


def unknowns_to_dict(configuration: Configuration, X: np.ndarray, Y: np.ndarray) -> dict:
    """``{base_T_cam, flange_T_target}`` or ``{flange_T_cam, base_T_target}`` with a 4x4 beside each."""
    x_key, y_key = UNKNOWNS[configuration]
    return {x_key: pose_with_matrix(X), y_key: pose_with_matrix(Y)}


def pose_with_matrix(T: np.ndarray) -> dict:
    """Pose dict plus its 4x4 ``matrix`` for readers who want it."""
    d = pose_to_dict(T)
    d["matrix"] = np.asarray(T, dtype=float).tolist()
    return d


def robot_to_dict(rb: RobotSpec) -> dict:
    """Artefact ``robot`` entry; the parallel robot's workspace cylinder and yaw range with it."""
    robot: dict = {"type": rb.kind, "dof": 4 if rb.kind == "parallel4" else 6}
    if rb.kind == "parallel4":
        robot["flange_z"] = rb.flange_z
        robot["workspace"] = {
            "cylinder_center_m": [float(v) for v in rb.cylinder_center_m],
            "cylinder_radius_m": rb.cylinder_radius_m,
            "cylinder_height_m": rb.cylinder_height_m,
            "yaw_range_deg": [float(np.rad2deg(v)) for v in rb.yaw_range_rad],
        }
    return robot
