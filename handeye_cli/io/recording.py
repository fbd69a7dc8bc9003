"""Recordings written by ``handeye simulate``: a Foxglove MCAP, or a folder of images and YAML.

MCAP layout (every channel JSON with a JSON Schema, so Foxglove shows it as is):

* ``/handeye/recording``: the manifest (schema ``handeye.recording.v<N>``), one message;
* ``/<camera_id>/calibration``: ``foxglove.CameraCalibration``, one message per camera;
* ``/<camera_id>/image/compressed``: ``foxglove.CompressedImage``, JPEG or PNG, base64 in JSON;
* ``/robot/pose``: ``foxglove.PoseInFrame``, ``base_T_flange`` per robot pose;
* ``/tf``: ``foxglove.FrameTransform``, the same poses as base -> flange.

Images are in frame ``<camera_id>_optical``. Stamps are the messages'
``timestamp`` (log time equals it); the manifest and the calibrations sit at
the first stamp. Chunks are zstd-compressed: zstd takes back the third that
base64 adds to JPEG and PNG data (a 375 kB JPEG is 500 kB in base64 and 374 kB
after zstd), which matters for the 20 MB sample-data budget; zstd is also what
ROS 2 bags use, so every MCAP reader handles it.

Folder layout::

    recording.yaml      the manifest; its frames name each image file and give its stamp
    cameras.yaml        {cameras: [camera, ...]}
    poses.yaml          {base_frame, flange_frame, poses: [{stamp_ns, base_T_flange}, ...]}
    images/<camera_id>_<index:04d>.<jpg|png>     index counts each camera's images from 0

A camera is an entry of the manifest's ``cameras`` (``schemas/common.v1.json``
``camera``): ``camera_id``, ``width_px``, ``height_px``, ``K`` (3x3, px),
``distortion_model`` (``none``, ``plumb_bob``, ``rational_polynomial``,
``equidistant``) and ``dist``. On ``/<camera_id>/calibration`` it becomes a
``foxglove.CameraCalibration`` with Foxglove's model names: ``equidistant`` is
``kannala_brandt`` (the same OpenCV fisheye model) and ``none`` is
``plumb_bob`` with zero coefficients (the same camera), ``R`` the identity and
``P = [K | 0]`` (no rectification).
"""

from __future__ import annotations

import json
import operator
import os
import re
import secrets
import shutil
import struct
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from handeye_cli import model
from handeye_cli.errors import InputError
from handeye_cli.io import artefact, recording_mcap, yaml_codec
from handeye_cli.io import schema as schema_mod
from handeye_cli.io.recording_mcap import (  # noqa: F401  (re-exported: the MCAP layout's names)
    CAMERA_CALIBRATION_SCHEMA,
    CHUNK_SIZE,
    COMPRESSED_IMAGE_SCHEMA,
    COMPRESSION,
    FOXGLOVE_DISTORTION,
    MANIFEST_TOPIC,
    POSE_IN_FRAME_SCHEMA,
    ROBOT_POSE_TOPIC,
    calibration_topic,
    image_topic,
    optical_frame,
)

#: Files and folders of a recording folder; anything else in a target folder stops a rewrite.
FOLDER_ENTRIES = ("cameras.yaml", "images", "poses.yaml", "recording.yaml")

#: Image format -> (leading bytes of such a file, file suffix in a folder).
IMAGE_FORMATS = {"jpeg": (b"\xff\xd8\xff", "jpg"), "png": (b"\x89PNG\r\n\x1a\n", "png")}

_CAMERA_ID = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class _Recording:
    manifest: dict
    cameras: list[dict]  # as given
    calibrations: list[dict]  # foxglove.CameraCalibration fields per camera, without stamp and frame
    images: list[tuple[int, str, str, bytes]]
    poses: list[tuple[int, dict]]  # stamp_ns, base_T_flange as {translation_m, quat_xyzw}
    base_frame: str
    flange_frame: str


def _stamp(value: Any, where: str) -> int:
    try:
        stamp = operator.index(value)  # ints and numpy ints; never a float rounded quietly
    except TypeError as err:
        raise InputError(f"{where}: stamp_ns must be an integer (ns), got {value!r}") from err
    if stamp < 0:
        raise InputError(f"{where}: stamp_ns must not be negative, got {stamp}")
    return stamp


