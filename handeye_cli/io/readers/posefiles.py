"""A folder's ``poses.yaml`` / ``poses.csv`` (folder.py's generic and our layouts).

``poses.csv`` holds one pose per row in a controller's convention (``controllers.py``), named by
``pose_format`` or told by its header; a first row with any non-number is the header.
``poses.yaml`` holds ``{base_frame, flange_frame, poses: [{stamp_ns, base_T_flange}]}``
(``base_T_flange`` as ``{translation_m, quat_xyzw}`` or 4x4), or, with a ``format`` key, rows of
controller values: ``poses: [{stamp_ns, values: [...]}]`` or plain lists.
"""

from __future__ import annotations

import csv
import io
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from handeye_cli import model
from handeye_cli.errors import InputError
from handeye_cli.io import yaml_codec
from handeye_cli.io.artefact import read_bytes
from handeye_cli.io.readers.controllers import GENERIC_COLUMNS, PRESETS, poses_from_controller, preset_for

_STAMP_COLUMNS = {"stamp_ns": 1, "time_s": 1_000_000_000}


@dataclass
class PoseTable:
    """Poses of one file: translations in ``unit`` (as the format declares them), stamps if given."""

    T: np.ndarray  # (M, 4, 4), translations in `unit`
    unit: str  # key of controllers.LENGTH_UNITS
    stamps_ns: list[int] | None  # None: the file gives none
    frames: tuple[str, str] = ("base", "flange")


def load_yaml(path: Path) -> dict:
    return yaml_codec.load(read_bytes(path), str(path))


def numbers(cells: list, where: str) -> list[float]:
    try:
        return [float(cell) for cell in cells]
    except (TypeError, ValueError) as err:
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


def _controller_poses(rows: np.ndarray, pose_format: str | dict, where: str) -> tuple[np.ndarray, str]:
    """Poses with translations back in the preset's own unit, and that unit."""
    from handeye_cli.io.readers.controllers import LENGTH_UNITS

    if isinstance(pose_format, dict):
        options = dict(pose_format)
        preset = str(options.pop("preset", "generic"))
    else:
        preset, options = pose_format, {}
    try:
        T = poses_from_controller(rows, preset, **options)
        unit = preset_for(preset, **options).length_unit
    except InputError as err:
        raise InputError(f"{where}: {err}") from err
    T[:, :3, 3] /= LENGTH_UNITS[unit]
    return T, unit


def _stamps(stamps: list, count: int, path: Path) -> list[int] | None:
    if not stamps:
        return None
    if len(stamps) != count or not all(
        isinstance(s, int | np.integer) and not isinstance(s, bool) for s in stamps
    ):
        raise InputError(f"{path}: give every pose an integer stamp_ns, or none")
    return [int(s) for s in stamps]


def read_pose_yaml(path: Path) -> PoseTable:
    doc = load_yaml(path)
    frames = (str(doc.get("base_frame", "base")), str(doc.get("flange_frame", "flange")))
    entries = doc.get("poses")
    if not isinstance(entries, list) or not entries:
        raise InputError(f"{path}: expected a non-empty list under 'poses'")
    stamps: list[int] = []
    if "format" in doc:
        rows = []
        for i, entry in enumerate(entries):
            values = entry.get("values") if isinstance(entry, dict) else entry
            rows.append(numbers(values if isinstance(values, list) else [values], f"{path}: poses[{i}]"))
            if isinstance(entry, dict) and "stamp_ns" in entry:
                stamps.append(entry["stamp_ns"])
        T, unit = _controller_poses(np.array(rows, dtype=float), doc["format"], str(path))
    else:
        mats = []
        for i, entry in enumerate(entries):
            where = f"{path}: poses[{i}]"
            if not isinstance(entry, dict) or "base_T_flange" not in entry:
                raise InputError(f"{where}: expected base_T_flange (or a 'format' key for controller rows)")
            mats.append(model.pose_from_dict(entry["base_T_flange"], f"{where}.base_T_flange"))
            if "stamp_ns" in entry:
                stamps.append(entry["stamp_ns"])
        T, unit = np.array(mats), "m"
    return PoseTable(T, unit, _stamps(stamps, len(T), path), frames)


def read_pose_csv(path: Path, pose_format: str | dict | None) -> PoseTable:
    text = read_bytes(path).decode("utf-8-sig")
    rows = [row for row in csv.reader(io.StringIO(text)) if any(cell.strip() for cell in row)]
    if not rows:
        raise InputError(f"{path}: no rows")
    first = [cell.strip() for cell in rows[0]]
    has_header = any(not re.fullmatch(r"[-+0-9.eE]+", cell) for cell in first)
    body = rows[1:] if has_header else rows
    table = np.array([numbers(row, f"{path}: row {i + 1 + has_header}") for i, row in enumerate(body)])
    if table.size == 0:
        raise InputError(f"{path}: no pose rows")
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
    T, unit = _controller_poses(values, pose_format, str(path))
    return PoseTable(T, unit, _stamps(stamps, len(T), path))
