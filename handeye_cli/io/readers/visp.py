"""ViSP's calibration files: ``vpPoseVector`` YAML per image, ``vpXmlParserCamera`` intrinsics.

* ``<prefix>pose_fPe_<N>.yaml`` (``vpPoseVector::saveYAML``): ``rows: 6, cols: 1, data: [[tx], [ty],
  [tz], [tux], [tuy], [tuz]]``, metres and theta-u (rotation vector) radians; ``fMe`` is the end
  effector in the robot's fixed frame, i.e. ``base_T_flange``. It pairs with ``<prefix>image-<N>.<ext>``.
* ``camera.xml`` (``vpXmlParserCamera``): ``<root><camera><name/><image_width/><image_height/><model>
  <type/><px/><py/><u0/><v0/>[<kud/><kdu/>]</model>...</camera></root>``. ``kud`` maps undistorted
  to distorted normalised coordinates, ``x_d = x (1 + kud r^2)``: that is OpenCV's ``k1`` with the
  other coefficients zero. ``kdu`` is the inverse map and is not needed.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from handeye_cli.core.camera import CameraModel
from handeye_cli.errors import InputError
from handeye_cli.io.artefact import read_bytes

#: A ViSP robot pose file: ``<prefix>pose_fPe_<N>.yaml``.
POSE_FILE = re.compile(r"^(?P<prefix>.*?)pose_fPe_(?P<n>[0-9]+)\.ya?ml$")
#: A ViSP image: ``<prefix>image-<N>.<ext>``.
IMAGE_FILE = re.compile(r"^(?P<prefix>.*?)image-(?P<n>[0-9]+)\.[A-Za-z]+$")

_WITH_DISTORTION = "perspectiveProjWithDistortion"
_WITHOUT_DISTORTION = "perspectiveProjWithoutDistortion"


def read_pose_vector(path: Path) -> np.ndarray:
    """The 6 numbers ``[tx ty tz tux tuy tuz]`` of a ``vpPoseVector`` YAML file.

    Raises
    ------
    InputError
        If the file is not a 6x1 ``vpPoseVector``.
    """
    from handeye_cli.io import yaml_codec

    doc = yaml_codec.load(read_bytes(path), str(path))
    data = doc.get("data") if isinstance(doc, dict) else None
    try:
        values = np.asarray(data, dtype=float).ravel()
    except (TypeError, ValueError) as err:
        raise InputError(f"{path}: vpPoseVector data is not numbers ({err})") from err
    if values.size != 6 or (isinstance(doc, dict) and (doc.get("rows", 6), doc.get("cols", 1)) != (6, 1)):
        raise InputError(
            f"{path}: expected a vpPoseVector (rows: 6, cols: 1, data: [tx, ty, tz, tux, tuy, tuz]), "
            f"got {values.size} values"
        )
    if not np.all(np.isfinite(values)):
        raise InputError(f"{path}: non-finite value in {values.tolist()}")
    return values


def is_visp_xml(data: bytes) -> bool:
    """Whether XML bytes look like a ``vpXmlParserCamera`` file."""
    head = data[:65536]
    return b"<camera>" in head and b"<px>" in head and b"opencv_storage" not in head


def _number(node, tag: str, where: str) -> float:
    child = node.find(tag)
    if child is None or child.text is None:
        raise InputError(f"{where}: no <{tag}>")
    try:
        return float(child.text.strip())
    except ValueError as err:
        raise InputError(f"{where}: <{tag}> is not a number ({child.text.strip()!r})") from err


def camera_from_visp_xml(camera_id: str, path: Path, *, name: str | None = None) -> CameraModel:
    """A camera from a ``vpXmlParserCamera`` file (module docstring).

    The model with distortion is used when the camera has one, else the one
    without. A file with several cameras needs ``name`` (the ``<name>``).

    Raises
    ------
    InputError
        On XML that does not parse, no or several cameras, a missing field, or a
        Kannala-Brandt model (not read: its coefficient convention is ViSP's own).
    """
    import xml.etree.ElementTree as ET

    where = str(path)
    try:
        root = ET.fromstring(read_bytes(path))
    except ET.ParseError as err:
        raise InputError(f"{where}: not valid XML ({err})") from err
    cameras = root.findall("camera")
    if name is not None:
        cameras = [c for c in cameras if (c.findtext("name") or "").strip() == name]
    if len(cameras) != 1:
        names = ", ".join((c.findtext("name") or "?").strip() for c in root.findall("camera")) or "none"
        raise InputError(
            f"{where}: {len(cameras)} ViSP cameras{'' if name is None else f' named {name}'}, "
            f"expected one (present: {names})"
        )
    cam = cameras[0]
    at = f"{where}: camera {(cam.findtext('name') or '').strip()!r}"
    models = {(m.findtext("type") or "").strip(): m for m in cam.findall("model")}
    if _WITH_DISTORTION in models:
        model = models[_WITH_DISTORTION]
        dist = np.array([_number(model, "kud", at), 0.0, 0.0, 0.0, 0.0])
        distortion_model = "plumb_bob" if dist[0] != 0.0 else "none"
    elif _WITHOUT_DISTORTION in models:
        model = models[_WITHOUT_DISTORTION]
        dist, distortion_model = np.zeros(0), "none"
    else:
        found = ", ".join(models) or "none"
        raise InputError(
            f"{at}: no {_WITH_DISTORTION} or {_WITHOUT_DISTORTION} model (found: {found}); "
            "convert the intrinsics to OpenCV FileStorage"
        )
    if distortion_model == "none":
        dist = np.zeros(0)
    px, py = _number(model, "px", at), _number(model, "py", at)
    u0, v0 = _number(model, "u0", at), _number(model, "v0", at)
    K = np.array([[px, 0.0, u0], [0.0, py, v0], [0.0, 0.0, 1.0]])
    try:
        width, height = int(_number(cam, "image_width", at)), int(_number(cam, "image_height", at))
        return CameraModel(
            camera_id=camera_id,
            width_px=width,
            height_px=height,
            K=K,
            dist=dist,
            distortion_model=distortion_model,
        )
    except InputError as err:
        raise InputError(f"{at}: {err}") from err
