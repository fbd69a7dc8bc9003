"""`handeye filter`: detections in, the pose set for `solve` out, with a reason for every frame dropped."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.convert import board_from_dict
from handeye_cli.errors import InputError, UnsolvableError
from handeye_cli.io.views import Detections, PoseSet
from handeye_cli.model import Configuration, schema_id


@dataclass(frozen=True, kw_only=True)
class FilterOptions:
    """Thresholds, in the units of the command line's options; None: from the set's own noise
    (:mod:`handeye_cli.core.filter.tolerances`)."""

    max_reproj_px: float | None = None  # board pose fits its corners worse than this: dropped
    keep_moving: bool = False
    angle_tol_deg: float | None = None  # screw invariants: rotation angles of robot and camera motion agree
    pitch_tol_mm: float | None = None  # and their translations along the screw axis
    min_inliers: int = 6
    ransac: bool = True
    conventions: bool = True
    max_poses: int | None = None
    dof: int | None = None
    seed: int = 0


def reprojection_tolerances(detections: Detections, options: FilterOptions) -> dict:
    """Per camera, the reprojection tolerance: given, or from its frames' RMS (median + 5 robust sigma)."""
    from handeye_cli.core.filter.tolerances import given, reprojection_tolerance

    rms: dict[str, list[float]] = {}
    for e in detections.raw["frames"]:
        values = rms.setdefault(e["camera_id"], [])
        if e["status"] == "ok" and e.get("reproj_rms_px") is not None:
            values.append(float(e["reproj_rms_px"]))
    if options.max_reproj_px is not None:
        return {cid: given("max_reproj_px", options.max_reproj_px) for cid in sorted(rms)}
    return {cid: reprojection_tolerance(np.array(v)) for cid, v in sorted(rms.items())}


def timing_unknown(entry: dict) -> bool:
    """The frame comes from a recording without time stamps: static, timing unknown, never moving."""
    return entry.get("timing") == "unknown"


def tolerance_option(value: str, flag: str) -> float | None:
    """A tolerance option's value: None for ``auto``, else a finite positive number (InputError)."""
    if value.strip().lower() == "auto":
        return None
    try:
        number = float(value)
    except ValueError:
        number = float("nan")
    if not (np.isfinite(number) and number > 0):
        raise InputError(f"{flag} {value!r}: expected auto or a positive number")
    return number


def frames_from_detections(
    detections: Detections, options: FilterOptions, tolerances: dict | None = None
) -> tuple[list[dict], list[dict]]:
    """Frames with a usable cam0 observation, and the dropped table (one row per dropped observation).

    A frame needs its reference camera (cam0): the other cameras of a rig
    join it when their own detection is good. ``tolerances``: the
    reprojection tolerance per camera (default :func:`reprojection_tolerances`).
    """
    if tolerances is None:
        tolerances = reprojection_tolerances(detections, options)
    by_frame = detections.by_frame
    kept, dropped = [], []
    for index in sorted(by_frame):
        observations = []
        for cid in sorted(by_frame[index]):
            e = by_frame[index][cid]
            reason, detail = _drop_reason(e, options, tolerances.get(cid))
            if reason is not None:
                row = {"index": index, "camera_id": cid, "reason": reason}
                if detail:
                    row["detail"] = detail
                dropped.append(row)
                continue
            obs = {"camera_id": cid, "cam_T_target": e["cam_T_target"]}
            for key in ("corners_px", "point_ids", "reproj_rms_px", "cov_cam_T_target"):
                if key in e:
                    obs[key] = e[key]
            observations.append((e, obs))
        if not observations or observations[0][1]["camera_id"] != "cam0":
            if observations:  # the other cameras were fine, but without cam0 the frame cannot be used
                for _, obs in observations:
                    dropped.append(
                        {"index": index, "camera_id": obs["camera_id"], "reason": "no_reference_camera"}
                    )
            continue
        ref = observations[0][0]
        kept.append(
            {
                "index": index,
                "stamp_ns": ref["stamp_ns"],
                "base_T_flange": ref["base_T_flange"],
                **({"source": ref["source"]} if "source" in ref else {}),  # image file, or topic and stamp
                "observations": [obs for _, obs in observations],
            }
        )
    return kept, dropped


