"""`handeye intrinsics`: board views in, calibrated cameras (and a rig) out (docs/intrinsics.md).

Views come from a detections artefact (its corners) or from a recording, detected here with the
``detect`` stage's per-frame detection (same boards, same detectors, 16-bit IR stretched, a
process pool). The recording's intrinsics only seed the detection; no robot pose is needed.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from handeye_cli.core.board import BoardSpec
from handeye_cli.core.intrinsics import IntrinsicsOptions, IntrinsicsResult, View, calibrate
from handeye_cli.errors import InputError, UnsolvableError

#: Detection failures whose corners still serve intrinsics: the pose check used the old intrinsics
#: (reprojection), or no robot pose matched, which intrinsics do not need.
USABLE_FAILURES = ("no_robot_pose", "reprojection_too_large")


@dataclass
class Views:
    """Every camera's views, keyed by camera id; ``ids`` are the board point ids of each view."""

    board: BoardSpec
    sizes: dict[str, tuple[int, int]]
    views: dict[str, list[View]] = field(default_factory=dict)
    ids: dict[str, list[np.ndarray]] = field(default_factory=dict)
    frames: dict[str, list[int]] = field(default_factory=dict)  # frame index of each view

    def add(self, cid: str, frame: int, name: str, ids, corners) -> None:
        ids = np.asarray(ids, dtype=int)
        obj = self.board.object_points()[ids]
        self.views.setdefault(cid, []).append(
            View(name=name, object_m=obj, image_px=np.asarray(corners, float))
        )
        self.ids.setdefault(cid, []).append(ids)
        self.frames.setdefault(cid, []).append(int(frame))


def _name(frame: dict, cid: str) -> str:
    src = frame.get("source") or {}
    where = src.get("file") or (f"{src['topic']} @ {src['stamp_ns']}" if "topic" in src else None)
    return f"{cid} frame {frame['index']}" + (f" ({where})" if where else "")


def views_from_detections(doc: dict) -> Views:
    """The corners of a detections artefact (frames ok, or failed only for a reason in USABLE_FAILURES)."""
    board = BoardSpec.from_dict(doc["board"])
    sizes = {c["camera_id"]: (int(c["width_px"]), int(c["height_px"])) for c in doc["cameras"]}
    out = Views(board=board, sizes=sizes)
    for f in doc["frames"]:
        if "corners_px" not in f or "point_ids" not in f:
            continue
        if f["status"] != "ok" and f.get("reason") not in USABLE_FAILURES:
            continue
        out.add(f["camera_id"], f["index"], _name(f, f["camera_id"]), f["point_ids"], f["corners_px"])
    return out


