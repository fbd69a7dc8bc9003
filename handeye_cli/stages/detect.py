"""`handeye detect`: recording in, detections document out.

Frames are detected in a process pool in a bounded window (so memory stays
bounded whatever the recording's size) and come back in recording order, so
the output does not depend on the number of processes.
"""

from __future__ import annotations

import multiprocessing
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from handeye_cli.convert import camera_to_dict
from handeye_cli.core.board import BoardSpec
from handeye_cli.core.camera import CameraModel
from handeye_cli.core.timematch import estimate_time_offset, match_poses
from handeye_cli.errors import InputError, UnsolvableError
from handeye_cli.io.views import Detections
from handeye_cli.model import pose_to_dict, schema_id


@dataclass(frozen=True, kw_only=True)
class DetectOptions:
    """Tolerances, in the units of the command line's options."""

    max_dt_ms: float = 10.0  # nearest robot sample to an image stamp
    max_speed_mm_s: float = 2.0  # faster: taken while moving
    max_speed_deg_s: float = 0.5
    time_offset_ms: float | None = 0.0  # camera minus robot clock; None: estimate it
    offset_search_ms: float = 200.0
    sync_tol_ms: float = 5.0  # images of different cameras this close share a frame index
    jobs: int = 1
    detector_config: object = None  # core.markers.DetectorConfig (--detector-config), None: defaults


@dataclass(frozen=True, kw_only=True, eq=False)
class _Task:
    stamp_ns: int
    camera_id: str
    frame: Any  # the reader's image frame (io/readers/frames.py ImageFrame): decoded in the worker


def _detect_task(task: _Task, board: BoardSpec, camera: CameraModel, config=None) -> dict:
    """Decode and detect one image (runs in a worker process)."""
    from handeye_cli.core.detect import detect_board

    try:
        img = task.frame.decode()
    except InputError as err:
        return {"status": "failed", "reason": "decode_failed", "detail": str(err)}
    if img.shape[:2] != (camera.height_px, camera.width_px):
        return {
            "status": "failed",
            "reason": "wrong_image_size",
            "detail": f"{img.shape[1]}x{img.shape[0]} px, camera info says {camera.width_px}x{camera.height_px}",
        }
    # the colour image, not its grey: the marker detectors remove coloured overlays by their colour
    det = detect_board(img, board, camera, config)
    out: dict = {"status": "ok" if det.ok else "failed"}
    if det.finder is not None:
        out["finder"] = det.finder
    if not det.ok:
        out["reason"] = det.reason
        if det.detail:
            out["detail"] = det.detail
        return out
    if det.half_turn_ambiguous:
        out["corner_order"] = "detected"  # one of two readings; _resolve_half_turn decides
    assert det.cam_T_target is not None and det.cov_cam_T_target is not None  # ok: a pose
    out["corners_px"] = det.corners_px.tolist()
    out["point_ids"] = [int(i) for i in det.point_ids]
    out["cam_T_target"] = pose_to_dict(det.cam_T_target)
    out["reproj_rms_px"] = float(det.reproj_rms_px or 0.0)
    out["cov_cam_T_target"] = det.cov_cam_T_target.tolist()
    return out


def _ordered(executor: Executor | None, fn: Callable, items: Iterable, window: int) -> Iterator:
    """``map`` with at most ``window`` items in flight, results in input order."""
    if executor is None:
        yield from map(fn, items)
        return
    pending: deque[Future] = deque()
    for item in items:
        pending.append(executor.submit(fn, item))
        if len(pending) >= window:
            yield pending.popleft().result()
    while pending:
        yield pending.popleft().result()


def _one_thread() -> None:
    """Worker start-up: the pool supplies the parallelism, so OpenCV's own threads would only contend."""
    import cv2

    cv2.setNumThreads(1)


class _Bound:
    """A picklable ``task -> result`` with the board and cameras bound."""

    def __init__(self, board: BoardSpec, cameras: dict[str, CameraModel], config=None):
        self.board, self.cameras, self.config = board, cameras, config

    def __call__(self, task: _Task) -> dict:
        return _detect_task(task, self.board, self.cameras[task.camera_id], self.config)