def _numbers(value: object, size: int, where: str) -> list[float]:
    try:
        flat = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError) as err:
        raise InputError(f"{where}: expected numbers ({err})") from err
    if size and flat.size != size:
        raise InputError(f"{where}: expected {size} numbers (row-major), got {flat.size}")
    if not np.all(np.isfinite(flat)):
        raise InputError(f"{where}: non-finite number")
    return [float(v) for v in flat]


def _camera(camera: dict, where: str) -> dict:
    """Check the fields the calibration channel needs; return ``foxglove.CameraCalibration`` fields."""
    required = ("camera_id", "width_px", "height_px", "K", "distortion_model")
    missing = [key for key in required if key not in camera]
    if missing:
        raise InputError(f"{where}: missing {', '.join(missing)}")
    camera_id = camera["camera_id"]
    if not isinstance(camera_id, str) or not _CAMERA_ID.match(camera_id):
        raise InputError(f"{where}.camera_id: expected a name like 'cam0', got {camera_id!r}")
    size = {}
    for key in ("width_px", "height_px"):
        try:
            size[key] = operator.index(camera[key])
        except TypeError as err:
            raise InputError(f"{where}.{key}: expected an integer, got {camera[key]!r}") from err
        if size[key] <= 0:
            raise InputError(f"{where}.{key}: expected a positive size, got {size[key]}")
    model_name = camera["distortion_model"]
    if model_name not in FOXGLOVE_DISTORTION:
        raise InputError(
            f"{where}.distortion_model: {model_name!r} is not one of {', '.join(FOXGLOVE_DISTORTION)}"
        )
    K = _numbers(camera["K"], 9, f"{where}.K")
    dist = _numbers(camera.get("dist", []), 0, f"{where}.dist")
    return {
        "width": size["width_px"],
        "height": size["height_px"],
        "distortion_model": FOXGLOVE_DISTORTION[model_name],
        "D": [0.0] * 5 if model_name == "none" else dist,
        "K": K,
        "R": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "P": K[0:3] + [0.0] + K[3:6] + [0.0] + K[6:9] + [0.0],
    }


def _prepare(
    manifest: dict,
    cameras: list[dict],
    images: Iterable[tuple[int, str, str, bytes]],
    robot_poses: list[tuple[int, np.ndarray]],
    base_frame: str,
    flange_frame: str,
) -> _Recording:
    kind, _ = schema_mod.parse_schema_id(manifest.get("schema"), "manifest")
    if kind != "recording":
        raise InputError(f"manifest: expected a recording artefact, got {kind}")
    calibrations = [_camera(camera, f"cameras[{i}]") for i, camera in enumerate(cameras)]
    ids = [camera["camera_id"] for camera in cameras]
    if len(set(ids)) != len(ids):
        raise InputError(f"cameras: camera ids must be unique, got {', '.join(ids)}")
    checked_images = []
    for i, (stamp, camera_id, fmt, data) in enumerate(images):
        where = f"images[{i}]"
        if camera_id not in ids:
            raise InputError(f"{where}: camera {camera_id!r} is not among the cameras ({', '.join(ids)})")
        if fmt not in IMAGE_FORMATS:
            raise InputError(f"{where}: format {fmt!r} is not one of {', '.join(IMAGE_FORMATS)}")
        payload = bytes(data)
        if not payload.startswith(IMAGE_FORMATS[fmt][0]):
            raise InputError(f"{where}: data does not look like {fmt} (wrong leading bytes)")
        checked_images.append((_stamp(stamp, where), camera_id, fmt, payload))
    poses = []
    for i, (stamp, base_T_flange) in enumerate(robot_poses):
        where = f"robot_poses[{i}]"
        T = model.pose_from_dict(np.asarray(base_T_flange), where)
        poses.append((_stamp(stamp, where), model.pose_to_dict(T)))
    return _Recording(manifest, list(cameras), calibrations, checked_images, poses, base_frame, flange_frame)


