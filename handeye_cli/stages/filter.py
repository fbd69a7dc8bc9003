"""`handeye filter`: detections in, the pose set for `solve` out, with a reason for every frame dropped."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.convert import board_from_dict
from handeye_cli.errors import InputError, UnsolvableError
from handeye_cli.model import Configuration, pose_from_dict, schema_id


@dataclass(frozen=True, kw_only=True)
class FilterOptions:
    """Thresholds, in the units of the command line's options."""

    max_reproj_px: float = 1.0  # board pose fits its corners worse than this: dropped
    keep_moving: bool = False
    angle_tol_deg: float = 0.5  # screw invariants: rotation angles of robot and camera motion agree
    pitch_tol_mm: float = 2.0  # and their translations along the screw axis
    min_inliers: int = 6
    ransac: bool = True
    conventions: bool = True
    max_poses: int | None = None
    dof: int | None = None
    seed: int = 0


def frames_from_detections(doc: dict, options: FilterOptions) -> tuple[list[dict], list[dict]]:
    """Frames with a usable cam0 observation, and the dropped table (one row per dropped observation).

    A frame needs its reference camera (cam0): the other cameras of a rig
    join it when their own detection is good.
    """
    by_frame: dict[int, dict[str, dict]] = {}
    for entry in doc["frames"]:
        by_frame.setdefault(entry["index"], {})[entry["camera_id"]] = entry
    kept, dropped = [], []
    for index in sorted(by_frame):
        observations = []
        for cid in sorted(by_frame[index]):
            e = by_frame[index][cid]
            reason, detail = _drop_reason(e, options)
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
                "observations": [obs for _, obs in observations],
            }
        )
    return kept, dropped


def _drop_reason(e: dict, options: FilterOptions) -> tuple[str | None, str | None]:
    if e["status"] != "ok":
        return e.get("reason", "failed"), e.get("detail")
    if "base_T_flange" not in e:
        return "no_robot_pose", None
    if e.get("moving") and not options.keep_moving:
        return "moving", f"taken while the robot moved (robot_dt {e.get('robot_dt_ms', 0):.1f} ms)"
    rms = e.get("reproj_rms_px")
    if rms is not None and rms > options.max_reproj_px:
        return "reprojection", f"{rms:.2f} px > --max-reproj-px {options.max_reproj_px}"
    return None, None


def _arrays(frames: list[dict], source: str) -> tuple[np.ndarray, np.ndarray]:
    P = np.stack([pose_from_dict(f["base_T_flange"], f"{source}: frames[{f['index']}]") for f in frames])
    C = np.stack(
        [
            pose_from_dict(f["observations"][0]["cam_T_target"], f"{source}: frames[{f['index']}]")
            for f in frames
        ]
    )
    return P, C


def run(doc: dict, *, source: str, options: FilterOptions, provenance: dict) -> dict:
    """The pose set from a validated detections document or pose set (handeye-math.md sections 5 and 6).

    Frames go when their detection failed, fit badly, moved or lack a robot
    pose; then the motions are checked against each other by the screw
    invariants (seeded RANSAC), the conventions by the four readings, and
    what is left by the nontrivial-solution test.

    Raises
    ------
    InputError
        When another reading of the conventions fits clearly better (exit 2, naming the mistake).
    UnsolvableError
        When fewer than 3 frames survive, or the survivors cannot determine the answer.
    """
    from handeye_cli.core import filter as core

    if doc["schema"].startswith("handeye/detections/"):
        kept, dropped = frames_from_detections(doc, options)
    else:
        kept, dropped = list(doc["frames"]), list(doc.get("dropped", []))
    _need(kept, dropped, 3)
    cfg = Configuration(doc["configuration"])
    dof = options.dof if options.dof is not None else doc.get("dof")
    checks: dict = {}
    P, C = _arrays(kept, source)
    try:
        if options.conventions:
            diag = core.diagnose_conventions(P, C, cfg, dof=dof)
            checks["conventions"] = {"verdict": diag.verdict, "pitch_ratio": diag.pitch_ratio}
            if not diag.ok:
                raise InputError(f"{source}: {diag.verdict}")
        if options.ransac and len(kept) >= options.min_inliers:
            rng = np.random.default_rng(options.seed)
            ff = core.ransac_frames(
                P, C, cfg, rng=rng, angle_tol_deg=options.angle_tol_deg, pitch_tol_mm=options.pitch_tol_mm,
                min_inliers=options.min_inliers, dof=dof,
            )  # fmt: skip
            checks["ransac"] = {"iterations": int(ff.iterations), "outliers": int((~ff.inliers).sum())}
            for f, inlier, reason in zip(kept, ff.inliers, ff.reasons, strict=True):
                if not inlier:
                    dropped.append(
                        {"index": f["index"], "camera_id": "cam0", "reason": "outlier", "detail": reason}
                    )
            kept = [f for f, inlier in zip(kept, ff.inliers, strict=True) if inlier]
            _need(kept, dropped, 3)
            P, C = _arrays(kept, source)
        if options.max_poses is not None and len(kept) > options.max_poses:
            best = core.best_subset(P, C, cfg, options.max_poses, dof=dof)
            checks["max_poses"] = {
                "n": options.max_poses,
                "smallest_relative_sv": float(best.smallest_relative_sv),
                "first_n_smallest_relative_sv": float(best.first_n_smallest_relative_sv),
            }
            for f, chosen in zip(kept, best.mask, strict=True):
                if not chosen:
                    dropped.append({"index": f["index"], "camera_id": "cam0", "reason": "not_selected",
                                    "detail": f"outside the best {options.max_poses} (--max-poses)"})  # fmt: skip
            kept = [f for f, chosen in zip(kept, best.mask, strict=True) if chosen]
            P, C = _arrays(kept, source)
        nt = core.nontrivial_check(P, C, cfg, dof=dof)
    except UnsolvableError as err:
        raise UnsolvableError(f"{source}: {err}") from err
    checks["solvability"] = {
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
    if not nt.ok:
        raise UnsolvableError(
            f"{source}: the kept poses cannot determine the answer: {'; '.join(nt.failures)}"
        )
    kept.sort(key=lambda f: f["index"])
    dropped.sort(key=lambda d: (d["index"], d.get("camera_id", "")))
    out: dict = {"schema": schema_id("poseset"), "configuration": cfg.value, "dof": int(nt.dof)}
    for key in ("robot", "cameras", "board", "object_points_m", "constraints", "reference"):
        if key in doc:
            out[key] = doc[key]
    if "board" in doc and "object_points_m" not in out:
        out["object_points_m"] = board_from_dict(doc["board"]).object_points().tolist()
    out["frames"] = kept
    out["dropped"] = dropped
    out["checks"] = checks
    out["provenance"] = provenance
    return out


def _finite(value: float) -> float | None:
    """A number for the artefact; None where the check does not apply (NaN) or is unbounded."""
    return float(value) if np.isfinite(value) else None


def _need(kept: list, dropped: list, n: int) -> None:
    if len(kept) < n:
        reasons = sorted({d["reason"] for d in dropped})
        raise UnsolvableError(
            f"only {len(kept)} usable frames after filtering (dropped: {', '.join(reasons) or 'none'}); "
            f"at least {n} are needed"
        )


def summary(doc: dict) -> str:
    """The kept/dropped table and the checks, for stderr."""
    checks = doc["checks"]
    sol = checks["solvability"]
    lines = [f"robot: {sol['robot_type']}"]
    if "conventions" in checks:
        lines.append(f"conventions: {checks['conventions']['verdict']}")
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
