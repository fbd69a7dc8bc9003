"""Pose pairs from two time-stamped streams: the robot's poses and the camera's board poses.

Each camera pose gets the robot pose SLERP-interpolated at its stamp
(:func:`handeye_cli.core.timematch.match_poses`), when a robot sample lies
within ``max_dt`` (default: the robot stream's median sample interval).
A stream at tens of hertz holds many nearly identical, correlated pairs;
a well-spread subset is kept: a pair is kept when the robot has turned by
``min_motion_deg`` or moved by ``min_motion_mm`` since the last kept one.
The defaults are ten times the camera stream's own frame-to-frame noise
(1-sigma from the second differences of its rotation vectors and
translations, by the median absolute deviation), so that each step between
kept pairs is signal, not noise. Every kept pair carries its camera stamp and
its index in the camera stream.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3
from handeye_cli.errors import InputError

#: Kept pairs are at least this many times the camera's frame-to-frame noise apart.
MOTION_OVER_NOISE = 10.0
_MAD_TO_SIGMA = 1.4826
# the second difference of white noise has variance 6 sigma^2
_SECOND_DIFF_TO_SIGMA = 1.0 / np.sqrt(6.0)


@dataclass(frozen=True, kw_only=True)
class StreamOptions:
    """How two streams are paired; None: from the data."""

    every: int | None = None
    min_motion_deg: float | None = None
    min_motion_mm: float | None = None
    max_dt_ms: float | None = None
    time_offset_ms: float = 0.0


def camera_noise(cam_T_target: np.ndarray) -> tuple[float, float]:
    """Frame-to-frame 1-sigma of a camera pose stream: rotation (deg) and translation (mm), robust."""
    if len(cam_T_target) < 4:
        return 0.0, 0.0
    R = cam_T_target[:, :3, :3]
    w = se3.rotvec_from_matrix(np.einsum("nji,njk->nik", R[:-1], R[1:]))
    d_rot = np.diff(w, axis=0)  # difference of consecutive steps, body frame (small steps)
    t = cam_T_target[:, :3, 3]
    d_t = t[2:] - 2 * t[1:-1] + t[:-2]

    def sigma(d: np.ndarray) -> float:
        med = np.median(d, axis=0)
        return float(np.mean(_MAD_TO_SIGMA * np.median(np.abs(d - med), axis=0)) * _SECOND_DIFF_TO_SIGMA)

    return float(np.degrees(sigma(d_rot))), 1e3 * sigma(d_t)


def spread_subset(base_T_flange: np.ndarray, min_deg: float, min_mm: float) -> np.ndarray:
    """Indices kept greedily: each at least ``min_deg`` or ``min_mm`` of flange motion from the last kept."""
    R, t = base_T_flange[:, :3, :3], base_T_flange[:, :3, 3]
    keep = [0]
    for j in range(1, len(base_T_flange)):
        last = keep[-1]
        # the angle from the trace: to ~1e-8 rad near zero, ample for a threshold
        cos = 0.5 * (float(np.sum(R[last] * R[j])) - 1.0)
        rot = float(np.degrees(np.arccos(min(1.0, max(-1.0, cos)))))
        trans = float(1e3 * np.linalg.norm(t[last] - t[j]))
        if rot >= min_deg or trans >= min_mm:
            keep.append(j)
    return np.asarray(keep, dtype=int)


def pair_streams(
    robot_stamps_ns: np.ndarray,
    base_T_flange: np.ndarray,
    camera_stamps_ns: np.ndarray,
    cam_T_target: np.ndarray,
    options: StreamOptions,
    *,
    source: str,
) -> tuple[np.ndarray, np.ndarray, list[str], list[tuple[int, str]]]:
    """The camera frames kept and the robot pose at each (metres, already converted).

    Returns
    -------
    indices : ndarray, shape (K,)
        Camera stream indices of the kept pairs.
    base_T_flange : ndarray, shape (K, 4, 4)
        The robot pose interpolated at each kept camera stamp.
    notes : list of str
        The pairing and the subset in words, with the defaults' numbers.
    unmatched : list of (int, str)
        Camera frames with no robot sample near their stamp, and why.
    """
    from handeye_cli.core.timematch import match_poses

    if options.every is not None and options.every < 1:
        raise InputError(f"{source}: --every {options.every}: expected 1 or more")
    interval_ns = float(np.median(np.diff(robot_stamps_ns)))
    if options.max_dt_ms is None:
        max_dt_ns = int(round(interval_ns))
        dt_note = f"the robot stream's median interval, {interval_ns / 1e6:.1f} ms"
    else:
        max_dt_ns = int(round(options.max_dt_ms * 1e6))
        dt_note = "--max-dt-ms"
    m = match_poses(
        camera_stamps_ns,
        robot_stamps_ns,
        base_T_flange,
        max_dt_ns=max_dt_ns,
        offset_ns=int(round(options.time_offset_ms * 1e6)),
    )
    ok = np.flatnonzero(m.ok)
    if len(ok) < 3:
        raise InputError(
            f"{source}: only {len(ok)} camera stamps have a robot sample within {max_dt_ns / 1e6:.1f} ms; "
            "do the streams overlap in time (--time-offset-ms, --max-dt-ms)?"
        )
    notes = [
        f"{len(ok)} of {len(camera_stamps_ns)} camera poses paired with the robot pose SLERP-interpolated at "
        f"their stamp (a robot sample within {max_dt_ns / 1e6:.1f} ms: {dt_note}; "
        f"time offset {options.time_offset_ms:g} ms)"
    ]
    every = options.every or 1
    candidates = ok[::every]
    sigma_deg, sigma_mm = camera_noise(cam_T_target[ok])
    min_deg, min_mm = options.min_motion_deg, options.min_motion_mm
    if options.every is not None:
        min_deg = 0.0 if min_deg is None else min_deg
        min_mm = 0.0 if min_mm is None else min_mm
    derived = []
    if min_deg is None:
        min_deg = MOTION_OVER_NOISE * sigma_deg
        derived.append(f"{min_deg:.2f} deg")
    if min_mm is None:
        min_mm = MOTION_OVER_NOISE * sigma_mm
        derived.append(f"{min_mm:.2f} mm")
    kept = candidates[spread_subset(m.base_T_flange[candidates], min_deg, min_mm)]
    how = f"every {every}, then " if every > 1 else ""
    why = (
        f" ({' and '.join(derived)}: {MOTION_OVER_NOISE:g}x the camera stream's frame-to-frame noise, "
        f"{sigma_deg:.3f} deg / {sigma_mm:.3f} mm 1-sigma)"
        if derived
        else ""
    )
    if min_deg > 0 or min_mm > 0:
        notes.append(
            f"kept {len(kept)} well-spread pairs: {how}a robot turn of {min_deg:.2f} deg or move of "
            f"{min_mm:.2f} mm since the last kept{why}; --every, --min-motion-deg, --min-motion-mm to change"
        )
    else:
        notes.append(
            f"kept {len(kept)} pairs: every {every}; --every, --min-motion-deg, --min-motion-mm to change"
        )
    t = np.asarray(camera_stamps_ns, dtype=np.int64) - int(round(options.time_offset_ms * 1e6))
    inside = (t >= robot_stamps_ns[0]) & (t <= robot_stamps_ns[-1])
    unmatched = [
        (
            int(i),
            "camera stamp outside the robot stream"
            if not inside[i]
            else f"no robot sample within {max_dt_ns / 1e6:.1f} ms of the stamp (a gap in the robot stream)",
        )
        for i in np.flatnonzero(~m.ok)
    ]
    return kept, m.base_T_flange[kept], notes, unmatched


def poseset_from_streams(data: bytes, source: str, provenance: dict, configuration, options, log) -> dict:
    """The pose set of a robot stream (``data``) and the camera stream ``options.camera_poses``."""
    from handeye_cli.io import pairs_formats as fmt
    from handeye_cli.io.artefact import read_bytes
    from handeye_cli.io.posepairs import build_poseset, convert_sides

    if options.camera_poses is None:
        raise InputError(
            f"{source}: a single time-stamped pose stream; pass the camera's with --camera-poses CAMERA.csv "
            "(and --camera-poses-are cam_T_target or target_T_cam)"
        )
    cam_source = str(options.camera_poses)
    t_rob, robot = fmt.read_pose_stream(data, source)
    t_cam, camera = fmt.read_pose_stream(read_bytes(options.camera_poses), cam_source)
    # units and directions per stream (the robot's from --length-unit, the camera's too unless given)
    rob = fmt.RawPairs(kind=fmt.POSE_STREAM, robot=robot, camera=camera, camera_is=None)
    P_all, _, C_all, _, notes = convert_sides(rob, options, f"{source} + {cam_source}")
    stream = StreamOptions(
        every=options.every,
        min_motion_deg=options.min_motion_deg,
        min_motion_mm=options.min_motion_mm,
        max_dt_ms=options.max_dt_ms,
        time_offset_ms=options.time_offset_ms or 0.0,
    )
    kept, P, more, unmatched = pair_streams(t_rob, P_all, t_cam, C_all, stream, source=source)
    dropped = [
        {"index": int(i), "camera_id": "cam0", "reason": "no_robot_pose", "detail": detail}
        for i, detail in unmatched
    ]
    raw = fmt.RawPairs(
        kind=f"{fmt.POSE_STREAM}, robot {len(t_rob)} poses, camera {len(t_cam)} poses ({cam_source})",
        robot=P,
        camera=C_all[kept],
        stamps_ns=[int(t) for t in t_cam[kept]],
        indices=[int(i) for i in kept],
        extra={"dropped": dropped} if dropped else {},
        notes=more,
    )
    return build_poseset(raw, P, None, C_all[kept], None, notes, source, provenance, configuration, log)