#: Modules the workers' fork server imports once, before it forks any worker: each worker then
#: starts with OpenCV and the detectors loaded instead of importing them on its first task.
_WORKER_PRELOAD = ("cv2", "handeye_cli.core.detect", "handeye_cli.stages.detect")


def _pool(jobs: int) -> ProcessPoolExecutor:
    """``jobs`` worker processes forked from a fork server that has preloaded ``_WORKER_PRELOAD``.

    Forkserver, not fork: forking a process whose OpenCV or BLAS threads hold a lock deadlocks.
    Without the preload every worker imported numpy, OpenCV and the package on its own (~0.5 CPU s
    each); with it the server does once, while the main process reads the first frames.
    """
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(list(_WORKER_PRELOAD))  # no effect once the server runs
    return ProcessPoolExecutor(jobs, mp_context=context, initializer=_one_thread)


class _Points(NamedTuple):
    """A frame entry's points, for ``triangulate_board`` (``pnp.PointSet``)."""

    corners_px: np.ndarray
    point_ids: np.ndarray


def _frame_indices(stamps_ns: list[int], tol_ns: int) -> list[int]:
    """Images closer than ``tol_ns`` to the first of a group share its frame index."""
    out, index, start = [], -1, None
    for t in stamps_ns:
        if start is None or t - start > tol_ns:
            index, start = index + 1, t
        out.append(index)
    return out


def run(
    recording,
    board: BoardSpec,
    *,
    options: DetectOptions,
    provenance: dict,
    configuration: str,
    constraints: dict | None = None,
    known_cameras: list[dict] | None = None,
    robot: dict | None = None,
    progress: Callable[[int], None] | None = None,
) -> Detections:
    """Detect the board in every image and pair it with the robot pose at its stamp.

    Returns
    -------
    Detections
        The detections artefact's view (``to_dict()`` to write it), named after the recording.

    Raises
    ------
    UnsolvableError
        When no image holds the board with a robot pose (nothing to calibrate from).
    """
    cameras: dict[str, CameraModel] = dict(recording.cameras)
    tasks = (_Task(stamp_ns=f.stamp_ns, camera_id=f.camera_id, frame=f) for f in recording.image_frames())
    bound = _Bound(board, cameras, options.detector_config)
    stamps, cam_ids, results, sources = [], [], [], []
    not_found: list[_Task] = []
    executor = None
    poses_future: Future | None = None
    if options.jobs > 1:
        executor = _pool(options.jobs)
        # The robot poses are read while the workers detect (the main process mostly waits for
        # them); each read opens the recording's files on its own. On 200 simulated 1280x960
        # images with 50 Hz poses (bench/bench_detect.py): 0.6-0.9 CPU s of reading 18,000 poses
        # through the chunk index (mcap_index.py; 2-8 s through mcap's reader) against ~5 s of
        # decoding and detecting.
        reader = ThreadPoolExecutor(1)
        poses_future = reader.submit(recording.robot_poses)
        reader.shutdown(wait=False)  # the submitted read still runs to its end
    try:
        for task, result in zip_tasks(tasks, executor, bound, window=2 * max(options.jobs, 1)):
            stamps.append(task.stamp_ns)
            cam_ids.append(task.camera_id)
            results.append(result)
            sources.append(recording.frame_source(task.frame))
            if result.get("reason") == "board_not_found" and len(not_found) < 3:
                not_found.append(task)  # decoded again for the message, if no image has the board
            if progress:
                progress(1)
    finally:
        if executor is not None:
            executor.shutdown()
    if not results:
        raise InputError(f"{recording.source}: the recording holds no images")

    robot_t, robot_P = recording.robot_poses() if poses_future is None else poses_future.result()
    timing_known = getattr(recording, "timing_known", True)
    if not timing_known and options.time_offset_ms is None:
        raise InputError(
            f"{recording.source}: the recording has no time stamps (frames pair with poses by name or "
            "order), so no clock offset can be estimated; drop --estimate-time-offset"
        )
    offset_ns = _offset(options, stamps, cam_ids, results, robot_t, robot_P)
    matched = match_poses(
        np.asarray(stamps), robot_t, robot_P, max_dt_ns=int(options.max_dt_ms * 1e6), offset_ns=offset_ns
    )
    moving = matched.moving(options.max_speed_mm_s / 1e3, np.deg2rad(options.max_speed_deg_s))
    # invented stamps say nothing of the robot's motion: static, timing unknown (never "moving")
    moving = moving & timing_known
    frames = _entries(stamps, cam_ids, results, sources, matched, moving, timing_known, options)
    if board.half_turn_symmetric:
        _resolve_half_turn(frames, board, configuration)
    _add_stereo(frames, cameras, known_cameras or [], board, recording.source)
    if not any(f["status"] == "ok" for f in frames):
        reasons = sorted({f.get("reason", "") for f in frames})
        found = _found_instead(not_found, board) if not any(r["status"] == "ok" for r in results) else None
        raise UnsolvableError(
            f"{recording.source}: no image has both the board and a robot pose (reasons: {', '.join(reasons)})"
            + (f"; found instead: {found}" if found else "")
        )
    doc: dict[str, Any] = {
        "schema": schema_id("detections"),
        "configuration": configuration,
        **({"robot": robot} if robot else {}),
        "cameras": _camera_entries(cameras, known_cameras or []),
        "board": board.to_dict(),
    }
    if constraints:
        doc["constraints"] = constraints
    doc["time_offset_ms"] = offset_ns / 1e6
    doc["frames"] = frames
    doc["provenance"] = provenance
    return Detections.from_doc(doc, recording.source)


