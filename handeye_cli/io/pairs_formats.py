"""Pose pairs in the layouts other tools write, found from the file's content (docs/pose-pairs.md).

Each reader returns the poses exactly as the file holds them (a
:class:`RawPairs`); :mod:`handeye_cli.io.posepairs` applies the units and
conventions (flags or what the format states) and builds the pose set.

* our YAML table (``pairs:``) and CSV table (header ``stamp,flange_tx,...``);
* camodocal's OpenCV FileStorage YAML (``%YAML:1.0``, ``T1_i``/``T2_i``
  ``!!opencv-matrix``): T1 = base_T_ee, T2 = camera_T_marker;
* MoveIt's ``pose_samples.json``: a list of ``[eef_wrt_world, obj_wrt_sensor]``
  4x4 matrices (base_T_flange, cam_T_target);
* a time-stamped pose stream (ETH-ASL / TUM text: ``t x y z qx qy qz qw`` per
  line, comma or space separated), paired with a second stream by time.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field

import numpy as np

from handeye_cli.core import se3
from handeye_cli.errors import InputError

#: Format names, as the messages print them.
TABLE_YAML = "pose-pair table (YAML)"
TABLE_CSV = "pose-pair table (CSV)"
OPENCV_YAML = "camodocal OpenCV FileStorage YAML (T1_i = base_T_ee, T2_i = camera_T_marker)"
MOVEIT_JSON = "MoveIt pose_samples.json ([eef_wrt_world, obj_wrt_sensor] per sample)"
POSE_STREAM = "time-stamped pose stream (t, x, y, z, qx, qy, qz, qw)"

_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


@dataclass(kw_only=True, eq=False)
class RawPairs:
    """Pose pairs as a file holds them, before units and conventions are applied.

    Attributes
    ----------
    kind : str
        The format, in words.
    robot, camera : ndarray, shape (N, 4, 4)
        Robot and camera poses in the file's units and conventions.
    camera_is : str or None
        What the file's camera poses are (``cam_T_target`` or ``target_T_cam``); None when the
        format does not say.
    stamps_s : list of float or None
        Per pair, seconds.
    stamps_ns : list of int, optional
        Per pair, nanoseconds (streams: exact), used instead of ``stamps_s``.
    configuration : str or None
        As the file states it.
    configuration_hint : str or None
        When the file has no configuration: what the error says to add (our own tables, whose format
        carries it or asks for --configuration); None: found from the data (other tools' formats).
    cov_robot, cov_camera : list of (6, 6) ndarray or None, or None
        Per pair covariance of ``[rotvec rad, translation]`` of the right perturbation
        ``T @ exp_se3(delta)``, in the file's length unit.
    indices : list of int or None
        Frame index per pair (the camera frame of a stream); 0..N-1 when None.
    extra : dict
        ``dof``, ``constraints``, ``reference``, ``dropped`` as decoded from the file.
    notes : list of str
        What the reader found and decided, for the user.
    """

    kind: str
    robot: np.ndarray
    camera: np.ndarray
    camera_is: str | None = "cam_T_target"
    stamps_s: list = field(default_factory=list)
    stamps_ns: list | None = None
    configuration: str | None = None
    configuration_hint: str | None = None
    cov_robot: list | None = None
    cov_camera: list | None = None
    indices: list | None = None
    extra: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)


def _text(data: bytes, source: str) -> str:
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputError(f"{source}: not a UTF-8 text file ({err})") from err


def sniff(data: bytes, suffix: str) -> str:
    """The format of a file from its first bytes: one of the names above, or ``"artefact"``/``"yaml"``."""
    if data.startswith(b"\x89MCAP"):
        return "artefact"
    head = data[:4096].lstrip(b"\xef\xbb\xbf").lstrip()
    if head.startswith(b"%YAML:1.") or b"!!opencv-matrix" in head:
        return OPENCV_YAML
    if head.startswith(b"["):
        return MOVEIT_JSON
    first = next((ln for ln in head.decode("utf-8", "replace").splitlines() if ln.strip()), "")
    cells = [c for c in re.split(r"[,\s]+", first.strip().lstrip("#").strip()) if c]
    numeric = bool(cells) and all(_NUMBER.match(c) for c in cells)
    if suffix.lower() == ".csv" or numeric:
        # a stream has 8 columns (t, x, y, z, qx, qy, qz, qw), our table 15 or 25 under a header
        return POSE_STREAM if len(cells) == 8 else TABLE_CSV
    return "yaml"


# --- camodocal: OpenCV FileStorage ---------------------------------------------------------------


def read_opencv_pairs(data: bytes, source: str) -> RawPairs:
    """``T1_i`` (base_T_ee) and ``T2_i`` (camera_T_marker) of handeye_calib_camodocal, metres."""
    import cv2

    text = _text(data, source)
    try:
        fs = cv2.FileStorage(text, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
    except cv2.error as err:
        raise InputError(
            f"{source}: not a readable OpenCV FileStorage file ({' '.join(str(err).split())})"
        ) from None
    try:
        root = fs.root()
        if not root.isMap():
            raise InputError(
                f"{source}: an OpenCV FileStorage file without a top-level map (T1_0, T2_0, ...)"
            )
        keys = set(root.keys())
        count_node = root.getNode("frameCount")
        n = int(count_node.real()) if not count_node.empty() else sum(1 for k in keys if k.startswith("T1_"))
        if n < 1:
            raise InputError(f"{source}: no T1_0/T2_0 matrices (camodocal TransformPairs file expected)")
        robot: list[np.ndarray] = []
        camera: list[np.ndarray] = []
        for i in range(n):
            for name, out in ((f"T1_{i}", robot), (f"T2_{i}", camera)):
                node = root.getNode(name)
                M = None if node.empty() else node.mat()
                if M is None or M.shape != (4, 4):
                    got = "missing" if M is None else f"shape {M.shape}"
                    raise InputError(
                        f"{source}: {name}: expected a 4x4 !!opencv-matrix ({got}; frameCount {n})"
                    )
                out.append(np.asarray(M, dtype=float))
    finally:
        fs.release()
    return RawPairs(
        kind=OPENCV_YAML,
        robot=np.stack(robot),
        camera=np.stack(camera),
        camera_is="cam_T_target",
        stamps_s=[None] * n,
    )


# --- MoveIt: pose_samples.json -------------------------------------------------------------------


def read_moveit_json(data: bytes, source: str) -> RawPairs:
    """``[[eef_wrt_world 4x4, obj_wrt_sensor 4x4], ...]`` (moveit_calibration), metres."""
    try:
        doc = json.loads(_text(data, source))
    except json.JSONDecodeError as err:
        raise InputError(f"{source}: line {err.lineno}: not valid JSON ({err.msg})") from err
    if not isinstance(doc, list) or not doc:
        raise InputError(f"{source}: expected a non-empty list of [eef_wrt_world, obj_wrt_sensor] samples")
    robot, camera = [], []
    for i, sample in enumerate(doc):
        try:
            pair = np.asarray(sample, dtype=float)
        except (TypeError, ValueError):
            pair = None
        if pair is None or pair.shape != (2, 4, 4):
            raise InputError(
                f"{source}: sample {i}: expected two 4x4 matrices [eef_wrt_world, obj_wrt_sensor]"
            )
        robot.append(pair[0])
        camera.append(pair[1])
    return RawPairs(
        kind=MOVEIT_JSON,
        robot=np.stack(robot),
        camera=np.stack(camera),
        camera_is="cam_T_target",
        stamps_s=[None] * len(doc),
    )


# --- time-stamped pose streams -------------------------------------------------------------------


def read_pose_stream(data: bytes, source: str) -> tuple[np.ndarray, np.ndarray]:
    """Stamps (ns, increasing) and poses (N, 4, 4) of a ``t, x, y, z, qx, qy, qz, qw`` text stream.

    Comma or white space separated; lines starting with ``#`` and one
    header line of names are skipped. Quaternions are Hamilton, scalar last.
    """
    rows: list[list[float]] = []
    lines: list[int] = []
    for line_no, line in enumerate(_text(data, source).splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        cells = [c for c in re.split(r"[,\s]+", s) if c]
        if not rows and not all(_NUMBER.match(c) for c in cells):
            continue  # a header of column names
        if len(cells) != 8:
            raise InputError(
                f"{source}: line {line_no}: expected 8 values t, x, y, z, qx, qy, qz, qw, got {len(cells)}"
            )
        try:
            rows.append([float(c) for c in cells])
        except ValueError as err:
            raise InputError(f"{source}: line {line_no}: not a number ({err})") from err
        lines.append(line_no)
    if len(rows) < 2:
        raise InputError(f"{source}: a pose stream needs at least 2 rows of t, x, y, z, qx, qy, qz, qw")
    a = np.asarray(rows)
    if not np.all(np.isfinite(a)):
        bad = lines[int(np.flatnonzero(~np.all(np.isfinite(a), axis=1))[0])]
        raise InputError(f"{source}: line {bad}: non-finite value (NaN or inf)")
    norms = np.linalg.norm(a[:, 4:8], axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-3):
        k = int(np.argmax(np.abs(norms - 1.0)))
        raise InputError(
            f"{source}: line {lines[k]}: quaternion norm is {norms[k]:.6g}, expected 1; order qx, qy, qz, qw?"
        )
    stamps = np.round(a[:, 0] * 1e9).astype(np.int64)
    back = np.flatnonzero(np.diff(stamps) <= 0)
    if back.size:
        raise InputError(f"{source}: line {lines[back[0] + 1]}: stamps must increase")
    T = se3.make_T(se3.matrix_from_quat_xyzw(a[:, 4:8] / norms[:, None]), a[:, 1:4])
    return stamps, T
