"""Camera intrinsics in the forms recordings carry them (docs/recordings.md).

* ROS ``sensor_msgs/CameraInfo`` and ``foxglove.CameraCalibration`` messages
  (fields ``k``/``K``, ``d``/``D``, ``p``/``P``, ``distortion_model``);
* our ``cameras.yaml`` (``{cameras: [{camera_id, width_px, height_px, K, distortion_model, dist}]}``);
* OpenCV FileStorage YAML/XML (``camera_matrix``, ``distortion_coefficients``,
  ``image_width``, ``image_height``, as ``calibrateCamera`` samples write them);
* ROS ``camera_info`` YAML (camera_calibration_parsers: ``camera_matrix: {rows, cols, data}``).

ViSP XML, Kalibr camchains and ``.npz`` files are read in ``intrinsics.py`` / ``visp.py``.

``K``, ``d`` and the model belong to the raw image; a rectified image
(``image_rect*`` topics) is described by ``P``'s left 3x3 with no distortion.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from handeye_cli.core.camera import CameraModel
from handeye_cli.errors import InputError

#: Distortion model names in ROS and Foxglove -> ours (``core/camera.py``).
DISTORTION_MODELS = {
    "plumb_bob": "plumb_bob",
    "rational_polynomial": "rational_polynomial",
    "thin_prism": "thin_prism",  # OpenCV's 12 coefficients (no ROS name; our OpenCV files and cameras.yaml)
    "equidistant": "equidistant",  # ROS's name for OpenCV's fisheye model
    "kannala_brandt": "equidistant",  # Foxglove's name for the same model
    "fisheye": "equidistant",
    "none": "none",
}


def field(message: object, *names: str) -> Any:
    """The first of ``names`` present in a decoded message (a JSON dict, or a ROS / protobuf object).

    Any: a decoded message's fields are whatever its schema says (checked where they are used)."""
    for name in names:
        if isinstance(message, dict):
            if name in message:
                return message[name]
        elif hasattr(message, name):
            return getattr(message, name)
    raise KeyError(names[0])


def distortion_model(name: str, dist: np.ndarray, where: str) -> tuple[str, np.ndarray]:
    if name == "" and dist.size == 0:  # an uncalibrated driver's default: no model, no coefficients
        return "none", dist
    if name not in DISTORTION_MODELS:
        raise InputError(
            f"{where}: distortion model {name!r} is not supported (supported: {', '.join(DISTORTION_MODELS)})"
        )
    ours = DISTORTION_MODELS[name]
    if ours == "plumb_bob" and dist.size == 0:
        return "none", dist
    if ours == "rational_polynomial" and dist.size > 8 and not np.any(dist[8:]):
        # some drivers publish OpenCV's 14-slot array with the thin-prism/tilt terms zero
        dist = dist[:8]
    if ours == "thin_prism" and dist.size == 14 and not np.any(dist[12:]):
        dist = dist[:12]  # OpenCV's 14-slot array, tilt terms zero
    return ours, dist


def build(camera_id: str, width: object, height: object, K: object, model: str, dist: object, where: str):
    try:
        return CameraModel(
            camera_id=camera_id,
            width_px=int(width),  # type: ignore[call-overload]
            height_px=int(height),  # type: ignore[call-overload]
            K=np.asarray(K, dtype=float).reshape(3, 3),
            dist=np.asarray(dist, dtype=float).ravel(),
            distortion_model=model,
        )
    except InputError as err:
        raise InputError(f"{where}: {err}") from err
    except (TypeError, ValueError) as err:
        raise InputError(f"{where}: malformed intrinsics ({err})") from err


def camera_from_message(camera_id: str, message: object, *, rectified: bool, where: str) -> CameraModel:
    """A camera from a ``CameraInfo`` / ``foxglove.CameraCalibration`` message.

    Parameters
    ----------
    camera_id : str
        ``cam0``, ...
    message : dict or object
        The decoded message.
    rectified : bool
        The image topic is rectified: use ``P``'s 3x3 and no distortion.
    where : str
        ``<file>: topic '<topic>'`` for messages.

    Raises
    ------
    InputError
        On an unknown distortion model or intrinsics ``CameraModel`` refuses.
    """
    try:
        width, height = field(message, "width"), field(message, "height")
        if rectified:
            P = np.asarray(field(message, "p", "P"), dtype=float).reshape(3, 4)
            return build(camera_id, width, height, P[:, :3], "none", [], where)
        K = field(message, "k", "K")
        dist = np.asarray(field(message, "d", "D"), dtype=float).ravel()
        name = str(field(message, "distortion_model"))
    except (KeyError, TypeError, ValueError) as err:
        raise InputError(f"{where}: calibration message lacks or mangles field {err}") from err
    model, dist = distortion_model(name, dist, where)
    return build(camera_id, width, height, K, model, dist, where)