def _entries(stamps, cam_ids, results, sources, matched, moving, timing_known: bool, options) -> list[dict]:
    """The detections' frame entries: each result with its frame index, robot pose and motion flags."""
    indices = _frame_indices(stamps, int(options.sync_tol_ms * 1e6))
    frames = []
    for k, (t, cid, res) in enumerate(zip(stamps, cam_ids, results, strict=True)):
        entry: dict = {"index": indices[k], "stamp_ns": int(t), "camera_id": cid, **res}
        entry["robot_dt_ms"] = float(min(matched.dt_ns[k], 10**15) / 1e6)
        entry["moving"] = bool(moving[k])
        if not timing_known:
            entry["timing"] = "unknown"
        entry["source"] = sources[k]
        if matched.ok[k]:
            entry["base_T_flange"] = pose_to_dict(matched.base_T_flange[k])
        elif entry["status"] == "ok":
            # never paired with the wrong pose: no robot sample within tolerance
            entry["status"], entry["reason"] = "failed", "no_robot_pose"
            entry["detail"] = (
                f"nearest robot pose {matched.dt_ns[k] / 1e6:.1f} ms away (--max-dt-ms {options.max_dt_ms})"
            )
            entry.pop("cam_T_target", None)
        frames.append(entry)
    return frames


def _found_instead(tasks: list[_Task], board: BoardSpec) -> str | None:
    """What a few of the images hold instead of the spec's board (core/board_search.py), or None."""
    from handeye_cli.core.board_search import describe_found

    images = []
    for task in tasks:
        try:
            images.append(task.frame.decode())
        except InputError:
            continue
    return describe_found(images, board)


