"""Folder recordings: image files, robot poses and intrinsics in the layouts labs' tools write.

Layouts (``--layout``; found from the folder's content by default, see :func:`find_layout`):

* ``ours``, as ``handeye simulate`` writes it (``io/recording.py``): the manifest ``recording.yaml``
  names each frame's images and stamp, ``cameras.yaml`` holds the cameras and ``poses.yaml`` the
  stamped ``base_T_flange``;
* ``visp``: ``<prefix>image-<N>.png`` with ``<prefix>pose_fPe_<N>.yaml`` (``vpPoseVector``, m and
  theta-u rad) and ``camera.xml`` (``visp.py``), paired by ``N``;
* ``matrices``: 4x4 text files (``matrices.py``), one per pose paired with the images by the number
  in the names (``images/img_004.png`` with ``poses/pose_004.txt``), or all in one file paired by
  order; their length unit is found from their magnitudes or told (``--length-unit``);
* ``generic``: ``poses.yaml`` / ``poses.csv`` (``posefiles.py``), the n-th image of each camera with
  the n-th pose.

Images are in ``images/`` (or the folder itself), one camera, or several as ``cam<N>/`` subfolders
or ``cam<N>_`` name prefixes; names sort naturally (``img2`` before ``img10``). Stamps come from
the pose file (``stamp_ns`` or ``time_s``); where it has none they are invented (frame n at n
seconds) and the recording's timing is unknown (``timing_known`` False): the frames are paired by
construction, and nothing can be said about the robot moving. Intrinsics: ``--intrinsics FILE``, or
the folder's one intrinsics file (one per camera, named ``cam<N>...``, when there are several), of
any kind ``intrinsics.py`` reads. ``--robot-poses flange_T_base`` inverts the poses read.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from handeye_cli.core import se3
from handeye_cli.errors import InputError
from handeye_cli.io.readers import cameras as cameras_mod
from handeye_cli.io.readers import intrinsics as intrinsics_mod
from handeye_cli.io.readers import matrices, posefiles, visp
from handeye_cli.io.readers.base import Recording
from handeye_cli.io.readers.controllers import LENGTH_UNITS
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
#: Layouts a folder can be read as (module docstring).
LAYOUTS = ("ours", "visp", "matrices", "generic")
#: Files of a folder that are never intrinsics.
_NOT_INTRINSICS = frozenset({"recording.yaml", "poses.yaml", "static_tf.yaml"})
_CAMERA_PREFIX = intrinsics_mod.CAMERA_PREFIX
#: Spacing of the stamps given to frames when the pose file has none: one second per frame.
FRAME_SPACING_NS = 1_000_000_000


def _natural(name: str) -> list:
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", name)]


def _number(path: Path) -> int | None:
    found = re.findall(r"[0-9]+", path.stem)
    return int(found[-1]) if found else None


def _visp_pose_files(root: Path) -> dict[int, Path]:
    out: dict[int, Path] = {}
    for p in sorted(root.iterdir()):
        m = visp.POSE_FILE.match(p.name)
        if m and p.is_file():
            n = int(m.group("n"))
            if n in out:
                raise InputError(f"{root}: {out[n].name} and {p.name} are both ViSP pose {n}")
            out[n] = p
    return out


def find_layout(root: Path) -> str:
    """The layout of a folder from its content (module docstring).

    Raises
    ------
    InputError
        If it fits several layouts (the message names them and ``--layout``).
    """
    if (root / "recording.yaml").is_file():
        return "ours"
    found = []
    if _visp_pose_files(root):
        found.append("visp")
    if (root / "poses.yaml").is_file() or (root / "poses.csv").is_file():
        found.append("generic")
    if "visp" not in found and matrices.find_pose_files(root) is not None:
        found.append("matrices")
    if len(found) > 1:
        raise InputError(f"{root}: robot poses in the {' and the '.join(found)} layouts; pass --layout")
    return found[0] if found else "generic"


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
    layout : str, optional
        One of ``LAYOUTS``; found from the content by default.
    length_unit : str, optional
        ``"m"`` or ``"mm"``: the unit of the pose files' translations, overriding the format's.
    robot_poses : str, optional
        ``"base_T_flange"`` (default) or ``"flange_T_base"`` (inverted on reading).
    intrinsics : Path, optional
        The intrinsics file, instead of the one found in the folder.

    Raises
    ------
    InputError
        If images, intrinsics or poses are missing, ambiguous or do not pair up.
    """

    def __init__(
        self,
        root: Path,
        *,
        pose_format: str | dict | None = None,
        base_frame: str | None = None,
        flange_frame: str | None = None,
        static_tf: dict | list | None = None,
        layout: str | None = None,
        length_unit: str | None = None,
        robot_poses: str | None = None,
        intrinsics: Path | None = None,
    ) -> None:
        super().__init__(
            str(root), base_frame=base_frame, flange_frame=flange_frame, pose_topic=None, static_tf=static_tf
        )
        if layout is not None and layout not in LAYOUTS:
            raise InputError(f"--layout {layout!r}: expected one of {', '.join(LAYOUTS)}")
        if length_unit is not None and length_unit not in ("m", "mm"):
            raise InputError(f"--length-unit {length_unit!r}: expected m or mm")
        self._root = root
        self._pose_format = pose_format
        self._length_unit = length_unit
        self._robot_poses = robot_poses
        self._intrinsics_option = intrinsics
        self._file_frames = ("base", "flange")
        self._pose_file: Path | None = None  # or the folder of numbered pose files
        self._pose_label = ""  # the pose files, for topics(), when there are several
        self._poses: tuple[np.ndarray, np.ndarray] | None = None  # stamps_ns (M,), base_T_flange (M, 4, 4)
        self._pose_sources: dict[int, str] = {}  # stamp -> the robot pose's file (and index)
        self._intrinsics_files: list[Path] = []
        self.rig: dict[str, np.ndarray] = {}  # camera_id -> cam0_T_cam, from a camchain
        # (stamp_ns, camera_id, path relative to the folder), in stamp order
        self._frames_list: list[tuple[int, str, str]] = []
        self.layout = layout or find_layout(root)
        if pose_format == "visp" and self.layout == "visp":
            pose_format = self._pose_format = None  # what a ViSP user passes: the layout reads it
        if pose_format is not None and self.layout != "generic":
            raise InputError(f"{root}: --pose-format applies to a poses.csv, not to the {self.layout} layout")
        {"ours": self._read_ours, "visp": self._read_visp, "matrices": self._read_matrices}.get(
            self.layout, self._read_generic
        )()
        self._frames_list.sort()

    # --- robot poses, whatever their file ---------------------------------------------------------

    def _to_base_T_flange(self, T: np.ndarray, unit: str | None, where: str) -> np.ndarray:
        """Poses as stored (translations in ``unit``, None when unknown) to ``base_T_flange``, metres."""
        t = np.asarray(T, dtype=float)[:, :3, 3]
        if self._length_unit is not None:
            chosen = self._length_unit
        elif unit is None:
            chosen, why = matrices.length_unit(t, where)
            self.notes.append(f"{where}: robot translations {why}")
        else:
            matrices.check_declared_unit(t, unit, where)
            chosen = unit
        T = np.array(T, dtype=float)
        T[:, :3, 3] *= LENGTH_UNITS[chosen]
        if self._robot_poses == "flange_T_base":
            self.notes.append(f"{where}: poses read as flange_T_base and inverted (--robot-poses)")
        return matrices.to_base_T_flange(T, self._robot_poses, where)

    def _pair_by_number(
        self, images: dict[str, list[Path]], poses: dict[int, tuple[np.ndarray, str]]
    ) -> None:
        """Frames and poses paired by the number in their names: both stamped at number x 1 s."""
        numbers = sorted(poses)
        stamps = np.array(numbers, dtype=np.int64) * FRAME_SPACING_NS
        self._poses = stamps, np.stack([poses[n][0] for n in numbers])
        self._pose_sources = {int(s): poses[n][1] for s, n in zip(stamps, numbers, strict=True)}
        self.timing_known = False
        for camera_id, files in images.items():
            numbered: list[tuple[int, Path]] = []
            for path in files:
                number = self._number_of(path)
                if number is None:
                    raise InputError(f"{path}: no number in the name to pair the image with a robot pose")
                numbered.append((number, path))
            seen = {n for n, _ in numbered}
            if len(seen) != len(files):
                raise InputError(f"{self._root}: two {camera_id} images carry the same number")
            for n, path in numbered:
                self._frames_list.append(
                    (n * FRAME_SPACING_NS, camera_id, path.relative_to(self._root).as_posix())
                )
            unpaired = [path.name for n, path in numbered if n not in poses]
            without = [poses[n][1] for n in numbers if n not in seen]
            if unpaired:
                self.warnings.append(
                    f"{self._root}: {camera_id} images without a robot pose: {', '.join(unpaired)}"
                )
            if without:
                self.notes.append(
                    f"{self._root}: robot poses without a {camera_id} image (skipped): {', '.join(without)}"
                )

    def _number_of(self, path: Path) -> int | None:
        if self.layout == "visp":
            match = visp.IMAGE_FILE.match(path.name)
            return int(match["n"]) if match else None
        return _number(path)

    def _pair_by_order(self, images: dict[str, list[Path]], stamps: list[int] | None, what: str) -> None:
        assert self._poses is not None
        count = len(self._poses[1])
        mismatched = {c: len(f) for c, f in images.items() if len(f) != count}
        if mismatched:
            listed = ", ".join(f"{n} of {c}" for c, n in mismatched.items())
            raise InputError(
                f"{self._root}: {listed} images but {count} poses in {what}; "
                "images pair with poses by order, one pose per image"
            )
        if stamps is None:
            self.timing_known = False
        for camera_id, files in images.items():
            for i, path in enumerate(files):
                stamp = int(stamps[i]) if stamps is not None else i * FRAME_SPACING_NS
                self._frames_list.append((stamp, camera_id, path.relative_to(self._root).as_posix()))

    # --- our layout --------------------------------------------------------------------------

    def _read_ours(self) -> None:
        manifest_path = self._root / "recording.yaml"
        manifest = posefiles.load_yaml(manifest_path)
        cameras_path = self._root / "cameras.yaml"
        doc = posefiles.load_yaml(cameras_path) if cameras_path.is_file() else manifest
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
        if self._intrinsics_option is not None:  # --intrinsics replaces the manifest's (handeye intrinsics)
            self._load_intrinsics(sorted(self.cameras))
        pose_name = manifest.get("robot_poses", "poses.yaml")
        if (self._root / pose_name).is_file():
            self._pose_file = self._root / pose_name
            table = posefiles.read_pose_yaml(self._pose_file)
            self._file_frames = table.frames
            stamps = table.stamps_ns
            if stamps is None:
                stamps = [i * FRAME_SPACING_NS for i in range(len(table.T))]
                self.timing_known = False
            T = self._to_base_T_flange(table.T, table.unit, str(self._pose_file))
            self._poses = np.asarray(stamps, dtype=np.int64), T

    # --- the other layouts -------------------------------------------------------------------

    def _image_folder(self) -> Path:
        return self._root / "images" if (self._root / "images").is_dir() else self._root

    def _image_files(self) -> dict[str, list[Path]]:
        folder = self._image_folder()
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

    def _image_size(self, camera_id: str) -> tuple[int, int]:
        """(width, height) of a camera's first image, for intrinsics files that do not say."""
        import cv2

        first = min((p for s, c, p in self._frames_list if c == camera_id), default=None, key=_natural)
        if first is None:
            raise InputError(f"{self._root}: no {camera_id} image to take the image size from")
        image = cv2.imread(str(self._root / first), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise InputError(f"{self._root / first}: cannot read the image to take its size")
        return int(image.shape[1]), int(image.shape[0])

    def _load_intrinsics(self, camera_ids: list[str]) -> None:
        found, files = intrinsics_mod.find_intrinsics(
            self._root,
            camera_ids,
            self._image_size,
            option=self._intrinsics_option,
            not_intrinsics=_NOT_INTRINSICS,
        )
        self.cameras, self.rig, self._intrinsics_files = found.cameras, found.cam0_T_cam, files

    def _read_visp(self) -> None:
        pose_files = _visp_pose_files(self._root)
        if not pose_files:
            raise InputError(f"{self._root}: no ViSP pose files (<prefix>pose_fPe_<N>.yaml)")
        folder = self._image_folder()
        files = sorted(
            (p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES),
            key=lambda p: _natural(p.name),
        )
        images = [p for p in files if visp.IMAGE_FILE.match(p.name)]
        if not images:
            raise InputError(f"{folder}: no ViSP images (<prefix>image-<N>.png) beside the pose files")
        others = [p.name for p in files if p not in images]
        if others:
            self.warnings.append(f"{folder}: not ViSP images, skipped: {', '.join(others[:5])}")
        self._pose_file = self._root
        vectors = np.stack([visp.read_pose_vector(p) for p in pose_files.values()])
        stored = se3.make_T(se3.matrix_from_rotvec(vectors[:, 3:]), vectors[:, :3])
        where = f"{self._root}/*pose_fPe_*.yaml"
        self._pose_label = "*pose_fPe_*.yaml"
        T = self._to_base_T_flange(stored, "m", where)
        poses = {
            n: (T[k], p.relative_to(self._root).as_posix()) for k, (n, p) in enumerate(pose_files.items())
        }
        self._pair_by_number({"cam0": images}, poses)
        self._load_intrinsics(["cam0"])

    def _read_matrices(self) -> None:
        found = matrices.find_pose_files(self._root)
        if found is None:
            raise InputError(
                f"{self._root}: no 4x4 pose text files (poses/pose_<N>.txt, or one file of several 4x4)"
            )
        images = self._image_files()
        if found.single is not None:
            self._pose_file = found.single
            read = matrices.read_matrices(found.single)
            self.notes.extend(f"{found.single}: {note}" for note in read.notes)
            T = self._to_base_T_flange(read.T, None, str(found.single))
            self._poses = np.arange(len(T), dtype=np.int64) * FRAME_SPACING_NS, T
            name = found.single.relative_to(self._root).as_posix()
            self._pose_sources = {int(s): f"{name} [{i}]" for i, s in enumerate(self._poses[0])}
            self._pair_by_order(images, None, found.single.name)
        else:
            self._pose_file = found.folder
            paths = list(found.numbered.values())
            stored = []
            for path in paths:
                read = matrices.read_matrices(path)
                self.notes.extend(f"{path}: {note}" for note in read.notes)
                stored.append(read.T[0])
            where = f"{found.folder}/{found.pattern}"
            self._pose_label = (found.folder / found.pattern).relative_to(self._root).as_posix()
            T = self._to_base_T_flange(np.stack(stored), None, where)
            poses = {
                n: (T[k], p.relative_to(self._root).as_posix())
                for k, (n, p) in enumerate(found.numbered.items())
            }
            self._pair_by_number(images, poses)
        self._load_intrinsics(list(images))

    def _read_generic(self) -> None:
        images = self._image_files()
        for name in ("poses.yaml", "poses.csv"):
            if (self._root / name).is_file():
                self._pose_file = self._root / name
                break
        if self._pose_file is None:
            for camera_id, files in images.items():
                for i, path in enumerate(files):
                    self._frames_list.append(
                        (i * FRAME_SPACING_NS, camera_id, path.relative_to(self._root).as_posix())
                    )
            self.timing_known = False
        else:
            if self._pose_file.suffix.lower() == ".csv":
                table = posefiles.read_pose_csv(self._pose_file, self._pose_format)
            else:
                table = posefiles.read_pose_yaml(self._pose_file)
            self._file_frames = table.frames
            T = self._to_base_T_flange(table.T, table.unit, str(self._pose_file))
            stamps = table.stamps_ns
            times = np.asarray(stamps if stamps is not None else np.arange(len(T)) * FRAME_SPACING_NS)
            self._poses = times.astype(np.int64), T
            if stamps is None:
                self._pose_sources = {int(s): f"{self._pose_file.name} [{i}]" for i, s in enumerate(times)}
            self._pair_by_order(images, stamps, self._pose_file.name)
        self._load_intrinsics(list(images))

    # --- the interface -----------------------------------------------------------------------

    def topics(self) -> dict[str, str]:
        out = {f"images/{camera_id}": "image files" for camera_id in self.cameras}
        out.update({p.name: "intrinsics" for p in self._intrinsics_files})
        if self._pose_file is not None:
            out[self._pose_label or self._pose_file.name] = "robot poses"
        return out

    def frame_source(self, frame: ImageFrame) -> dict:
        out = {"file": frame.topic}
        if frame.stamp_ns in self._pose_sources:
            out["robot_pose"] = self._pose_sources[frame.stamp_ns]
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
