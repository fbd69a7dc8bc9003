"""`handeye filter`: detections in, the pose set for `solve` out, with a reason for every frame dropped."""

from __future__ import annotations

from dataclasses import dataclass

from handeye_cli.convert import board_from_dict
from handeye_cli.errors import UnsolvableError
from handeye_cli.model import schema_id


@dataclass(frozen=True, kw_only=True)
class FilterOptions:
    """Thresholds, in the units of the command line's options."""

    max_reproj_px: float = 1.0  # board pose fits its corners worse than this: dropped
    keep_moving: bool = False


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


def run(doc: dict, *, options: FilterOptions, provenance: dict) -> dict:
    """The pose set from a validated detections document.

    Raises
    ------
    UnsolvableError
        When fewer than 3 frames survive (nothing to calibrate from).
    """
    kept, dropped = frames_from_detections(doc, options)
    if len(kept) < 3:
        reasons = sorted({d["reason"] for d in dropped})
        raise UnsolvableError(
            f"only {len(kept)} usable frames after filtering (dropped: {', '.join(reasons) or 'none'}); "
            "at least 3 are needed"
        )
    out: dict = {"schema": schema_id("poseset"), "configuration": doc["configuration"]}
    for key in ("robot", "cameras", "board", "constraints"):
        if key in doc:
            out[key] = doc[key]
    if "board" in doc:
        out["object_points_m"] = board_from_dict(doc["board"]).object_points().tolist()
    out["frames"] = kept
    out["dropped"] = dropped
    out["provenance"] = provenance
    return out


def summary(doc: dict, n_in: int) -> str:
    """The kept/dropped table for stderr."""
    counts: dict[str, int] = {}
    for d in doc["dropped"]:
        counts[d["reason"]] = counts.get(d["reason"], 0) + 1
    lines = [f"kept {len(doc['frames'])} of {n_in} frames"]
    lines += [f"  dropped {n:3d} observations: {reason}" for reason, n in sorted(counts.items())]
    n_obs = [len(f["observations"]) for f in doc["frames"]]
    lines.append(f"  observations per kept frame: {min(n_obs)}-{max(n_obs)} (cameras)")
    return "\n".join(lines)