def _resolve_half_turn(frames: list[dict], board: BoardSpec, configuration: str) -> None:
    """A half-turn-symmetric board: each frame's reading from the robot's motion (core/symmetry.py).

    Per camera, over its frames with the board and a robot pose; sets
    ``corner_order`` to ``detected`` or ``rotated`` (pose, ids and covariance
    turned), or fails the frame with ``ambiguous_orientation`` where the
    motion cannot decide (with the reason in ``detail``).
    """
    from handeye_cli.core.pnp import Detection
    from handeye_cli.core.symmetry import half_turned, resolve_half_turn
    from handeye_cli.model import pose_from_dict

    for cid in sorted({f["camera_id"] for f in frames}):
        ok = [f for f in frames if f["camera_id"] == cid and f["status"] == "ok"]
        C = np.array([pose_from_dict(f["cam_T_target"], "cam_T_target") for f in ok]).reshape(-1, 4, 4)
        P = np.array([pose_from_dict(f["base_T_flange"], "base_T_flange") for f in ok]).reshape(-1, 4, 4)
        res = resolve_half_turn(C, P, configuration)
        for f, rotate, decided in zip(ok, res.rotate, res.decided, strict=True):
            if not decided:
                f.update(status="failed", reason="ambiguous_orientation", corner_order="undetermined")
                f["detail"] = f"half-turn-symmetric board: {res.detail}"
                for key in ("cam_T_target", "cov_cam_T_target", "corners_px", "point_ids", "reproj_rms_px"):
                    f.pop(key, None)
                continue
            f["corner_order"] = "rotated" if rotate else "detected"
            if not rotate:
                continue
            det = half_turned(
                Detection(
                    ok=True,
                    reason=None,
                    corners_px=np.asarray(f["corners_px"]),
                    point_ids=np.asarray(f["point_ids"]),
                    cam_T_target=pose_from_dict(f["cam_T_target"], "cam_T_target"),
                    reproj_rms_px=f["reproj_rms_px"],
                    cov_cam_T_target=np.asarray(f["cov_cam_T_target"]),
                ),
                board,
            )
            assert det.cam_T_target is not None and det.cov_cam_T_target is not None  # turned, still ok
            f["corners_px"] = det.corners_px.tolist()
            f["point_ids"] = [int(i) for i in det.point_ids]
            f["cam_T_target"] = pose_to_dict(det.cam_T_target)
            f["cov_cam_T_target"] = det.cov_cam_T_target.tolist()


def _add_stereo(
    frames: list[dict], cameras: dict[str, CameraModel], known: list[dict], board: BoardSpec, source: str
) -> None:
    """The binocular measurement (the lychee paper's): cam0's board pose from corners triangulated with cam1.

    Added to cam0's entry of every frame where both cameras found the board,
    when the rig transform ``cam0_T_cam1`` is known from the recording.
    """
    from handeye_cli.core.pnp import triangulate_board
    from handeye_cli.io.views import Rig

    cam0_T_cam1 = Rig.from_cameras(known, source).pose("cam1")
    if cam0_T_cam1 is None or "cam0" not in cameras or "cam1" not in cameras:
        return
    by_frame: dict[int, dict[str, dict]] = {}
    for f in frames:
        if f["status"] == "ok":
            by_frame.setdefault(f["index"], {})[f["camera_id"]] = f
    for pair in by_frame.values():
        if "cam0" not in pair or "cam1" not in pair:
            continue
        d0, d1 = (
            _Points(np.asarray(pair[c]["corners_px"]), np.asarray(pair[c]["point_ids"]))
            for c in ("cam0", "cam1")
        )
        try:
            T, rms_m = triangulate_board(d0, d1, cameras["cam0"], cameras["cam1"], cam0_T_cam1, board)
        except UnsolvableError as err:
            pair["cam0"]["stereo"] = {"status": "failed", "detail": str(err)}
            continue
        pair["cam0"]["stereo"] = {
            "status": "ok",
            "cam0_T_target": pose_to_dict(T),
            "rms_mm": float(rms_m * 1e3),
        }


def board_and_configuration(
    manifest: dict, source: str, board: BoardSpec | None, configuration: str | None
) -> tuple[BoardSpec, str]:
    """The board and configuration of a run: the ones given, else the recording manifest's.

    Raises
    ------
    InputError
        Naming ``source`` when neither is given nor in the manifest (before the recording is opened).
    """
    if board is None:
        if "board" not in manifest:
            raise InputError(f"{source}: the recording does not describe its board; pass --board board.yaml")
        from handeye_cli.convert import board_from_dict

        board = board_from_dict(manifest["board"])
    configuration = configuration or manifest.get("configuration")
    if configuration is None:
        raise InputError(
            f"{source}: the recording does not say eye_in_hand or eye_to_hand; pass --configuration"
        )
    return board, configuration