def _drop_reason(e: dict, options: FilterOptions, tol) -> tuple[str | None, str | None]:
    if e["status"] != "ok":
        return e.get("reason", "failed"), e.get("detail")
    if "base_T_flange" not in e:
        return "no_robot_pose", None
    if e.get("moving") and not options.keep_moving and not timing_unknown(e):
        return "moving", f"taken while the robot moved (robot_dt {e.get('robot_dt_ms', 0):.1f} ms)"
    rms = e.get("reproj_rms_px")
    if rms is not None and tol is not None and rms > tol.value:
        how = "auto" if tol.auto else "given"
        return "reprojection", f"{rms:.2f} px > --max-reproj-px {tol.value:.3g} ({how})"
    return None, None


def run(inputs: Detections | PoseSet, *, options: FilterOptions, provenance: dict) -> PoseSet:
    """The pose set from a detections artefact or a pose set (docs/invariants-and-conventions.md).

    Frames go when their detection failed, fit badly, moved or lack a robot
    pose; then the motions are checked against each other by the screw
    invariants (seeded RANSAC), the conventions by the four readings, and
    what is left by the nontrivial-solution test.

    Parameters
    ----------
    inputs : Detections or PoseSet
        The input's view (a pose set's frames are those cam0 observed); its source names it in messages.

    Returns
    -------
    PoseSet
        The pose set to write (``to_dict()``), its arrays those the checks ran on (not decoded again).

    Raises
    ------
    InputError
        When another reading of the conventions fits clearly better (exit 2, naming the mistake).
    UnsolvableError
        When fewer than 3 frames survive, or the survivors cannot determine the answer.
    """
    from handeye_cli.core import filter as core

    source, doc = inputs.source, inputs.raw
    checks: dict = {}
    if isinstance(inputs, Detections):
        reproj = reprojection_tolerances(inputs, options)
        checks["tolerances"] = {"max_reproj_px": {cid: t.to_dict() for cid, t in reproj.items()}}
        kept, dropped = frames_from_detections(inputs, options, reproj)
        unknown = sum(timing_unknown(e) for e in doc["frames"] if e["camera_id"] == "cam0")
        if unknown:
            checks["timing"] = {
                "unknown_frames": int(unknown),
                "note": "no time stamps in the recording: these frames are taken as static (never dropped "
                "as moving); hold the robot still at every pose",
            }
        _need(kept, dropped, 3, source)
        poses = PoseSet.from_doc({"configuration": doc["configuration"], "frames": kept}, source)
    else:
        poses, dropped = inputs, list(doc.get("dropped", []))
        for f in doc["frames"]:  # not among the pose set's frames, as in detections: no reference camera
            if all(o["camera_id"] != "cam0" for o in f["observations"]):
                dropped.extend(
                    {"index": f["index"], "camera_id": o["camera_id"], "reason": "no_reference_camera"}
                    for o in f["observations"]
                )
        _need(poses.indices, dropped, 3, source)
    cfg = poses.configuration
    dof = options.dof if options.dof is not None else doc.get("dof")
    try:
        if options.conventions:
            diag = core.diagnose_conventions(poses.base_T_flange, poses.cam_T_target, cfg, dof=dof)
            checks["conventions"] = {"verdict": diag.verdict, "pitch_ratio": diag.pitch_ratio}
            if not diag.ok:
                raise InputError(f"{source}: {diag.verdict}")
        if options.ransac and len(poses.indices) >= options.min_inliers:
            poses = _drop_outliers(poses, dropped, dof, options, checks)
            _need(poses.indices, dropped, 3, source)
        if options.max_poses is not None and len(poses.indices) > options.max_poses:
            poses = _select_best(poses, dropped, dof, options, checks)
        nt = core.nontrivial_check(poses.base_T_flange, poses.cam_T_target, cfg, dof=dof)
    except UnsolvableError as err:
        raise UnsolvableError(f"{source}: {err}") from err
    checks["solvability"] = _solvability(nt)
    if not nt.ok:
        raise UnsolvableError(
            f"{source}: the kept poses cannot determine the answer: {'; '.join(nt.failures)}"
        )
    order = np.argsort(poses.indices, kind="stable")  # as the frames are written: by index
    dropped.sort(key=lambda d: (d["index"], d.get("camera_id", "")))
    out: dict = {"schema": schema_id("poseset"), "configuration": cfg.value, "dof": int(nt.dof)}
    for key in ("robot", "cameras", "board", "object_points_m", "constraints", "reference"):
        if key in doc:
            out[key] = doc[key]
    if "board" in doc and "object_points_m" not in out:
        out["object_points_m"] = board_from_dict(doc["board"]).object_points().tolist()
    out["frames"] = [poses.frames[k] for k in order.tolist()]
    out["dropped"] = dropped
    out["checks"] = checks
    out["provenance"] = provenance
    return poses.with_document(out, order)


