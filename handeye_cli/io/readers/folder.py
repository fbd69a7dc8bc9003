"""Folder recordings: image files, robot poses in YAML or CSV, intrinsics in YAML.

Two layouts:

* ours, as ``handeye simulate`` writes it (``io/recording.py``): the manifest
  ``recording.yaml`` names each frame's images and stamp, ``cameras.yaml``
  holds the cameras and ``poses.yaml`` the stamped ``base_T_flange``;
* any other folder: image files in ``images/`` (or the folder itself), one
  camera, or several as ``cam<N>/`` subfolders or ``cam<N>_`` name prefixes;
  names sort naturally (``img2`` before ``img10``) and the n-th image of each
  camera goes with the n-th robot pose of ``poses.yaml`` or ``poses.csv``.
  Stamps come from the pose file (``stamp_ns`` or ``time_s``), else frame n is
  at n seconds. Intrinsics are ``cameras.yaml``, or one file per camera (named
  ``cam<N>...`` when there are several) in OpenCV FileStorage or ROS
  ``camera_info`` YAML.

``poses.csv`` holds one pose per row in a controller's convention
(``controllers.py``), named by ``pose_format`` or told by its header; a first
row with any non-number is the header. ``poses.yaml`` holds
``{base_frame, flange_frame, poses: [{stamp_ns, base_T_flange}]}`` (``base_T_flange``
as ``{translation_m, quat_xyzw}`` or 4x4), or, with a ``format`` key, rows of
controller values: ``poses: [{stamp_ns, values: [...]}]`` or plain lists.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from handeye_cli import model
from handeye_cli.core import se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.errors import InputError
from handeye_cli.io import yaml_codec
from handeye_cli.io.artefact import read_bytes
from handeye_cli.io.readers import cameras as cameras_mod
from handeye_cli.io.readers.base import Recording
from handeye_cli.io.readers.controllers import GENERIC_COLUMNS, PRESETS, poses_from_controller
from handeye_cli.io.readers.frames import ImageFrame
from handeye_cli.io.readers.tf import TfBuilder

#: Image file suffix -> the format name ``ImageFrame`` decodes.
IMAGE_SUFFIXES = {
    ".png": "png",
    ".jpg": "jpeg",
    ".jpeg": "jpeg",
    ".bmp": "bmp",
    ".tif": "tiff",
    ".tiff": "tiff",
    ".pgm": "pgm",
    ".ppm": "ppm",
    ".webp": "webp",
}
#: Files of a folder that are never intrinsics.
_NOT_INTRINSICS = frozenset({"recording.yaml", "poses.yaml", "static_tf.yaml"})
_INTRINSICS_SUFFIXES = (".yaml", ".yml", ".xml")
_CAMERA_PREFIX = re.compile(r"^(cam[0-9]+)(?:[_\-.]|$)")
_STAMP_COLUMNS = {"stamp_ns": 1, "time_s": 1_000_000_000}
#: Spacing of the stamps given to frames when the pose file has none: one second per frame.
FRAME_SPACING_NS = 1_000_000_000


def _natural(name: str) -> list:
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", name)]


def _load_yaml(path: Path) -> dict:
    return yaml_codec.load(read_bytes(path), str(path))


def _numbers(cells: list[str], where: str) -> list[float]:
    try:
        return [float(cell) for cell in cells]
    except ValueError as err:
        raise InputError(f"{where}: expected numbers, got {cells} ({err})") from err


def _preset_from_header(header: list[str], where: str) -> str:
    names = set(header)
    fits = sorted({name for name, preset in PRESETS.items() if set(preset.columns) <= names})
    # presets that differ only in name (fanuc, yaskawa) are one convention
    conventions = {PRESETS[name] for name in fits}
    if len(conventions) == 1:
        return fits[0]
    options = ", ".join([*PRESETS, "generic"])
    found = f"it fits {', '.join(fits)}" if fits else "it fits none"
    raise InputError(
        f"{where}: cannot tell the pose format from the header ({found}); pass --pose-format ({options})"
    )


def _controller_poses(rows: np.ndarray, pose_format: str | dict, where: str) -> np.ndarray:
    if isinstance(pose_format, dict):
        options = dict(pose_format)
        preset = str(options.pop("preset", "generic"))
    else:
        preset, options = pose_format, {}
    try:
        return poses_from_controller(rows, preset, **options)
    except InputError as err:
        raise InputError(f"{where}: {err}") from err


class FolderRecording(Recording):
    """A recording in a folder (module docstring).

    Parameters
    ----------
    root : Path
        The folder.
    pose_format : str or dict, optional
        Controller preset of ``poses.csv`` (``"kuka"``, ...), or
        ``{"preset": "generic", "euler_seq": ..., "angle_unit": ..., "length_unit": ...}``;
        told from the CSV header when omitted.
    base_frame, flange_frame, static_tf
        See ``open_recording``; the pose file's frames (``base``, ``flange``) by default.

    Raises
    ------
    InputError
        If images, intrinsics or poses are missing or do not pair up.
    """

    def __init__(
        self,
        root: Path,
        *,
        pose_format: str | dict | None = None,
        base_frame: str | None = None,
        flange_frame: str | None = None,
        static_tf: dict | None = None,
    ) -> None:
        super().__init__(
            str(root), base_frame=base_frame, flange_frame=flange_frame, pose_topic=None, static_tf=static_tf
        )
        self._root = root
        self._pose_format = pose_format
        self._file_frames = ("base", "flange")
        self._pose_file: Path | None = None
        self._poses: tuple[np.ndarray, np.ndarray] | None = None  # stamps_ns (M,), base_T_flange (M, 4, 4)
        self._intrinsics_files: list[Path] = []
        # (stamp_ns, camera_id, path relative to the folder), in stamp order
        self._frames_list: list[tuple[int, str, str]] = []
        if (root / "recording.yaml").is_file():
            self._read_ours()
        else:
            self._read_generic()
        self._frames_list.sort()

    # --- our layout --------------------------------------------------------------------------

    def _read_ours(self) -> None:
        manifest_path = self._root / "recording.yaml"
        manifest = _load_yaml(manifest_path)
        cameras_path = self._root / "cameras.yaml"
        doc = _load_yaml(cameras_path) if cameras_path.is_file() else manifest
        self._intrinsics_files = [cameras_path if cameras_path.is_file() else manifest_path]
        self.cameras = cameras_mod.cameras_from_ours(doc, str(self._intrinsics_files[0]))
        frames = manifest.get("frames")
        if not isinstance(frames, list):
            raise InputError(f"{manifest_path}: expected a list under 'frames'")
        for i, frame in enumerate(frames):
            where = f"{manifest_path}: frames[{i}]"
            if not isinstance(frame, dict) or not isinstance(frame.get("images"), dict):
                raise InputError(f"{where}: expected stamp_ns and images")
            stamp = frame.get("stamp_ns")
            if not isinstance(stamp, int) or isinstance(stamp, bool):
                raise InputError(f"{where}.stamp_ns: expected an integer (ns), got {stamp!r}")
            for camera_id, name in sorted(frame["images"].items()):
                if camera_id not in self.cameras:
                    raise InputError(
                        f"{where}: camera {camera_id!r} is not in {self._intrinsics_files[0].name}"
                    )
                self._frames_list.append((stamp, camera_id, str(name)))
        pose_name = manifest.get("robot_poses", "poses.yaml")
        if (self._root / pose_name).is_file():
            self._pose_file = self._root / pose_name
            self._poses = self._read_poses()

    # --- any other folder --------------------------------------------------------------------

    def _image_files(self) -> dict[str, list[Path]]:
        folder = self._root / "images" if (self._root / "images").is_dir() else self._root
        by_camera: dict[str, list[Path]] = {}
        subfolders = sorted(p for p in folder.iterdir() if p.is_dir() and re.fullmatch(r"cam[0-9]+", p.name))
        if subfolders:
            for sub in subfolders:
                by_camera[sub.name] = [p for p in sub.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES]
        else:
            files = [p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES]
            prefixed = {p: _CAMERA_PREFIX.match(p.name) for p in files}
            if any(prefixed.values()) and not all(prefixed.values()):
                bare = sorted(p.name for p, m in prefixed.items() if not m)[:3]
                raise InputError(
                    f"{folder}: some images are named cam<N>_..., others not ({', '.join(bare)}, ...); "
                    "name every image by its camera"
                )
            for p, match in prefixed.items():
                by_camera.setdefault(match.group(1) if match else "cam0", []).append(p)
        by_camera = {
            cam: sorted(files, key=lambda p: _natural(p.name)) for cam, files in by_camera.items() if files
        }
        if not by_camera:
            suffixes = ", ".join(sorted(set(IMAGE_SUFFIXES)))
            raise InputError(f"{self._root}: no images ({suffixes}) in {folder.name}/ and no recording.yaml")
        return dict(sorted(by_camera.items(), key=lambda item: _natural(item[0])))

    def _load_intrinsics(self, camera_ids: list[str]) -> None:
        ours = self._root / "cameras.yaml"
        if ours.is_file():
            self._intrinsics_files = [ours]
            self.cameras = cameras_mod.cameras_from_ours(_load_yaml(ours), str(ours))
            missing = [c for c in camera_ids if c not in self.cameras]
            if missing:
                raise InputError(f"{ours}: no camera {', '.join(missing)} (images exist for it)")
            return
        files = sorted(
            p
            for p in self._root.iterdir()
            if p.is_file() and p.suffix.lower() in _INTRINSICS_SUFFIXES and p.name not in _NOT_INTRINSICS
        )
        for camera_id in camera_ids:
            named = [p for p in files if (m := _CAMERA_PREFIX.match(p.name)) and m.group(1) == camera_id]
            candidates = named or (files if len(camera_ids) == 1 else [])
            if len(candidates) != 1:
                found = ", ".join(p.name for p in files) or "none"
                raise InputError(
                    f"{self._root}: {'several' if candidates else 'no'} intrinsics files for {camera_id} "
                    f"(cameras.yaml, or one OpenCV / ROS camera_info YAML per camera named {camera_id}...; "
                    f"present: {found})"
                )
            self._intrinsics_files.append(candidates[0])
            self.cameras[camera_id] = self._camera_file(camera_id, candidates[0])

    def _camera_file(self, camera_id: str, path: Path) -> CameraModel:
        data = read_bytes(path)
        # OpenCV writes a YAML directive (%YAML:1.0 up to 4.x, %YAML 1.2 in 5) and tags PyYAML cannot read
        if path.suffix.lower() == ".xml" or data.lstrip().startswith(b"%YAML") or b"!!opencv-matrix" in data:
            return cameras_mod.camera_from_opencv(camera_id, path)
        doc = yaml_codec.load(data, str(path))
        if isinstance(doc.get("camera_matrix"), dict):
            return cameras_mod.camera_from_ros_yaml(camera_id, doc, str(path))
        raise InputError(
            f"{path}: not intrinsics (expected OpenCV FileStorage, a ROS camera_info YAML or our "
            "cameras.yaml)"
        )

    def _read_generic(self) -> None:
        images = self._image_files()
        self._load_intrinsics(list(images))
        for name in ("poses.yaml", "poses.csv"):
            if (self._root / name).is_file():
                self._pose_file = self._root / name
                break
        counts = {camera_id: len(files) for camera_id, files in images.items()}
        stamps = None
        if self._pose_file is not None:
            self._poses = self._read_poses()
            stamps = self._poses[0]
            mismatched = {c: n for c, n in counts.items() if n != stamps.size}
            if mismatched:
                listed = ", ".join(f"{n} of {c}" for c, n in mismatched.items())
                raise InputError(
                    f"{self._root}: {listed} images but {stamps.size} poses in {self._pose_file.name}; "
                    "images pair with poses by order, one pose per image"
                )
        for camera_id, files in images.items():
            for i, path in enumerate(files):
                stamp = int(stamps[i]) if stamps is not None else i * FRAME_SPACING_NS
                self._frames_list.append((stamp, camera_id, path.relative_to(self._root).as_posix()))

    # --- poses -------------------------------------------------------------------------------

    def _read_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """``(stamps_ns (M,), base_T_flange (M, 4, 4))`` of the pose file, metres."""
        assert self._pose_file is not None
        if self._pose_file.suffix.lower() == ".csv":
            return self._read_csv(self._pose_file)
        return self._read_pose_yaml(self._pose_file)

    def _read_pose_yaml(self, path: Path) -> tuple[np.ndarray, np.ndarray]:
        doc = _load_yaml(path)
        self._file_frames = (str(doc.get("base_frame", "base")), str(doc.get("flange_frame", "flange")))
        entries = doc.get("poses")
        if not isinstance(entries, list) or not entries:
            raise InputError(f"{path}: expected a non-empty list under 'poses'")
        stamps: list[int] = []
        if "format" in doc:
            rows = []
            for i, entry in enumerate(entries):
                values = entry.get("values") if isinstance(entry, dict) else entry
                rows.append(_numbers(values if isinstance(values, list) else [values], f"{path}: poses[{i}]"))
                if isinstance(entry, dict) and "stamp_ns" in entry:
                    stamps.append(entry["stamp_ns"])
            T = _controller_poses(np.array(rows, dtype=float), doc["format"], str(path))
        else:
            mats = []
            for i, entry in enumerate(entries):
                where = f"{path}: poses[{i}]"
                if not isinstance(entry, dict) or "base_T_flange" not in entry:
                    raise InputError(
                        f"{where}: expected base_T_flange (or a 'format' key for controller rows)"
                    )
                mats.append(model.pose_from_dict(entry["base_T_flange"], f"{where}.base_T_flange"))
                if "stamp_ns" in entry:
                    stamps.append(entry["stamp_ns"])
            T = np.array(mats)
        return self._stamps(stamps, len(T), path), T

    def _read_csv(self, path: Path) -> tuple[np.ndarray, np.ndarray]:
        text = read_bytes(path).decode("utf-8-sig")
        rows = [row for row in csv.reader(io.StringIO(text)) if any(cell.strip() for cell in row)]
        if not rows:
            raise InputError(f"{path}: no rows")
        first = [cell.strip() for cell in rows[0]]
        has_header = any(not re.fullmatch(r"[-+0-9.eE]+", cell) for cell in first)
        body = rows[1:] if has_header else rows
        table = np.array([_numbers(row, f"{path}: row {i + 1 + has_header}") for i, row in enumerate(body)])
        if table.size == 0:
            raise InputError(f"{path}: no pose rows")
        pose_format = self._pose_format
        stamps: list = []
        if has_header:
            header = [cell.lower() for cell in first]
            if pose_format is None:
                pose_format = _preset_from_header(header, str(path))
            preset = pose_format.get("preset", "generic") if isinstance(pose_format, dict) else pose_format
            columns = PRESETS[preset].columns if preset in PRESETS else GENERIC_COLUMNS
            missing = [c for c in columns if c not in header]
            if missing:
                raise InputError(f"{path}: header lacks {', '.join(missing)} for pose format {preset}")
            values = table[:, [header.index(c) for c in columns]]
            for name, scale in _STAMP_COLUMNS.items():
                if name in header:
                    column = table[:, header.index(name)]
                    # whole ns stay exact in float64 up to 2^53 ns (104 days); time_s is rounded to ns
                    stamps = [int(round(v * scale)) for v in column]
                    break
        else:
            if pose_format is None:
                raise InputError(f"{path}: no header row to tell the pose format from; pass --pose-format")
            values = table
        T = _controller_poses(values, pose_format, str(path))
        return self._stamps(stamps, len(T), path), T

    @staticmethod
    def _stamps(stamps: list, count: int, path: Path) -> np.ndarray:
        if not stamps:
            return np.arange(count, dtype=np.int64) * FRAME_SPACING_NS
        if len(stamps) != count or not all(
            isinstance(s, int | np.integer) and not isinstance(s, bool) for s in stamps
        ):
            raise InputError(f"{path}: give every pose an integer stamp_ns, or none")
        return np.asarray(stamps, dtype=np.int64)

    # --- the interface -----------------------------------------------------------------------

    def topics(self) -> dict[str, str]:
        out = {f"images/{camera_id}": "image files" for camera_id in self.cameras}
        out.update({p.name: "intrinsics" for p in self._intrinsics_files})
        if self._pose_file is not None:
            out[self._pose_file.name] = "robot poses"
        return out

    def image_frames(self) -> Iterator[ImageFrame]:
        for stamp, camera_id, name in self._frames_list:
            path = self._root / name
            encoding = IMAGE_SUFFIXES.get(path.suffix.lower(), path.suffix.lower().lstrip("."))
            fault = None
            try:
                data = path.read_bytes()
            except OSError as err:
                data, fault = b"", f"cannot read the image file ({err.strerror or err})"
            yield ImageFrame(
                stamp_ns=stamp,
                camera_id=camera_id,
                topic=name,
                data=data,
                encoding=encoding,
                source=self.source,
                fault=fault,
            )

    def _default_frames(self) -> tuple[str, str] | None:
        return self._file_frames if self._poses is not None else None

    def _collect_tf(self, builder: TfBuilder) -> None:
        if self._poses is None:
            return
        stamps, base_T_flange = self._poses
        base, flange = self._file_frames
        quats = se3.quat_xyzw_from_matrix(base_T_flange[:, :3, :3])
        for stamp, T, q in zip(stamps, base_T_flange, quats, strict=True):
            builder.add(int(stamp), base, flange, T[:3, 3], q, static=False)