def write_recording_mcap(
    path: str | os.PathLike[str],
    *,
    manifest: dict,
    cameras: list[dict],
    images: Iterable[tuple[int, str, str, bytes]],
    robot_poses: list[tuple[int, np.ndarray]],
    base_frame: str = "base",
    flange_frame: str = "flange",
    manifest_schema: dict | None = None,
) -> None:
    """Write a recording as one MCAP file that Foxglove can play, atomically.

    Parameters
    ----------
    path : str or PathLike
        Target ``.mcap`` file; its directory must exist.
    manifest : dict
        The ``handeye/recording/<N>`` artefact describing the session (validate it first).
    cameras : list of dict
        One camera dict per camera (module docstring); ``K`` may be 3x3 or 9 numbers.
    images : iterable of (int, str, str, bytes)
        ``(stamp_ns, camera_id, format, data)`` with format ``"jpeg"`` or ``"png"``
        and the encoded file as data; stamps in integer nanoseconds.
    robot_poses : list of (int, ndarray, shape (4, 4))
        ``(stamp_ns, base_T_flange)``, flange in base, metres.
    base_frame, flange_frame : str
        Frame ids of the robot base and flange on ``/robot/pose`` and ``/tf``.
    manifest_schema : dict, optional
        JSON Schema of the manifest channel; the package's schema for the manifest's
        version by default.

    Raises
    ------
    InputError
        On an inconsistent input (unknown camera, bad format, negative stamp,
        non-rigid pose) or a target that cannot be written.
    """
    rec = _prepare(manifest, cameras, images, robot_poses, base_frame, flange_frame)
    _check_references(rec.manifest, [image_topic(camera["camera_id"]) for camera in rec.cameras])
    artefact.atomic_write_bytes(path, recording_mcap.encode_mcap(rec, manifest_schema))


def _is_recording_folder(directory: Path) -> bool:
    try:
        manifest = yaml_codec.load((directory / "recording.yaml").read_bytes(), "recording.yaml")
    except (OSError, InputError):
        return False
    return str(manifest.get("schema", "")).startswith("handeye/recording/")


def _check_replaceable(target: Path, companions: tuple[str, ...] = ()) -> None:
    if not target.exists():
        return
    if not target.is_dir():
        raise InputError(f"{target}: exists and is not a directory")
    entries = sorted(entry.name for entry in target.iterdir())
    if not entries:
        return
    if not _is_recording_folder(target):
        raise InputError(
            f"{target}: directory is not empty and holds no handeye recording; choose another output"
        )
    foreign = [name for name in entries if name not in FOLDER_ENTRIES + companions]
    if foreign:
        raise InputError(
            f"{target}: holds files that are not part of a handeye recording ({', '.join(foreign)}); "
            "move them or choose another output"
        )


def _sibling(target: Path, tag: str) -> Path:
    while True:
        candidate = target.with_name(f".{target.name}.{secrets.token_hex(4)}.{tag}")
        if not candidate.exists():
            return candidate


def _write_file(path: Path, data: bytes) -> None:
    with path.open("xb") as handle:
        handle.write(data)
        handle.flush()
        os.fsync(handle.fileno())


def _image_files(rec: _Recording) -> list[str]:
    counts: dict[str, int] = {}
    names = []
    for _, camera_id, fmt, _ in rec.images:
        index = counts.get(camera_id, 0)
        counts[camera_id] = index + 1
        names.append(f"images/{camera_id}_{index:04d}.{IMAGE_FORMATS[fmt][1]}")
    return names


def _check_references(manifest: dict, available: list[str]) -> None:
    # The manifest's frames name each image (a file in a folder, a topic in an MCAP); a name
    # that was never written would leave `detect` with a frame it cannot find.
    frames = manifest.get("frames")
    for i, frame in enumerate(frames if isinstance(frames, list) else []):
        images = frame.get("images") if isinstance(frame, dict) else None
        for camera_id, name in images.items() if isinstance(images, dict) else ():
            if name not in available:
                where = f"manifest: frames[{i}].images.{camera_id}"
                example = f" (e.g. {available[0]!r} is)" if available else ""
                raise InputError(f"{where}: {name!r} is not written{example}")


def _fill_folder(root: Path, rec: _Recording, names: list[str]) -> None:
    (root / "images").mkdir()
    for name, (_, _, _, data) in zip(names, rec.images, strict=True):
        _write_file(root / name, data)
    poses = {
        "base_frame": rec.base_frame,
        "flange_frame": rec.flange_frame,
        "poses": [{"stamp_ns": stamp, "base_T_flange": pose} for stamp, pose in rec.poses],
    }
    _write_file(root / "recording.yaml", yaml_codec.dump(rec.manifest))
    _write_file(root / "cameras.yaml", yaml_codec.dump({"cameras": rec.cameras}))
    _write_file(root / "poses.yaml", yaml_codec.dump(poses))
    artefact.fsync_directory(root / "images")
    artefact.fsync_directory(root)


