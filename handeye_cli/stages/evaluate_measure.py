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
from handeye_cli.io.views import PoseSet, Rig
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


def _observation_views(doc: dict, calibration: dict, arrays: solve_stage.PoseArrays, source: str) -> list:
    """Per pose: (camera, cam0_T_cam, board points, corners) of every observation with corners."""
    cams = calibration.get("cameras") or doc.get("cameras") or []
    corners = (arrays if arrays.raw is doc else PoseSet.from_doc(doc, source)).corners
    if not len(corners.object_points_m) or not cams:
        return [[] for _ in arrays.indices]
    rig = Rig.from_cameras(cams, source)
    points = corners.object_points_m
    views = []
    for index in arrays.indices:
        row = []
        for v in corners.of(index):
            if rig.entry(v.camera_id) is not None and (T := rig.pose(v.camera_id)) is not None:
                row.append((rig.model(v.camera_id), T, points[v.point_ids], v.corners_px))
        views.append(row)
    return views


def _board(doc: dict, source: str) -> tuple[np.ndarray, str, np.ndarray]:
    """Board point for the repeat positioning error, its description, and the plate outline."""
    points = np.asarray(doc.get("object_points_m") or np.zeros((0, 3)), dtype=float)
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


def _truth(doc: dict, ground_truth: dict | None, cfg: Configuration, source: str) -> dict | None:
    """The known X and Y: the ground-truth artefact, else the pose set's ``reference``."""
    keys = UNKNOWNS[cfg]
    if ground_truth is not None:
        if Configuration(ground_truth["configuration"]) is not cfg:
            raise InputError(
                f"{source}: the ground truth is {ground_truth['configuration']}, the pose set {cfg.value}"
            )
        found, where = ground_truth, "ground truth"
        label = "ground truth"
    elif doc.get("reference"):
        found, where = doc["reference"], "reference"
        label = doc["reference"].get("source", "reference of the pose set")
    else:
        return None
    truth = {k: pose_from_dict(found[k], f"{where}.{k}") for k in keys if k in found}
    return {**truth, "source": label} if truth else None


def pose_data(doc: dict, calibration: dict, ground_truth: dict | None, source: str) -> PoseData:
    arrays = solve_stage.pose_arrays(doc, source)
    point, name, outline = _board(doc, source)
    views = _observation_views(doc, calibration, arrays, source)
    return PoseData(
        arrays=arrays,
        dof=int(calibration["dof"]),
        views=views,
        corners=ev.corner_sets(views),
        board_point_m=point,
        board_point_name=name,
        board_outline_m=outline,
        truth=_truth(doc, ground_truth, arrays.configuration, source),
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