def cameras_from_ours(doc: dict, where: str) -> dict[str, CameraModel]:
    """Cameras of our ``cameras.yaml`` (or a recording manifest's ``cameras``)."""
    entries = doc.get("cameras")
    if not isinstance(entries, list) or not entries:
        raise InputError(f"{where}: expected a non-empty list under 'cameras'")
    out = {}
    for i, c in enumerate(entries):
        at = f"{where}: cameras[{i}]"
        if not isinstance(c, dict) or "camera_id" not in c:
            raise InputError(f"{at}: expected a camera with camera_id")
        name = str(c.get("distortion_model", "none"))
        model, dist = distortion_model(name, np.asarray(c.get("dist", []), dtype=float).ravel(), at)
        out[c["camera_id"]] = build(
            c["camera_id"], c.get("width_px"), c.get("height_px"), c.get("K"), model, dist, at
        )
    return out


def _ros_matrix(value: object, at: str) -> np.ndarray:
    if isinstance(value, dict):
        value = value.get("data")
    try:
        return np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError) as err:
        raise InputError(f"{at}: expected numbers ({err})") from err


def camera_from_ros_yaml(camera_id: str, doc: dict, where: str) -> CameraModel:
    """A camera from a ROS ``camera_info`` YAML (camera_calibration_parsers layout)."""
    dist = _ros_matrix(doc.get("distortion_coefficients", []), f"{where}: distortion_coefficients")
    model, dist = distortion_model(str(doc.get("distortion_model", "")), dist, where)
    K = _ros_matrix(doc["camera_matrix"], f"{where}: camera_matrix")
    return build(camera_id, doc.get("image_width"), doc.get("image_height"), K, model, dist, where)


def camera_from_opencv(
    camera_id: str, path: Path, *, image_size: Callable[[str], tuple[int, int]] | None = None
) -> CameraModel:
    """A camera from OpenCV FileStorage (``camera_matrix`` / ``K``, ``distortion_coefficients`` / ``D``).

    The model is the file's ``distortion_model`` entry when it has one (the
    only way to mark ``cv2.fisheye`` results, whose 4 coefficients look like a
    short ``plumb_bob``); otherwise 8 coefficients are ``rational_polynomial``
    and 4 or 5 are ``plumb_bob``. Without ``image_width`` / ``image_height``
    the size is ``image_size(camera_id)`` (the camera's images), when given.

    Raises
    ------
    InputError
        If OpenCV cannot parse the file (its error in one line) or a field is missing.
    """
    import cv2

    where = str(path)
    try:
        storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_FORMAT_AUTO)
    except (cv2.error, SystemError) as err:  # the Python binding wraps a parse error in a SystemError
        cause = err.__cause__ if isinstance(err, SystemError) and err.__cause__ else err
        detail = " ".join(str(cause).split("error:", 1)[-1].split())
        raise InputError(f"{where}: not an OpenCV FileStorage file ({detail})") from err
    try:
        if not storage.isOpened():
            raise InputError(f"{where}: not an OpenCV FileStorage file")

        def node(*names: str):
            for name in names:
                n = storage.getNode(name)
                if not n.empty():
                    return n
            return None

        try:
            K_node = node("camera_matrix", "K", "cameraMatrix")
            D_node = node("distortion_coefficients", "D", "dist_coeffs", "distCoeffs")
            w_node, h_node = node("image_width", "width"), node("image_height", "height")
            if K_node is None or K_node.mat() is None:
                raise InputError(f"{where}: expected a camera_matrix (K, cameraMatrix) matrix")
            if w_node is not None and h_node is not None:
                width, height = w_node.real(), h_node.real()
            elif image_size is not None:
                width, height = image_size(camera_id)
            else:
                raise InputError(f"{where}: expected camera_matrix, image_width and image_height")
            K = K_node.mat()
            dist = np.zeros(0) if D_node is None or D_node.mat() is None else D_node.mat().ravel()
            model_node = node("distortion_model")
            name = (
                model_node.string()
                if model_node is not None
                else {8: "rational_polynomial", 12: "thin_prism"}.get(dist.size, "plumb_bob")
            )
        except cv2.error as err:
            raise InputError(f"{where}: malformed OpenCV FileStorage ({' '.join(str(err).split())})") from err
    finally:
        storage.release()
    model, dist = distortion_model(name, np.asarray(dist, dtype=float), where)
    return build(camera_id, width, height, K, model, dist, where)