def write_recording_folder(
    directory: str | os.PathLike[str],
    *,
    manifest: dict,
    cameras: list[dict],
    images: Iterable[tuple[int, str, str, bytes]],
    robot_poses: list[tuple[int, np.ndarray]],
    base_frame: str = "base",
    flange_frame: str = "flange",
    companions: dict[str, bytes] | None = None,
) -> None:
    """Write a recording as a folder of images and YAML (module docstring), all or nothing.

    The folder is built under a temporary name beside the target, then renamed
    into place. An existing target must be empty or a previous handeye
    recording, which is then replaced whole; the old one is only removed once
    the new one is in place.

    Parameters
    ----------
    directory : str or PathLike
        Target folder; its parent must exist.
    manifest, cameras, images, robot_poses, base_frame, flange_frame
        As for :func:`write_recording_mcap`.
    companions : dict of str to bytes, optional
        Files written in the folder beside the recording (simulate's ground truth
        and objects), by name; a target holding files of these names can be replaced.

    Raises
    ------
    InputError
        On inconsistent input, a target holding anything but a handeye
        recording, or a write that fails (nothing is left behind).
    """
    target = Path(directory)
    rec = _prepare(manifest, cameras, images, robot_poses, base_frame, flange_frame)
    names = _image_files(rec)
    _check_references(rec.manifest, names)
    _check_replaceable(target, tuple(companions or ()))
    if not target.parent.is_dir():
        raise InputError(f"{target}: cannot write, directory '{target.parent}' does not exist")
    temp = _sibling(target, "tmp")
    try:
        temp.mkdir()  # mode 0o777 less the umask, like any folder the user makes
        _fill_folder(temp, rec, names)
        for name, data in (companions or {}).items():
            _write_file(temp / name, data)
        if target.exists():
            old = _sibling(target, "old")
            os.rename(target, old)
            try:
                os.rename(temp, target)
            except BaseException:
                os.rename(old, target)
                raise
            shutil.rmtree(old)
        else:
            os.rename(temp, target)
        artefact.fsync_directory(target.parent)
    except BaseException as err:
        shutil.rmtree(temp, ignore_errors=True)
        if isinstance(err, OSError):
            raise InputError(f"{target}: cannot write ({err.strerror or err})") from err
        raise


def read_manifest(path: str | os.PathLike[str]) -> dict | None:
    """The ``recording`` manifest of one of our recordings (MCAP or folder), or None for others.

    Our manifest carries what a ROS bag does not: the board, the
    configuration and the constraints (e.g. the board height) that `detect`
    passes on to `solve`. Only the manifest channel is read (through the
    MCAP index), not the images.

    Raises
    ------
    InputError
        If a manifest is present but invalid.
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    target = Path(path)
    if target.is_dir():
        if not (target / "recording.yaml").is_file():
            return None
        return _board_checked(artefact.read_artefact(target / "recording.yaml", "recording"), target)
    if target.suffix.lower() != ".mcap" or not target.is_file():
        return None
    try:
        with target.open("rb") as f:
            for _, _, message in make_reader(f).iter_messages(topics=[MANIFEST_TOPIC]):
                doc = json.loads(message.data)
                manifest = schema_mod.validate(doc, source=f"{target}: {MANIFEST_TOPIC}", kind="recording")
                return _board_checked(manifest, target)
    except (McapError, ValueError, OSError, struct.error) as err:
        raise InputError(f"{target}: MCAP file is truncated or corrupt ({err})") from err
    return None


def _board_checked(manifest: dict[str, Any], target: Path) -> dict[str, Any]:
    """The manifest, its board's semantic checks passed (a square chessboard, a size limit) or named with
    the recording (issue 12: the board's own messages know no file)."""
    if "board" in manifest:
        from handeye_cli.core.board import BoardSpec

        try:
            BoardSpec.from_dict(manifest["board"])
        except InputError as err:
            raise InputError(f"{target}: {err}") from err
    return manifest