def views_from_recording(
    rec, board: BoardSpec, *, jobs: int, config=None, sync_tol_ms: float = 5.0, progress=None
) -> Views:
    """Detect the board in every image of ``rec`` (the detect stage's workers) and keep the corners."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from handeye_cli.stages import detect as detect_stage

    cameras = dict(rec.cameras)
    tasks = (
        detect_stage._Task(stamp_ns=f.stamp_ns, camera_id=f.camera_id, frame=f) for f in rec.image_frames()
    )
    bound = detect_stage._Bound(board, cameras, config)
    executor = None
    if jobs > 1:
        context = multiprocessing.get_context("forkserver")
        executor = ProcessPoolExecutor(jobs, mp_context=context, initializer=detect_stage._one_thread)
    stamps, entries = [], []
    try:
        for task, result in detect_stage.zip_tasks(tasks, executor, bound, window=2 * max(jobs, 1)):
            stamps.append(task.stamp_ns)
            entries.append((task, result))
            if progress:
                progress(1)
    finally:
        if executor is not None:
            executor.shutdown()
    if not entries:
        raise InputError(f"{rec.source}: the recording holds no images")
    indices = detect_stage._frame_indices(stamps, int(sync_tol_ms * 1e6))
    out = Views(board=board, sizes={c: (m.width_px, m.height_px) for c, m in cameras.items()})
    for k, (task, result) in enumerate(entries):
        if "corners_px" not in result or (
            result["status"] != "ok" and result.get("reason") not in USABLE_FAILURES
        ):
            continue
        frame = {"index": indices[k], "source": rec.frame_source(task.frame)}
        out.add(
            task.camera_id,
            indices[k],
            _name(frame, task.camera_id),
            result["point_ids"],
            result["corners_px"],
        )
    return out


@dataclass(frozen=True, kw_only=True)
class Options:
    intrinsics: IntrinsicsOptions = IntrinsicsOptions()
    select: int | None = None  # choose this many views per camera (core/intrinsics_coverage.py)


@dataclass
class Outcome:
    cameras: dict[str, IntrinsicsResult]
    rigs: dict = field(default_factory=dict)  # camera_id -> RigResult
    selected: dict[str, int] = field(default_factory=dict)  # camera_id -> views before --select
    coverage: list[dict] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def run(views: Views, options: Options) -> Outcome:
    """Calibrate every camera, then each camera's transform to cam0 (rig), and measure the coverage."""
    from handeye_cli.core.intrinsics_coverage import cell_name, empty_cells, select_views, tilts_deg
    from handeye_cli.core.intrinsics_rig import calibrate_rig

    if not views.views:
        raise UnsolvableError("no image has the board: nothing to calibrate from")
    out = Outcome(cameras={})
    for cid in sorted(views.views):
        vs = views.views[cid]
        w, h = views.sizes[cid]
        if options.select is not None and options.select < len(vs):
            # only its views and poses are used: no resampled sigma for this first pass
            first = calibrate(vs, w, h, dataclasses.replace(options.intrinsics, sigma_method="linearised"))
            keep_names = set(first.views)
            usable = [k for k, v in enumerate(vs) if v.name in keep_names]
            picked = select_views([vs[k] for k in usable], first.rvecs, w, h, options.select)
            chosen = {usable[k] for k in picked}
            out.selected[cid] = len(vs)
            for name in ("views", "ids", "frames"):
                seq = getattr(views, name)[cid]
                getattr(views, name)[cid] = [x for k, x in enumerate(seq) if k in chosen]
            vs = views.views[cid]
        res = calibrate(vs, w, h, options.intrinsics)
        out.cameras[cid] = res
        kept = [v for v in vs if v.name in set(res.views)]
        empty = empty_cells(kept, w, h)
        out.coverage.append(
            {
                "camera_id": cid,
                "width_px": w,
                "height_px": h,
                "corners_px": np.concatenate([v.image_px for v in kept]),
                "tilts_deg": tilts_deg(res.rvecs),
                "empty_cells": empty,
                "grid": (3, 3),
                "empty_names": [cell_name(i, j) for i, j in empty],
            }
        )
    if "cam0" in out.cameras:
        for cid in sorted(c for c in out.cameras if c != "cam0"):
            pairs = _pairs(views, out.cameras, cid)
            try:
                out.rigs[cid] = calibrate_rig(cid, pairs, out.cameras["cam0"], out.cameras[cid])
            except UnsolvableError as err:
                out.notes.append(f"no rig transform for {cid}: {err}")
    return out


def _pairs(views: Views, cams: dict[str, IntrinsicsResult], cid: str) -> list:
    from handeye_cli.core.intrinsics_rig import common_points

    kept0, keptk = set(cams["cam0"].views), set(cams[cid].views)
    by_frame = {
        f: (v, i)
        for f, v, i in zip(views.frames["cam0"], views.views["cam0"], views.ids["cam0"], strict=True)
        if v.name in kept0
    }
    pairs = []
    for f, v, i in zip(views.frames[cid], views.views[cid], views.ids[cid], strict=True):
        if v.name in keptk and f in by_frame:
            pair = common_points(by_frame[f][0], v, by_frame[f][1], i)
            if pair is not None:
                pairs.append(pair)
    return pairs


def camera_entries(out: Outcome) -> list[dict]:
    """Entries for ``io/camera_files.py``: our cameras.yaml keys, rms_px, sigma, rig transform."""
    from handeye_cli.model import pose_to_dict

    entries = []
    for cid, res in sorted(out.cameras.items()):
        sigma = {(f"{n}_px" if n in ("fx", "fy", "cx", "cy") else n): v for n, v in res.sigma.items()}
        entry = {
            "camera_id": cid,
            "width_px": res.width_px,
            "height_px": res.height_px,
            "K": res.K.tolist(),
            "distortion_model": res.model,
            "dist": [float(v) for v in res.dist],
            "rms_px": res.rms_px,
            "corner_sigma_px": res.corner_sigma_px,
            "n_views": len(res.views),
            "sigma": sigma,
            "sigma_method": res.sigma_method,
        }
        rig = out.rigs.get(cid)
        if rig is not None:
            entry["cam0_T_cam"] = pose_to_dict(rig.cam0_T_cam)
            entry["cam0_T_cam_source"] = "estimated"
            entry["cam0_T_cam_sigma"] = {
                "rotation_deg": [float(v) for v in rig.sigma_rot_deg],
                "translation_mm": [float(v) for v in rig.sigma_t_mm],
            }
            entry["cam0_T_cam_matrix"] = rig.cam0_T_cam.tolist()
        entries.append(entry)
    return entries


