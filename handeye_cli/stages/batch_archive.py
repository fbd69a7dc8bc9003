"""`handeye batch`, the archive: which entries are sessions and what kind of input each holds.

The running of the sessions is :mod:`handeye_cli.stages.batch`.
"""

from __future__ import annotations

import contextlib
import re
from dataclasses import dataclass
from pathlib import Path

from handeye_cli.errors import InputError

#: The stages a session of each kind goes through, in order.
STAGES_FOR = {
    "recording": ("detect", "filter", "solve", "evaluate"),
    "detections": ("filter", "solve", "evaluate"),
    "poseset": ("solve", "evaluate"),
    "pairs": ("solve", "evaluate"),
}
#: Artefacts that sit beside sessions but are none (the simulator's ground truth and objects, results).
NOT_SESSIONS = ("ground_truth", "objects", "scenario", "calibration", "report", "plan", "grasp_targets")
_ARTEFACT_SUFFIXES = (".yaml", ".yml", ".mcap", ".csv", ".json")
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".webp")


@dataclass(frozen=True)
class Session:
    """One session of an archive: its name (the output folder) and the input it is read from."""

    name: str
    path: Path


# --- the archive --------------------------------------------------------------------------------


def sessions_of(archive: Path) -> list[Session]:
    """The sessions of an archive folder (its entries) or of a list file (one path a line).

    Raises
    ------
    InputError
        If the archive is missing, empty, or a list names a path that does not exist or twice
        the same session name.
    """
    if archive.is_dir():
        entries = sorted(p for p in archive.iterdir() if not p.name.startswith("."))
        sessions = [Session(_name(p), p) for p in entries if p.is_dir() or _may_be_session(p)]
    elif archive.is_file():
        sessions = []
        text = archive.read_text(encoding="utf-8", errors="replace")
        for number, line in enumerate(text.splitlines(), 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            path = Path(line) if Path(line).is_absolute() else archive.parent / line
            if not path.exists():
                raise InputError(f"{archive}:{number}: {line}: no such file or folder")
            sessions.append(Session(_name(path), path))
    else:
        raise InputError(f"{archive}: no such archive folder or list file")
    if not sessions:
        raise InputError(f"{archive}: holds no sessions (sub-folders or artefact files)")
    names = [s.name for s in sessions]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"{archive}: two sessions would both write to {twice[0]!r}; rename one")
    return sorted(sessions, key=lambda s: s.name)


def _may_be_session(path: Path) -> bool:
    """A file of the archive folder that is not a companion artefact (ground truth, objects, ...)."""
    if path.suffix.lower() not in _ARTEFACT_SUFFIXES:
        return False
    if path.suffix.lower() in (".yaml", ".yml"):
        with contextlib.suppress(OSError), path.open("rb") as handle:
            head = handle.read(200).decode("utf-8", "replace")
            match = re.search(r"^schema:\s*handeye/([a-z_]+)/", head, re.MULTILINE)
            return not (match and match[1] in NOT_SESSIONS)
    return True


def _name(path: Path) -> str:
    return path.name if path.is_dir() else path.stem


def input_of(session: Session) -> tuple[str, Path]:
    """The kind of a session's input (recording, detections, poseset, pairs) and its path."""
    path = session.path
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.is_file() and not p.name.startswith("."))
        names = {p.name for p in files}
        if {"metadata.yaml", "recording.yaml"} & names or any(
            p.suffix.lower() in _IMAGE_SUFFIXES for p in files
        ):
            return "recording", path
        if any(p.is_dir() for p in path.iterdir()):  # images/ or cam0/ sub-folders
            return "recording", path
        candidates = [p for p in files if p.suffix.lower() in _ARTEFACT_SUFFIXES]
        if len(candidates) != 1:
            found = ", ".join(p.name for p in candidates) or "nothing readable"
            raise InputError(
                f"{path}: expected one recording, detections, pose set or pose-pair table; found {found}"
            )
        path = candidates[0]
    return _kind_of_file(path), path


#: The first line of an artefact as the codec writes it: ``schema: handeye/<kind>/<version>``.
_SCHEMA_LINE = re.compile(rb"schema: handeye/([a-z_]+)/[0-9]+\r?\n")


def _kind_of_file(path: Path) -> str:
    from handeye_cli.io import yaml_codec
    from handeye_cli.io.artefact import decode_artefact, read_bytes

    suffix = path.suffix.lower()
    if suffix in (".csv", ".json"):
        return "pairs"
    data = read_bytes(path)
    if suffix == ".mcap":
        try:
            kind = decode_artefact(data, str(path))["schema"].split("/")[1]
        except InputError:
            return "recording"  # a ROS 2 bag or a Foxglove recording
        return kind if kind in STAGES_FOR else _unusable(path, kind)
    head = _SCHEMA_LINE.match(data[:256])
    if head:  # our artefacts open with their schema: no need to parse the rest (the stage will)
        kind = head[1].decode()
        return kind if kind in STAGES_FOR else _unusable(path, kind)
    doc = yaml_codec.load(data, str(path))
    if isinstance(doc, dict) and "schema" in doc:
        kind = str(doc["schema"]).split("/")[1] if str(doc["schema"]).count("/") == 2 else "?"
        return kind if kind in STAGES_FOR else _unusable(path, kind)
    if isinstance(doc, dict) and ("pairs" in doc or "frameCount" in doc):
        return "pairs"
    raise InputError(f"{path}: neither one of our artefacts nor a pose-pair table")


def _unusable(path: Path, kind: str) -> str:
    raise InputError(
        f"{path}: a {kind} artefact is not a session (expected a recording, detections or poses)"
    )