def _drop_outliers(poses: PoseSet, dropped: list, dof, options: FilterOptions, checks: dict) -> PoseSet:
    """The frames RANSAC keeps; each outlier goes to ``dropped`` with its reason, ``checks`` records it."""
    from handeye_cli.core import filter as core

    P, C, cfg = poses.base_T_flange, poses.cam_T_target, poses.configuration
    angle_t, pitch_t = _invariant_tolerances(P, C, cfg, options)
    checks.setdefault("tolerances", {}).update(
        angle_tol_deg=angle_t.to_dict(), pitch_tol_mm=pitch_t.to_dict()
    )
    rng = np.random.default_rng(options.seed)
    ff = core.ransac_frames(
        P, C, cfg, rng=rng, angle_tol_deg=angle_t.value, pitch_tol_mm=pitch_t.value,
        min_inliers=options.min_inliers, dof=dof,
    )  # fmt: skip
    checks["ransac"] = {"iterations": int(ff.iterations), "outliers": int((~ff.inliers).sum())}
    for index, inlier, reason in zip(poses.indices, ff.inliers, ff.reasons, strict=True):
        if not inlier:
            dropped.append({"index": index, "camera_id": "cam0", "reason": "outlier", "detail": reason})
    return poses.subset(np.flatnonzero(ff.inliers))


def _select_best(poses: PoseSet, dropped: list, dof, options: FilterOptions, checks: dict) -> PoseSet:
    """The best ``--max-poses`` frames; the others go to ``dropped`` as not selected."""
    from handeye_cli.core import filter as core

    assert options.max_poses is not None  # called only with a --max-poses below the frame count
    P, C = poses.base_T_flange, poses.cam_T_target
    best = core.best_subset(P, C, poses.configuration, options.max_poses, dof=dof)
    checks["max_poses"] = {
        "n": options.max_poses,
        "smallest_relative_sv": float(best.smallest_relative_sv),
        "first_n_smallest_relative_sv": float(best.first_n_smallest_relative_sv),
    }
    for index, chosen in zip(poses.indices, best.mask, strict=True):
        if not chosen:
            dropped.append({"index": index, "camera_id": "cam0", "reason": "not_selected",
                            "detail": f"outside the best {options.max_poses} (--max-poses)"})  # fmt: skip
    return poses.subset(np.flatnonzero(best.mask))


def _solvability(nt) -> dict:
    """The nontrivial-solution check as the artefact records it."""
    return {
        "ok": bool(nt.ok),
        "robot_type": nt.robot_type,
        "dof": int(nt.dof),
        "axis_spread_deg": _finite(nt.axis_spread_deg),
        "clear_motions": int(nt.n_clear_motions),
        "height_change_rms_mm": _finite(nt.height_change_rms_mm),
        "singular_values": [float(v) for v in nt.singular_values],
        "condition_number": _finite(nt.condition_number),
        "smallest_relative_sv": float(nt.smallest_relative),
        "weakest_direction": nt.weakest_direction,
        "failures": list(nt.failures),
    }


