"""`handeye simulate`: scenario document in, artefact documents and images out.

No files are touched here: the CLI reads the scenario and writes what this
returns, so a test can run the whole stage in memory.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from handeye_cli.convert import UNKNOWNS, camera_to_dict, robot_to_dict, scenario_from_dict, unknowns_to_dict
from handeye_cli.core import se3
from handeye_cli.core import simulate as sim
from handeye_cli.errors import InputError
from handeye_cli.model import Configuration, pose_to_dict, schema_id

#: Separate seeded streams, so that adding images never changes the poses.
_STREAM_POSES, _STREAM_IMAGES, _STREAM_CORNERS, _STREAM_OBJECTS = range(4)


@dataclass(frozen=True, kw_only=True, eq=False)
class SimulatedSession:
    """The simulated session with the settings needed to emit it."""

    session: sim.Session
    scenario_doc: dict
    seed: int


def run(scenario_doc: dict, *, source: str, seed: int) -> SimulatedSession:
    """Simulate the session a validated scenario document describes."""
    try:
        sc = scenario_from_dict(scenario_doc, source)
    except InputError as err:  # the board and camera checks know no file name: say which it was
        if str(err).startswith(source):
            raise
        raise InputError(f"{source}: {err}") from err
    rng = np.random.default_rng([seed, _STREAM_POSES])
    return SimulatedSession(session=sim.simulate_session(sc, rng), scenario_doc=scenario_doc, seed=seed)


def _cameras(s: SimulatedSession) -> list[dict]:
    sc = s.session.scenario
    out = []
    for k, (cam, c0_T_c) in enumerate(zip(sc.cameras, sc.cam0_T_cams, strict=True)):
        entry = s.scenario_doc["cameras"][k]
        out.append(
            camera_to_dict(
                cam,
                cam0_T_cam=None if k == 0 else c0_T_c,
                role=entry.get("role"),
                bit_depth=entry.get("bit_depth", 8),
            )
        )
    return out


def _common(s: SimulatedSession) -> dict:
    d = s.scenario_doc
    out = {
        "configuration": s.session.scenario.configuration.value,
        "robot": robot_to_dict(s.session.scenario.robot),
        "cameras": _cameras(s),
        "board": d["board"],
    }
    if "constraints" in d:
        out["constraints"] = d["constraints"]
    return out


def ground_truth_doc(s: SimulatedSession, provenance: dict) -> dict:
    """The ``ground_truth`` artefact: true X and Y, intrinsics, per-frame truth."""
    ses, sc, er = s.session, s.session.scenario, s.session.scenario.errors
    frames = []
    for f in ses.frames:
        frames.append(
            {
                "index": f.index,
                "stamp_ns": f.stamp_ns,
                "capture_ns": f.capture_ns,
                "base_T_flange": pose_to_dict(f.base_T_flange),
                "cam_T_target": {cid: pose_to_dict(T) for cid, T in sorted(f.cam_T_target.items())},
                "outlier": f.outlier,
            }
        )
    doc = {
        "schema": schema_id("ground_truth"),
        "configuration": sc.configuration.value,
        **unknowns_to_dict(sc.configuration, sc.X, sc.Y),
        "cameras": _cameras(s),
        "board": s.scenario_doc["board"],
        "robot_errors": {
            "robot_noise_mm": er.robot_noise_m * 1e3,
            "robot_noise_deg": float(np.rad2deg(er.robot_noise_rad)),
            "robot_scale": [float(v) for v in er.robot_scale],
            "robot_yaw_scale": er.robot_yaw_scale,
            "time_offset_ms": er.time_offset_s * 1e3,
            "time_jitter_ms": er.time_jitter_s * 1e3,
            "corner_noise_px": er.corner_noise_px,
        },
        "frames": frames,
    }
    if "constraints" in s.scenario_doc:
        doc["constraints"] = s.scenario_doc["constraints"]
    if len(ses.objects_yaw_rad):
        doc["objects"] = [
            {
                "object_id": f"obj{j:02d}",
                "position_in_base_m": [float(v) for v in p],
                "yaw_deg": float(np.rad2deg(y)),
            }
            for j, (p, y) in enumerate(zip(ses.objects_in_base_m, ses.objects_yaw_rad, strict=True))
        ]
    doc["provenance"] = provenance
    return doc


def robot_stream(s: SimulatedSession) -> list[tuple[int, np.ndarray]]:
    """The controller's pose stream: ``(stamp_ns, base_T_flange)``."""
    ses = s.session
    return [(int(t), T) for t, T in zip(ses.robot_stamps_ns, ses.robot_reported, strict=True)]


