"""Intrinsics files of a folder recording: which files are intrinsics, and reading each kind.

==========  ===========================================================================  =========
kind        what the file holds                                                          cameras
==========  ===========================================================================  =========
``ours``    ``cameras.yaml``: ``{cameras: [{camera_id, width_px, height_px, K, ...}]}``   all
``opencv``  OpenCV FileStorage YAML/XML: ``camera_matrix`` (``K``, ``cameraMatrix``),     one
            ``distortion_coefficients`` (``D``, ``distCoeffs``), ``image_width/height``
``ros``     ROS ``camera_info`` YAML (camera_calibration_parsers)                        one
``visp``    ViSP ``vpXmlParserCamera`` XML (``visp.py``)                                 one
``kalibr``  Kalibr ``camchain.yaml``: ``cam0..camN`` with ``intrinsics [fu fv pu pv]``,    all
            ``distortion_model`` radtan / equidistant, ``distortion_coeffs``,
            ``resolution [w h]`` and ``T_cn_cnm1`` (camera n-1 in camera n) for the rig
``npz``     numpy ``.npz``: ``cameraMatrix``/``K``/``camera_matrix``/``mtx`` and           one
            ``distCoeffs``/``D``/``dist_coeffs``/``dist``
==========  ===========================================================================  =========

A file that gives no image size (an ``.npz``, a FileStorage file without ``image_width``) takes the
size of the camera's first image. :func:`kind_of` tells a file's kind from its content, so that a
folder's other YAML and XML files (robot poses, board specs) are never taken for intrinsics.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from handeye_cli import model
from handeye_cli.core import se3
from handeye_cli.core.camera import CameraModel
from handeye_cli.errors import InputError
from handeye_cli.io import yaml_codec
from handeye_cli.io.artefact import read_bytes
from handeye_cli.io.readers import cameras as cameras_mod
from handeye_cli.io.readers.visp import camera_from_visp_xml, is_visp_xml

#: Suffixes of files that may hold intrinsics.
SUFFIXES = (".yaml", ".yml", ".xml", ".npz")
_NPZ_K = ("cameraMatrix", "camera_matrix", "K", "mtx", "intrinsic_matrix")
_NPZ_D = ("distCoeffs", "dist_coeffs", "distortion_coefficients", "D", "dist")
_KALIBR_MODELS = {"radtan": "plumb_bob", "equidistant": "equidistant", "equi": "equidistant", "none": "none"}
_OPENCV_KEYS = (b"camera_matrix", b"cameraMatrix", b"<K ", b"<K>", b"\nK:")

#: A file (or image) of one camera of several: ``cam<N>_...``.
CAMERA_PREFIX = re.compile(r"^(cam[0-9]+)(?:[_\-.]|$)")
#: Image size of a camera, from its images: ``camera_id -> (width_px, height_px)``.
ImageSize = Callable[[str], tuple[int, int]]


@dataclass
class Intrinsics:
    """Cameras read from one file, and the rig transforms it holds."""

    cameras: dict[str, CameraModel]
    cam0_T_cam: dict[str, np.ndarray] = field(default_factory=dict)  # camera_id -> 4x4, m


def kind_of(path: Path) -> str | None:
    """The kind of intrinsics ``path`` holds (module table), or None when it holds none."""
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES or not path.is_file():
        return None
    if suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                return "npz" if any(k in z.files for k in _NPZ_K) else None
        except (OSError, ValueError):
            return None
    try:
        data = read_bytes(path)
    except InputError:
        return None
    if suffix == ".xml":
        if is_visp_xml(data):
            return "visp"
        return "opencv" if b"<opencv_storage>" in data and any(k in data for k in _OPENCV_KEYS) else None
    # OpenCV writes a YAML directive (%YAML:1.0 up to 4.x, %YAML 1.2 in 5) and tags PyYAML cannot read
    if data.lstrip().startswith(b"%YAML") or b"!!opencv-matrix" in data:
        return "opencv" if any(k in data for k in _OPENCV_KEYS) else None
    try:
        doc = yaml_codec.load(data, str(path))
    except InputError:
        return None
    if not isinstance(doc, dict):
        return None
    if isinstance(doc.get("cameras"), list):
        return "ours"
    if isinstance(doc.get("camera_matrix"), dict):
        return "ros"
    if isinstance(doc.get("cam0"), dict) and "intrinsics" in doc["cam0"]:
        return "kalibr"
    return None


def read_intrinsics(path: Path, camera_id: str, image_size: ImageSize) -> Intrinsics:
    """Read an intrinsics file; single-camera kinds name their camera ``camera_id``.

    Raises
    ------
    InputError
        If the file holds no intrinsics or malformed ones (one line, naming the file).
    """
    kind = kind_of(path)
    if kind is None:
        raise InputError(
            f"{path}: not intrinsics (expected OpenCV FileStorage, ROS camera_info, ViSP XML, Kalibr "
            "camchain, .npz with cameraMatrix/distCoeffs, or our cameras.yaml)"
        )
    if kind == "ours":
        doc = yaml_codec.load(read_bytes(path), str(path))
        rig = {  # a rig's transforms, as `handeye intrinsics` writes them
            c["camera_id"]: model.pose_from_dict(c["cam0_T_cam"], f"{path}: {c['camera_id']}.cam0_T_cam")
            for c in doc.get("cameras") or []
            if isinstance(c, dict) and "cam0_T_cam" in c and "camera_id" in c
        }
        return Intrinsics(cameras_mod.cameras_from_ours(doc, str(path)), rig)
    if kind == "kalibr":
        return kalibr_camchain(yaml_codec.load(read_bytes(path), str(path)), str(path))
    if kind == "ros":
        doc = yaml_codec.load(read_bytes(path), str(path))
        return Intrinsics({camera_id: cameras_mod.camera_from_ros_yaml(camera_id, doc, str(path))})
    if kind == "visp":
        return Intrinsics({camera_id: camera_from_visp_xml(camera_id, path)})
    if kind == "npz":
        return Intrinsics({camera_id: camera_from_npz(camera_id, path, image_size)})
    return Intrinsics({camera_id: cameras_mod.camera_from_opencv(camera_id, path, image_size=image_size)})


def camera_from_npz(camera_id: str, path: Path, image_size: ImageSize) -> CameraModel:
    """A camera from a numpy ``.npz`` (module table); 8 coefficients are rational, 4 or 5 plumb_bob."""
    where = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: np.asarray(z[k]) for k in z.files}
    except (OSError, ValueError) as err:
        raise InputError(f"{where}: not a readable .npz ({err})") from err
    K_key = next((k for k in _NPZ_K if k in arrays), None)
    if K_key is None:
        raise InputError(
            f"{where}: no camera matrix (keys {', '.join(_NPZ_K)}; present: {', '.join(arrays)})"
        )
    D_key = next((k for k in _NPZ_D if k in arrays), None)
    dist = arrays[D_key].astype(float).ravel() if D_key else np.zeros(0)
    if "distortion_model" in arrays:
        name = str(arrays["distortion_model"])
    else:
        name = {8: "rational_polynomial", 0: "none"}.get(dist.size, "plumb_bob")
    size = next((arrays[k].ravel() for k in ("image_size", "imageSize", "resolution") if k in arrays), None)
    width, height = (
        (int(size[0]), int(size[1])) if size is not None and size.size == 2 else image_size(camera_id)
    )
    model, dist = cameras_mod.distortion_model(name, dist, where)
    return cameras_mod.build(camera_id, width, height, arrays[K_key], model, dist, where)


def kalibr_camchain(doc: dict, where: str) -> Intrinsics:
    """Cameras and rig of a Kalibr ``camchain.yaml`` (module table; pinhole cameras only)."""
    ids = sorted(
        (k for k in doc if str(k).startswith("cam") and str(k)[3:].isdigit()), key=lambda k: int(k[3:])
    )
    if not ids or ids != [f"cam{i}" for i in range(len(ids))]:
        raise InputError(f"{where}: expected cameras cam0, cam1, ... (present: {', '.join(map(str, doc))})")
    cameras: dict[str, CameraModel] = {}
    rig: dict[str, np.ndarray] = {}
    cam0_T_prev = np.eye(4)
    for cid in ids:
        entry, at = doc[cid], f"{where}: {cid}"
        if not isinstance(entry, dict):
            raise InputError(f"{at}: expected a mapping")
        projection = str(entry.get("camera_model", "pinhole"))
        if projection != "pinhole":
            raise InputError(f"{at}: camera_model {projection!r} is not read, only pinhole")
        try:
            fu, fv, pu, pv = (float(v) for v in entry["intrinsics"])
            width, height = (int(v) for v in entry["resolution"])
        except (KeyError, TypeError, ValueError) as err:
            raise InputError(
                f"{at}: expected intrinsics [fu, fv, pu, pv] and resolution [w, h] ({err})"
            ) from err
        name = str(entry.get("distortion_model", "none"))
        if name not in _KALIBR_MODELS:
            raise InputError(
                f"{at}: distortion_model {name!r} is not read (read: {', '.join(_KALIBR_MODELS)})"
            )
        dist = np.asarray(entry.get("distortion_coeffs", []), dtype=float).ravel()
        model, dist = cameras_mod.distortion_model(_KALIBR_MODELS[name], dist, at)
        K = [[fu, 0.0, pu], [0.0, fv, pv], [0.0, 0.0, 1.0]]
        cameras[cid] = cameras_mod.build(cid, width, height, K, model, dist, at)
        if cid != "cam0":
            if "T_cn_cnm1" not in entry:
                raise InputError(f"{at}: no T_cn_cnm1 (camera {int(cid[3:]) - 1} in this camera)")
            cn_T_prev = se3.check_se3(np.asarray(entry["T_cn_cnm1"], dtype=float), f"{at}: T_cn_cnm1")
            cam0_T_prev = cam0_T_prev @ se3.invert_T(cn_T_prev)
            rig[cid] = cam0_T_prev.copy()
    return Intrinsics(cameras, rig)


def find_intrinsics(
    root: Path,
    camera_ids: list[str],
    image_size: ImageSize,
    *,
    option: Path | None = None,
    not_intrinsics: frozenset[str] = frozenset(),
) -> tuple[Intrinsics, list[Path]]:
    """The cameras of a folder recording, from ``option`` or the folder's intrinsics files.

    One file for every camera (our ``cameras.yaml``, a Kalibr camchain), else one file per camera
    (named ``cam<N>...`` when there are several cameras). Only files that hold intrinsics
    (:func:`kind_of`) are candidates, so pose and board files never make the choice ambiguous.

    Returns
    -------
    Intrinsics
        The cameras of ``camera_ids`` and their rig transforms.
    list of Path
        The files read.

    Raises
    ------
    InputError
        If a camera has no intrinsics file or several (the message lists the candidates and names
        ``--intrinsics``), or the chosen file lacks a camera.
    """
    out = Intrinsics({})
    files_read: list[Path] = []

    def read(path: Path, camera_id: str) -> None:
        found = read_intrinsics(path, camera_id, image_size)
        if path not in files_read:
            files_read.append(path)
        out.cameras.update({c: cam for c, cam in found.cameras.items() if c in camera_ids})
        out.cam0_T_cam.update({c: T for c, T in found.cam0_T_cam.items() if c in camera_ids})

    def check(path: Path) -> tuple[Intrinsics, list[Path]]:
        missing = [c for c in camera_ids if c not in out.cameras]
        if missing:
            raise InputError(f"{path}: no camera {', '.join(missing)} (images exist for it)")
        return out, files_read

    if option is not None:
        if not option.is_file():
            raise InputError(f"{option}: no such intrinsics file")
        read(option, camera_ids[0])
        return check(option)
    names = sorted(p for p in root.iterdir() if p.is_file() and p.name not in not_intrinsics)
    candidates = [(p, kind) for p in names if (kind := kind_of(p)) is not None]
    ours = [p for p, kind in candidates if kind == "ours" and p.name == "cameras.yaml"]
    chains = ours or [p for p, kind in candidates if kind in ("ours", "kalibr")]
    if len(chains) == 1:  # one file for every camera
        read(chains[0], camera_ids[0])
        return check(chains[0])
    files = [p for p, _ in candidates]
    for camera_id in camera_ids:
        named = [p for p in files if (m := CAMERA_PREFIX.match(p.name)) and m.group(1) == camera_id]
        chosen = named or (files if len(camera_ids) == 1 else [])
        if len(chosen) != 1:
            found = ", ".join(p.name for p in files) or "none"
            raise InputError(
                f"{root}: {'several' if chosen else 'no'} intrinsics files for {camera_id} "
                f"(candidates: {found}); pass --intrinsics FILE, or keep one per camera named "
                f"{camera_id}... (OpenCV FileStorage, ROS camera_info, ViSP XML, Kalibr camchain, .npz)"
            )
        read(chosen[0], camera_id)
    return out, files_read
