"""Writers of calibrated cameras, in the forms other tools read without conversion (docs/intrinsics.md).

* ``opencv``: OpenCV FileStorage YAML (or XML by suffix), the keys OpenCV's calibration sample
  writes (``camera_matrix``, ``distortion_coefficients``, ``image_width``, ``image_height``) plus
  ``rms_px``, ``distortion_model`` (so a fisheye's 4 coefficients are not read as plumb_bob),
  ``sigma_method``, ``corner_sigma_px``, ``sigma_*`` (1-sigma of each parameter) and, for a rig
  camera, ``cam0_T_cam`` (4x4, m);
* ``ros``: ROS ``camera_info`` YAML (camera_calibration_parsers layout) plus ``rms_px``,
  ``corner_sigma_px``, ``sigma_method`` and ``sigma`` (extra keys, which camera_calibration_parsers'
  ``readCalibrationYml`` ignores: it looks its keys up by name), after a comment saying so;
* ``ours``: ``cameras.yaml`` (``{cameras: [{camera_id, width_px, height_px, K, distortion_model,
  dist, cam0_T_cam, ...}]}``), every camera of a rig in one file.

``io/readers/cameras.py`` and ``intrinsics.py`` read all three back (``detect --intrinsics``).
A rig written as ``opencv`` or ``ros`` gives one file per camera, ``cam<N>_<name>`` beside the
named one, which is how a folder recording names per-camera intrinsics.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from handeye_cli.errors import InputError

FORMATS = ("opencv", "ros", "ours")
#: ROS ``distortion_model`` names of our models (thin_prism has none in ROS).
ROS_MODELS = {
    "plumb_bob": "plumb_bob",
    "rational_polynomial": "rational_polynomial",
    "equidistant": "equidistant",
}

#: Keys written into a ROS camera_info file beside camera_calibration_parsers' own.
ROS_EXTRA = ("rms_px", "corner_sigma_px", "sigma_method", "sigma")
SIGMA_COMMENT = (
    "sigma: 1-sigma of each parameter (px for fx fy cx cy) at the estimated corner noise, "
    "by sigma_method (handeye docs/intrinsics.md)"
)


def format_of(path: Path, option: str | None) -> str:
    """The output format: ``option``, else from the file name (``cameras*`` ours, ``*camera_info*`` /
    ``*ros*`` ros, anything else OpenCV FileStorage)."""
    if option is not None:
        if option not in FORMATS:
            raise InputError(f"--format {option}: expected one of {', '.join(FORMATS)}")
        return option
    name = path.name.lower()
    if name.startswith("cameras"):
        return "ours"
    if "camera_info" in name or "ros" in name.split(".")[0].split("_"):
        return "ros"
    return "opencv"


def _check_suffix(path: Path, fmt: str) -> None:
    allowed = (".yaml", ".yml", ".xml") if fmt == "opencv" else (".yaml", ".yml")
    if path.suffix.lower() not in allowed:
        raise InputError(f"{path}: a {fmt} camera file must end in {' or '.join(allowed)}")


def opencv_bytes(cam: dict, suffix: str = ".yaml") -> bytes:
    """One camera as OpenCV FileStorage text (YAML, or XML for ``.xml``)."""
    import cv2

    storage = cv2.FileStorage(
        f"camera{suffix}",
        cv2.FILE_STORAGE_WRITE
        | cv2.FILE_STORAGE_MEMORY
        | (cv2.FILE_STORAGE_FORMAT_XML if suffix == ".xml" else cv2.FILE_STORAGE_FORMAT_YAML),
    )
    storage.write("camera_id", cam["camera_id"])
    storage.write("image_width", int(cam["width_px"]))
    storage.write("image_height", int(cam["height_px"]))
    storage.write("camera_matrix", np.asarray(cam["K"], dtype=float))
    storage.write("distortion_model", cam["distortion_model"])
    storage.write("distortion_coefficients", np.asarray(cam["dist"], dtype=float).reshape(1, -1))
    storage.write("rms_px", float(cam["rms_px"]))
    if "sigma" in cam:
        storage.writeComment(SIGMA_COMMENT)
        if "sigma_method" in cam:
            storage.write("sigma_method", str(cam["sigma_method"]))
        if "corner_sigma_px" in cam:
            storage.write("corner_sigma_px", float(cam["corner_sigma_px"]))
    for name, value in cam.get("sigma", {}).items():
        storage.write(f"sigma_{name}", float(value))
    if "cam0_T_cam_matrix" in cam:
        storage.write("cam0_T_cam", np.asarray(cam["cam0_T_cam_matrix"], dtype=float))
    return storage.releaseAndGetString().encode()


def ros_doc(cam: dict) -> dict:
    """One camera as a ROS ``camera_info`` YAML mapping.

    The keys camera_calibration_parsers reads (it looks each up by name and ignores the rest), then
    ``rms_px``, ``sigma_method`` and ``sigma`` (a mapping, our ``cameras.yaml`` names) when known.
    """
    model = cam["distortion_model"]
    if model not in ROS_MODELS:
        raise InputError(
            f"distortion model {model!r} has no ROS camera_info name ({', '.join(ROS_MODELS)}); "
            "write OpenCV FileStorage or cameras.yaml"
        )
    K = np.asarray(cam["K"], dtype=float)
    dist = [float(v) for v in cam["dist"]]
    P = np.hstack([K, np.zeros((3, 1))])
    return {
        "image_width": int(cam["width_px"]),
        "image_height": int(cam["height_px"]),
        "camera_name": cam["camera_id"],
        "camera_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in K.ravel()]},
        "distortion_model": ROS_MODELS[model],
        "distortion_coefficients": {"rows": 1, "cols": len(dist), "data": dist},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in np.eye(3).ravel()]},
        "projection_matrix": {"rows": 3, "cols": 4, "data": [float(v) for v in P.ravel()]},
        **{k: cam[k] for k in ROS_EXTRA if k in cam},
    }


def ros_bytes(cam: dict) -> bytes:
    """``ros_doc`` as YAML, after a comment saying what the extra keys are."""
    from handeye_cli.io import yaml_codec

    body = yaml_codec.dump(ros_doc(cam))
    return (f"# {SIGMA_COMMENT}\n".encode() if "sigma" in cam else b"") + body


def _ours_entry(cam: dict) -> dict:
    return {k: v for k, v in cam.items() if k != "cam0_T_cam_matrix"}


def camera_paths(path: Path, fmt: str, camera_ids: list[str]) -> dict[str, Path]:
    """Where each camera goes: ``path`` for one camera or ``ours``, else ``cam<N>_<name>`` beside it."""
    if fmt == "ours" or len(camera_ids) == 1:
        return {cid: path for cid in camera_ids}
    return {cid: path.with_name(f"{cid}_{path.name}") for cid in camera_ids}


def encode_cameras(path: Path, cameras: list[dict], fmt: str) -> dict[Path, bytes]:
    """The bytes of every file to write, by path (nothing written yet).

    ``cameras`` are entries as in our ``cameras.yaml`` (``convert.camera_to_dict``) with
    ``rms_px``, ``sigma`` and, for a rig camera, ``cam0_T_cam`` and ``cam0_T_cam_matrix``.
    """
    from handeye_cli.io import yaml_codec

    _check_suffix(path, fmt)
    if fmt == "ours":
        return {path: yaml_codec.dump({"cameras": [_ours_entry(c) for c in cameras]})}
    paths = camera_paths(path, fmt, [c["camera_id"] for c in cameras])
    out = {}
    for cam in cameras:
        p = paths[cam["camera_id"]]
        out[p] = opencv_bytes(cam, p.suffix.lower()) if fmt == "opencv" else ros_bytes(cam)
    return out


def write_cameras(path: Path, cameras: list[dict], fmt: str) -> list[Path]:
    """Encode every file first, then write each atomically; returns the paths written."""
    from handeye_cli.io.artefact import atomic_write_bytes

    files = encode_cameras(path, cameras, fmt)
    for p, data in files.items():
        atomic_write_bytes(p, data)
    return list(files)


def coverage_png(coverage: list[dict]) -> bytes:
    """Where the corners fell in each camera's image, and the spread of board tilts.

    ``coverage``: per camera ``{camera_id, width_px, height_px, corners_px (N, 2),
    tilts_deg (V,), empty_cells [(i, j)], grid (cols, rows)}``.
    """
    from handeye_cli.io.plots import _new_figure, _styled

    def draw():
        n = len(coverage)
        fig = _new_figure((9.0, 3.6 * n))
        for k, c in enumerate(coverage):
            ax = fig.add_subplot(n, 2, 2 * k + 1)
            w, h = c["width_px"], c["height_px"]
            cols, rows = c["grid"]
            for i, j in c["empty_cells"]:
                ax.add_patch(_rect((i * w / cols, j * h / rows), w / cols, h / rows))
            uv = np.asarray(c["corners_px"]).reshape(-1, 2)
            ax.plot(uv[:, 0], uv[:, 1], ".", ms=1.5, color="tab:blue")
            ax.set_xlim(-0.5, w - 0.5)
            ax.set_ylim(h - 0.5, -0.5)
            ax.set_aspect("equal")
            ax.set_title(f"{c['camera_id']}: {len(uv)} corners; red: no corner", fontsize=9)
            ax.set_xlabel("u [px]")
            ax.set_ylabel("v [px]")
            ax2 = fig.add_subplot(n, 2, 2 * k + 2)
            ax2.hist(c["tilts_deg"], bins=np.arange(0, 91, 5), color="tab:green")
            ax2.set_xlabel("board tilt to the optical axis [deg]")
            ax2.set_ylabel("views")
            ax2.set_title(f"{c['camera_id']}: {len(c['tilts_deg'])} views", fontsize=9)
        fig.tight_layout()
        return fig

    return _styled(draw)


def _rect(xy, w, h):
    from matplotlib.patches import Rectangle

    return Rectangle(xy, w, h, color="tab:red", alpha=0.25, lw=0)