def known_cameras(manifest: dict, rig: dict | None, rig_file_wins: bool) -> list[dict]:
    """The manifest's camera entries, else the reader's rig (``camera_id -> cam0_T_cam``, a Kalibr camchain's).

    With ``rig_file_wins`` (an ``--intrinsics`` file was given), the rig's transforms replace the
    manifest's and its other cameras are added.
    """
    entries = [{"camera_id": cid, "cam0_T_cam": pose_to_dict(T)} for cid, T in sorted((rig or {}).items())]
    known = manifest.get("cameras") or entries
    if rig_file_wins and rig:
        by_id = {e["camera_id"]: e for e in entries}
        known = [{**c, **by_id.pop(c["camera_id"], {})} for c in known] + list(by_id.values())
    return known


def _camera_entries(cameras: dict[str, CameraModel], known: list[dict]) -> list[dict]:
    """The reader's intrinsics, with what the recording's manifest adds (rig transform, role, bit depth)."""
    extra = {c["camera_id"]: c for c in known}
    out = []
    for cid in sorted(cameras):
        more = extra.get(cid, {})
        T = more.get("cam0_T_cam")
        entry = camera_to_dict(cameras[cid], role=more.get("role"), bit_depth=more.get("bit_depth"))
        if T is not None:
            entry["cam0_T_cam"] = T
        out.append(entry)
    return out


def zip_tasks(tasks: Iterable[_Task], executor, fn, window: int) -> Iterator[tuple[_Task, dict]]:
    """Pairs of (task, result) in order; the tasks are consumed lazily."""
    buffered: deque[_Task] = deque()

    def remember() -> Iterator[_Task]:
        for t in tasks:
            buffered.append(t)
            yield t

    for result in _ordered(executor, fn, remember(), window):
        yield buffered.popleft(), result


def _offset(options: DetectOptions, stamps, cam_ids, results, robot_t, robot_P) -> int:
    if options.time_offset_ms is not None:
        return int(round(options.time_offset_ms * 1e6))
    from handeye_cli.model import pose_from_dict

    ref = sorted({c for c in cam_ids})[0]
    keep = [
        k for k, (c, r) in enumerate(zip(cam_ids, results, strict=True)) if c == ref and r["status"] == "ok"
    ]
    if len(keep) < 3:
        raise UnsolvableError("cannot estimate the time offset: fewer than 3 images with the board")
    C = np.stack([pose_from_dict(results[k]["cam_T_target"], "cam_T_target") for k in keep])
    search = int(options.offset_search_ms * 1e6)
    offset, _, _ = estimate_time_offset(
        np.asarray([stamps[k] for k in keep]),
        C,
        robot_t,
        robot_P,
        search_ns=search,
        step_ns=max(search // 50, 1),
    )
    return offset


def summary(detections: Detections) -> str:
    """Per camera: images, detected, why the others failed, reprojection RMS."""
    doc = detections.raw
    lines = []
    for cid in detections.rig.camera_ids:
        frames = [f for f in doc["frames"] if f["camera_id"] == cid]
        ok = [f for f in frames if f["status"] == "ok"]
        reasons: dict[str, int] = {}
        for f in frames:
            if f["status"] != "ok":
                reasons[f["reason"]] = reasons.get(f["reason"], 0) + 1
        moving = sum(f["moving"] for f in ok)
        rms = np.sqrt(np.mean([f["reproj_rms_px"] ** 2 for f in ok])) if ok else float("nan")
        failed = ", ".join(f"{n} {r}" for r, n in sorted(reasons.items())) or "none failed"
        motion = f"{moving} taken while moving"
        if any(f.get("timing") == "unknown" for f in frames):
            motion = "no time stamps: static, timing unknown"
        lines.append(
            f"{cid}: {len(ok)}/{len(frames)} images with the board and a robot pose ({failed}); "
            f"reprojection RMS {rms:.3f} px; {motion}"
        )
    lines.append(f"time offset camera - robot: {doc['time_offset_ms']:.1f} ms")
    return "\n".join(lines)