def image_name(camera_id: str, index: int, image_format: str) -> str:
    """File name of one image in a folder recording."""
    return f"{camera_id}_{index:04d}.{'jpg' if image_format == 'jpeg' else 'png'}"


def image_formats(s: SimulatedSession) -> dict[str, str]:
    """camera_id -> "jpeg" (8-bit) or "png" (16-bit always, or as the scenario asks)."""
    out = {}
    for entry in s.scenario_doc["cameras"]:
        default = "png" if entry.get("bit_depth", 8) == 16 else "jpeg"
        out[entry["camera_id"]] = entry.get("image_format", default)
    return out


def recording_doc(s: SimulatedSession, provenance: dict, *, channels: bool) -> dict:
    """The ``recording`` manifest; image references are MCAP channels or file names."""
    formats = image_formats(s)
    frames = []
    for f in s.session.frames:
        images = {
            cid: (f"/{cid}/image/compressed" if channels else f"images/{image_name(cid, f.index, fmt)}")
            for cid, fmt in formats.items()
        }
        frames.append({"index": f.index, "stamp_ns": f.stamp_ns, "images": images})
    doc = {
        "schema": schema_id("recording"),
        "name": s.session.scenario.name,
        **_common(s),
        "base_frame": "base",
        "flange_frame": "flange",
        "frames": frames,
    }
    if not channels:
        doc["robot_poses"] = "poses.yaml"
    doc["provenance"] = provenance
    return doc


def render_images(s: SimulatedSession) -> Iterator[tuple[int, str, str, bytes]]:
    """Render and encode every image: ``(stamp_ns, camera_id, format, bytes)``, in frame order.

    Each frame's noise comes from its own seeded stream, so frames can be
    rendered in any order (or in parallel) with the same result.
    """
    import cv2

    from handeye_cli.core.render import render_view

    sc = s.session.scenario
    rp = s.scenario_doc.get("render", {})
    quality = int(rp.get("jpeg_quality", 95))
    formats = image_formats(s)
    texture, texture_T = sc.board.render_texture(px_per_mm=8.0)
    bit_depth = {c["camera_id"]: c.get("bit_depth", 8) for c in s.scenario_doc["cameras"]}
    for f in s.session.frames:
        for k, cam in enumerate(sc.cameras):
            rng = np.random.default_rng([s.seed, _STREAM_IMAGES, f.index, k])
            img = render_view(
                cam,
                f.cam_T_target[cam.camera_id],
                sc.board,
                texture,
                texture_T,
                rng=rng,
                blur_sigma_px=float(rp.get("blur_sigma_px", 0.6)),
                noise_sigma=float(rp.get("noise_sigma", 2.0)),
                lighting=float(rp.get("lighting", 0.3)),
                background=float(rp.get("background", 0.35)),
                bit_depth=bit_depth[cam.camera_id],
            )
            if f.outlier == "bad_detection":
                img = _glare(img, cam, f.cam_T_target[cam.camera_id], sc, rng)
            fmt = formats[cam.camera_id]
            if fmt == "jpeg":
                ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])
            else:
                ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
            if not ok:  # pragma: no cover - OpenCV encoders do not fail on valid arrays
                raise RuntimeError(f"could not encode frame {f.index} of {cam.camera_id}")
            yield f.stamp_ns, cam.camera_id, fmt, buf.tobytes()


def _glare(
    img: np.ndarray, cam, cam_T_target: np.ndarray, sc: sim.Scenario, rng: np.random.Generator
) -> np.ndarray:
    """A saturated specular blob over part of the board: the detector sees a damaged board."""
    pts = cam.project(se3.apply_T(cam_T_target, sc.board.object_points()))
    centre = pts[int(rng.integers(len(pts)))]
    spread = np.ptp(pts, axis=0).max() * 0.12
    v, u = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    blob = np.exp(-((u - centre[0]) ** 2 + (v - centre[1]) ** 2) / (2 * spread**2))
    top = 65535.0 if img.dtype == np.uint16 else 255.0
    out = img.astype(float) + blob * top
    return np.clip(out, 0, top).astype(img.dtype)