def _finite(value: float) -> float | None:
    """A number for the artefact; None where the check does not apply (NaN) or is unbounded."""
    return float(value) if np.isfinite(value) else None


def _invariant_tolerances(P: np.ndarray, C: np.ndarray, cfg: Configuration, options: FilterOptions) -> tuple:
    """``(angle_tol_deg, pitch_tol_mm)`` as :class:`~handeye_cli.core.filter.tolerances.Tolerance`: given,
    or from the set's screw-invariant differences."""
    from handeye_cli.core.filter.tolerances import given, invariant_tolerances

    if options.angle_tol_deg is not None and options.pitch_tol_mm is not None:
        return given("angle_tol_deg", options.angle_tol_deg), given("pitch_tol_mm", options.pitch_tol_mm)
    angle, pitch = invariant_tolerances(P, C, cfg)
    if options.angle_tol_deg is not None:
        angle = given("angle_tol_deg", options.angle_tol_deg)
    if options.pitch_tol_mm is not None:
        pitch = given("pitch_tol_mm", options.pitch_tol_mm)
    return angle, pitch


#: The option that keeps the frames dropped for each reason.
KEEP_OPTION = {
    "moving": "--keep-moving keeps frames taken while the robot moved",
    "reprojection": "--max-reproj-px N raises the reprojection tolerance",
    "outlier": "--no-ransac keeps inconsistent frames (or raise --angle-tol-deg / --pitch-tol-mm)",
    "no_robot_pose": "pair every image with a robot pose (check the pose files or topics)",
}


def _need(kept: list, dropped: list, n: int, source: str) -> None:
    if len(kept) < n:
        frames: dict[str, set] = {}
        for d in dropped:
            frames.setdefault(d["reason"], set()).add(d["index"])
        counts = {reason: len(indices) for reason, indices in frames.items()}
        listed = ", ".join(f"{r} {k} frames" for r, k in sorted(counts.items())) or "none"
        hints = [KEEP_OPTION[r] for r in sorted(counts, key=lambda r: -counts[r]) if r in KEEP_OPTION]
        hint = f"; {'; '.join(hints)}" if hints else ""
        raise UnsolvableError(
            f"{source}: only {len(kept)} usable frames after filtering (dropped: {listed}); "
            f"at least {n} are needed{hint}"
        )


def summary(poses: PoseSet) -> str:
    """The kept/dropped table and the checks, for stderr."""
    doc = poses.raw
    checks = doc["checks"]
    sol = checks["solvability"]
    lines = [f"robot: {sol['robot_type']}"]
    if "conventions" in checks:
        lines.append(f"conventions: {checks['conventions']['verdict']}")
    for name, tol in checks.get("tolerances", {}).items():
        for cid, t in tol.items() if name == "max_reproj_px" else [("", tol)]:
            lines.append(f"tolerance --{name.replace('_', '-')}{' ' + cid if cid else ''}: {t['words']}")
    if "timing" in checks:
        lines.append(
            f"timing unknown for {checks['timing']['unknown_frames']} frames: {checks['timing']['note']}"
        )
    lines.append(f"kept {len(doc['frames'])} frames; dropped:")
    for d in doc["dropped"]:
        detail = f" ({d['detail']})" if d.get("detail") else ""
        lines.append(f"  frame {d['index']:4d} {d.get('camera_id', ''):5s} {d['reason']}{detail}")
    if not doc["dropped"]:
        lines.append("  none")
    lines.append(
        f"solvable: smallest relative singular value {sol['smallest_relative_sv']:.3g}, "
        f"condition number {sol['condition_number'] or float('inf'):.3g}"
    )
    return "\n".join(lines)
