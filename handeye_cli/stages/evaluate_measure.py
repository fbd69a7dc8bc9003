"""What `handeye evaluate` measures of one (X, Y) on a pose set: the pose set as arrays, and every figure.

Figures come from :mod:`handeye_cli.core.evaluate` applied to the reported
poses (never to corrected ones): the loop residual per pose, the
reprojection RMS of the board corners through the calibrated chain, the
repeat positioning error of the board centre and, with a known answer,
the errors of X and Y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.convert import UNKNOWNS, board_from_dict
from handeye_cli.core import evaluate as ev
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.solve import loop_residuals
from handeye_cli.errors import HandeyeError, InputError
from handeye_cli.io.views import Calibration, PoseSet
from handeye_cli.model import Configuration, pose_from_dict
from handeye_cli.stages import solve as solve_stage


@dataclass(frozen=True, kw_only=True, eq=False)
class PoseData:
    """The pose set as arrays, with what reprojection and the truth comparison need."""

    arrays: solve_stage.PoseArrays
    dof: int
    views: list[list[tuple[CameraModel, np.ndarray, np.ndarray, np.ndarray]]]  # per pose
    corners: list[ev.CornerSet]  # the same, flattened per camera
    board_point_m: np.ndarray  # (3,) target frame
    board_point_name: str
    board_outline_m: np.ndarray  # (4, 3) target frame
    truth: dict | None  # {x_key: 4x4, y_key: 4x4 (those known), "source": str}


def _observation_views(poses: PoseSet, calibration: Calibration) -> list:
    """Per pose: (camera, cam0_T_cam, board points, corners) of every observation with corners.

    The cameras are the calibration's (its rig as solved), else the pose set's.
    """
    rig = calibration.rig if calibration.rig.entries else poses.rig
    corners = poses.corners
    if not len(corners.object_points_m) or not rig.entries:
        return [[] for _ in poses.indices]
    points = corners.object_points_m
    views = []
    for index in poses.indices:
        row = []
        for v in corners.of(index):
            if rig.entry(v.camera_id) is not None and (T := rig.pose(v.camera_id)) is not None:
                row.append((rig.model(v.camera_id), T, points[v.point_ids], v.corners_px))
        views.append(row)
    return views


def _board(poses: PoseSet) -> tuple[np.ndarray, str, np.ndarray]:
    """Board point for the repeat positioning error, its description, and the plate outline."""
    doc, source = poses.raw, poses.source
    points = poses.corners.object_points_m
    if doc.get("board"):
        try:
            x0, y0, x1, y1 = board_from_dict(doc["board"]).plate_extent_m()
        except HandeyeError as err:
            raise InputError(f"{source}: board: {err}") from err
    elif len(points):
        (x0, y0, _), (x1, y1, _) = points.min(axis=0), points.max(axis=0)
    else:
        x0, y0, x1, y1 = 0.0, 0.0, 0.1, 0.1
    outline = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])
    if len(points):
        return points.mean(axis=0), "board centre (mean of the board points)", outline
    if doc.get("board"):
        return outline.mean(axis=0), "plate centre", outline
    return np.zeros(3), "board origin", outline


def _truth(poses: PoseSet, ground_truth: dict | None) -> dict | None:
    """The known X and Y: the ground-truth artefact, else the pose set's ``reference``."""
    cfg = poses.configuration
    if ground_truth is not None:
        if Configuration(ground_truth["configuration"]) is not cfg:
            raise InputError(
                f"{poses.source}: the ground truth is {ground_truth['configuration']}, the pose set {cfg.value}"
            )
        truth = {
            k: pose_from_dict(ground_truth[k], f"ground truth.{k}")
            for k in UNKNOWNS[cfg]
            if k in ground_truth
        }
        label = "ground truth"
    elif poses.raw.get("reference"):
        truth = dict(poses.reference)  # decoded with the pose set
        label = poses.raw["reference"].get("source", "reference of the pose set")
    else:
        return None
    return {**truth, "source": label} if truth else None


def pose_data(poses: PoseSet, calibration: Calibration, ground_truth: dict | None) -> PoseData:
    """What every measure of the pose set needs, from the views of the pose set and the calibration."""
    point, name, outline = _board(poses)
    views = _observation_views(poses, calibration)
    return PoseData(
        arrays=poses,
        dof=calibration.dof,
        views=views,
        corners=ev.corner_sets(views),
        board_point_m=point,
        board_point_name=name,
        board_outline_m=outline,
        truth=_truth(poses, ground_truth),
    )


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def measure(X: np.ndarray, Y: np.ndarray, data: PoseData) -> dict:
    """Every figure of one (X, Y) on the pose set; arrays per pose plus summaries."""
    a = data.arrays
    cfg = a.configuration
    rot, trans = loop_residuals(X, Y, a.base_T_flange, a.cam_T_target, cfg)
    out: dict = {"loop_rot_deg": rot, "loop_trans_mm": trans}
    if data.corners:
        chain = ev.chain_cam_T_target(X, Y, a.base_T_flange, cfg)
        n = len(a.indices)
        sq, count = np.zeros(n), np.zeros(n)
        by_camera: dict[str, list[np.ndarray]] = {}
        errors: list[np.ndarray] = []
        for c in data.corners:
            in_cam = ev.corners_in_camera(c, chain)
            front = in_cam[:, 2] > 0  # a chain that puts a point behind the camera cannot project it
            e = np.linalg.norm(c.camera.project(in_cam[front]) - c.corners_px[front], axis=-1)
            sq += np.bincount(c.pose[front], weights=e**2, minlength=n)
            count += np.bincount(c.pose[front], minlength=n)
            by_camera.setdefault(c.camera.camera_id, []).append(e)
            errors.append(e)
        every = np.concatenate(errors)
        if every.size:
            out["reproj_px"] = [float(np.sqrt(s / k)) if k else None for s, k in zip(sq, count, strict=True)]
            out["reproj_rms_px"] = rms(every)
            out["reproj_max_px"] = float(every.max())
            out["reproj_rms_px_by_camera"] = {k: rms(np.concatenate(v)) for k, v in sorted(by_camera.items())}
            out["n_corners"] = int(every.size)
    out["repeat"] = ev.repeat_positioning(X, a.base_T_flange, a.cam_T_target, cfg, data.board_point_m)
    if data.truth is not None:
        out["truth"] = {
            k: ev.transform_error(T, data.truth[k], vertical_split=data.dof == 4)
            for k, T in zip(UNKNOWNS[cfg], (X, Y), strict=True)
            if k in data.truth
        }
    return out


def summary_figures(m: dict) -> dict:
    """The summary numbers of :func:`_measure` as plain values, for rows of tables."""
    out = {
        "loop_rot_rms_deg": rms(m["loop_rot_deg"]),
        "loop_trans_rms_mm": rms(m["loop_trans_mm"]),
    }
    if "reproj_rms_px" in m:
        out["reproj_rms_px"] = m["reproj_rms_px"]
    out["repeat_positioning_mm"] = m["repeat"].rms_mm
    if "truth" in m:
        out["error_vs_truth"] = m["truth"]
    return out