def detections_doc(s: SimulatedSession, provenance: dict) -> dict:
    """Pose-level emission of a ``detections`` artefact (no images): what `detect` would write.

    The robot pose, its distance in time and whether the robot was moving come
    from the controller's stream at each image stamp, as `detect` finds them
    (with its default tolerances).
    """
    from handeye_cli.core.timematch import match_poses
    from handeye_cli.stages.detect import DetectOptions

    rng = np.random.default_rng([s.seed, _STREAM_CORNERS])
    ses = s.session
    tol = DetectOptions()
    stamps = np.array([f.stamp_ns for f in ses.frames])
    m = match_poses(stamps, ses.robot_stamps_ns, ses.robot_reported, max_dt_ns=int(tol.max_dt_ms * 1e6))
    moving = m.moving(tol.max_speed_mm_s / 1e3, np.deg2rad(tol.max_speed_deg_s))
    frames = []
    for k, f in enumerate(ses.frames):
        for cam in ses.scenario.cameras:
            obs = sim.observe_corners(ses, f, cam, rng)
            frames.append(
                {
                    "index": f.index,
                    "stamp_ns": f.stamp_ns,
                    "camera_id": cam.camera_id,
                    "status": "ok",
                    "corners_px": obs["corners_px"].tolist(),
                    "point_ids": [int(i) for i in obs["point_ids"]],
                    "cam_T_target": pose_to_dict(obs["cam_T_target"]),
                    "reproj_rms_px": obs["reproj_rms_px"],
                    "base_T_flange": pose_to_dict(m.base_T_flange[k]),
                    "robot_dt_ms": float(m.dt_ns[k] / 1e6),
                    "moving": bool(moving[k]),
                }
            )
    return {"schema": schema_id("detections"), **_common(s), "frames": frames, "provenance": provenance}


def poseset_doc(s: SimulatedSession, provenance: dict) -> dict:
    """Pose-level emission of a ``poseset`` artefact: robot pose + observations per frame."""
    rng = np.random.default_rng([s.seed, _STREAM_CORNERS])
    ses = s.session
    frames = []
    for f in ses.frames:
        P = sim.reported_pose_at(ses, f.stamp_ns)
        observations = []
        for cam in ses.scenario.cameras:
            obs = sim.observe_corners(ses, f, cam, rng)
            observations.append(
                {
                    "camera_id": cam.camera_id,
                    "cam_T_target": pose_to_dict(obs["cam_T_target"]),
                    "corners_px": obs["corners_px"].tolist(),
                    "point_ids": [int(i) for i in obs["point_ids"]],
                    "reproj_rms_px": obs["reproj_rms_px"],
                }
            )
        frames.append(
            {
                "index": f.index,
                "stamp_ns": f.stamp_ns,
                "base_T_flange": pose_to_dict(P),
                "observations": observations,
            }
        )
    common = _common(s)
    sc = ses.scenario
    reference = {k: pose_to_dict(v) for k, v in zip(UNKNOWNS[sc.configuration], (sc.X, sc.Y), strict=True)}
    return {
        "schema": schema_id("poseset"),
        "configuration": common.pop("configuration"),
        "dof": common["robot"]["dof"],
        **common,
        "object_points_m": sc.board.object_points().tolist(),
        "frames": frames,
        "reference": {**reference, "source": f"simulation ground truth (seed {s.seed})"},
        "provenance": provenance,
    }


def objects_doc(s: SimulatedSession, provenance: dict) -> dict | None:
    """Object observations by cam0 (for `grasp`), or None when the scenario has none."""
    ses = s.session
    if not len(ses.objects_yaw_rad):
        return None
    rng = np.random.default_rng([s.seed, _STREAM_OBJECTS])
    frame = ses.frames[0]
    objects = []
    for o in sim.observe_objects(ses, frame.index, rng):
        entry = {
            "object_id": o["object_id"],
            "camera_id": "cam0",
            "stamp_ns": frame.stamp_ns,
            "position_in_cam_m": [float(v) for v in o["position_in_cam_m"]],
            "axis_in_cam": [float(v) for v in o["axis_in_cam"]],
        }
        if ses.scenario.configuration is Configuration.eye_in_hand:
            entry["base_T_flange"] = pose_to_dict(sim.reported_pose_at(ses, frame.stamp_ns))
        objects.append(entry)
    return {
        "schema": schema_id("objects"),
        "configuration": ses.scenario.configuration.value,
        "cameras": _cameras(s)[:1],
        "objects": objects,
        "provenance": provenance,
    }