def _sigma_method_text(res: IntrinsicsResult) -> str:
    if res.sigma_method == "linearised" or res.cov_linearised is None:
        return f"{res.sigma_method} (Gauss-Newton covariance at the corner noise)"
    lin = np.sqrt(np.maximum(np.diag(res.cov_linearised), 0.0))
    ratio = ", ".join(
        f"{n} x{res.sigma[n] / v:.1f}" for n, v in zip(res.param_names[:4], lin[:4], strict=True) if v > 0
    )
    if res.sigma_method == "profile":
        n = len(res.profiles)
        cut = " (a scan ended still flat: at least this)" if any(p.truncated for p in res.profiles) else ""
        return (
            f"profile likelihood along the {n} weakest direction{'s' if n > 1 else ''} of the projection, "
            f"linearised elsewhere ({ratio} the linearised sigma){cut}"
        )
    if res.sigma_method == "parametric_bootstrap":
        return (
            f"parametric bootstrap ({res.n_replicates} calibrations from scratch of corners simulated at the "
            f"estimate and its corner noise) where it spreads wider than the linearised covariance "
            f"({ratio} the linearised sigma)"
        )
    return (
        f"{res.sigma_method} over the views where it exceeds the linearised covariance "
        f"({ratio} the linearised sigma)"
    )


def summary(out: Outcome) -> str:
    """Per camera: the estimate with 1-sigma, RMS, dropped views and threshold, coverage; per rig camera."""
    lines = []
    for c in out.coverage:
        cid = c["camera_id"]
        res = out.cameras[cid]
        s = res.sigma
        if cid in out.selected:
            lines.append(
                f"{cid}: --select chose {len(res.views) + len(res.dropped)} of {out.selected[cid]} views"
            )
        lines.append(
            f"{cid}: {res.model}, {len(res.views)} views, {res.n_points} corners, RMS {res.rms_px:.3f} px, "
            f"corner noise {res.corner_sigma_px:.3f} px"
            + (f", soft_l1 at {res.robust_scale_px:.3f} px" if res.robust_scale_px else "")
        )
        lines.append(f"  1-sigma: {_sigma_method_text(res)}")
        lines.append(
            f"  fx {res.K[0, 0]:.2f} +- {s['fx']:.2f}, fy {res.K[1, 1]:.2f} +- {s['fy']:.2f}, "
            f"cx {res.K[0, 2]:.2f} +- {s['cx']:.2f}, cy {res.K[1, 2]:.2f} +- {s['cy']:.2f} px"
        )
        coeffs = ", ".join(
            f"{n} {v:.5g} +- {s[n]:.2g}" for n, v in zip(res.param_names[4:], res.dist, strict=True)
        )
        lines.append(f"  {coeffs}")
        if res.outlier_threshold_px < float("inf"):
            lines.append(
                f"  outlier threshold {res.outlier_threshold_px:.3f} px (median + 3.5 x 1.4826 x MAD of "
                f"per-view RMS, median {np.median(res.view_rms_px):.3f} px)"
            )
        for name, rms in res.dropped:
            lines.append(f"  dropped {name}: RMS {rms:.3f} px")
        if res.model == "thin_prism" and s["cx"] > 0:
            lines.append(
                f"warning: {cid}: thin_prism's cx, cy trade with a tilt of the camera frame (p1, p2, s1..s4 "
                "absorb it to second order): the principal point may be tens of px off, as its "
                f"{res.sigma_method} sigma {s['cx']:.1f}, {s['cy']:.1f} px says (docs/intrinsics.md); "
                "--fix-principal-point or rational_polynomial if you need it"
            )
        t = c["tilts_deg"]
        lines.append(f"  board tilt {t.min():.0f}-{t.max():.0f} deg (median {np.median(t):.0f})")
        if c["empty_names"]:
            lines.append(
                f"warning: {cid}: no corners in the image's {', '.join(c['empty_names'])} (of a 3 x 3 grid); "
                "the distortion there is extrapolated: add views with the board there"
            )
    for cid, rig in sorted(out.rigs.items()):
        t = rig.cam0_T_cam[:3, 3] * 1e3
        lines.append(
            f"cam0_T_{cid}: t [{t[0]:.2f}, {t[1]:.2f}, {t[2]:.2f}] mm +- "
            f"[{', '.join(f'{v:.2f}' for v in rig.sigma_t_mm)}] mm, rotation +- "
            f"[{', '.join(f'{v:.3f}' for v in rig.sigma_rot_deg)}] deg, from {rig.n_frames} frames, "
            f"RMS {rig.rms_px:.3f} px"
        )
    lines += [f"note: {n}" for n in out.notes]
    return "\n".join(lines)
