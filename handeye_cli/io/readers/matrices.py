"""Robot poses as text files of 4x4 matrices, and the length unit of robot pose translations.

Two forms, as labs' scripts write them:

* one file per pose (``poses/pose_000.txt``, as ``np.savetxt`` writes a 4x4), paired with the images
  by the number in the file names;
* all poses in one file, one 4x4 after the other (blank lines, or label lines such as ``Pose 3:``,
  between them, or none), often after a line holding their count; paired with the images by order.

Rows may carry brackets, commas or semicolons (``[ a, b, c, d ];``); ``#`` and ``%`` start
comments. A line of 16 numbers is a row-major 4x4, a line of 12 a 3x4 without its last row; a 4x4
stored transposed (translation in the last row) is read and said so.

Which unit the translations are in is rarely written down: :func:`length_unit` reads it from their
magnitudes where that is unambiguous (module constants) and otherwise asks for ``--length-unit``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from handeye_cli.core import se3
from handeye_cli.errors import InputError
from handeye_cli.io.artefact import read_bytes
from handeye_cli.io.readers.controllers import LENGTH_UNITS

#: Suffixes of pose text files.
TEXT_SUFFIXES = (".txt", ".dat")
#: Folders, in order, where pose files are looked for (then the folder itself).
POSE_FOLDERS = ("poses", "robot_poses", "pose")
#: Larger text files are not pose files (and are not read to find out).
_MAX_BYTES = 4_000_000

# The length unit from magnitudes. A flange's distance from the robot's base over a whole session:
# at least this far (20 m, beyond any arm's or gantry's reach), the numbers are millimetres ...
MM_IF_LARGEST_AT_LEAST = 20.0
# ... at most this far, they are metres (read as mm, every pose would lie within 5 mm of the base
# origin, too little motion to calibrate from). Between the two, the unit must be told.
M_IF_LARGEST_AT_MOST = 5.0

_NUMBER = re.compile(r"^[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?$")
_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])


@dataclass
class Matrices:
    """The matrices of one file and what was noticed reading them."""

    T: np.ndarray  # (N, 4, 4), as stored (units untouched)
    notes: list[str] = field(default_factory=list)


def _rows(text: str) -> list[list[float] | None]:
    """Each line as its numbers, or None for a blank, comment or label line."""
    out: list[list[float] | None] = []
    for line in text.splitlines():
        line = re.split(r"[#%]", line, maxsplit=1)[0]
        tokens = re.sub(r"[\[\](){},;]", " ", line).split()
        if tokens and all(_NUMBER.match(t) for t in tokens):
            out.append([float(t) for t in tokens])
        else:
            out.append(None)
    return out


def _block_matrices(block: list[list[float]], where: str, notes: list[str]) -> list[np.ndarray]:
    widths = {len(r) for r in block}
    if len(widths) != 1:
        raise InputError(f"{where}: rows of {sorted(widths)} numbers in one block; expected 4x4 matrices")
    width = widths.pop()
    rows = np.array(block, dtype=float)
    if width == 16:
        return list(rows.reshape(-1, 4, 4))
    if width == 12:
        return [np.vstack([r.reshape(3, 4), _LAST_ROW]) for r in rows]
    if width != 4:
        raise InputError(f"{where}: rows of {width} numbers; expected 4x4 matrices (rows of 4)")
    n = len(rows)
    if n % 4 == 0:
        mats = rows.reshape(-1, 4, 4)
        last_rows = np.abs(mats[:, 3] - _LAST_ROW).max(axis=1) <= 1e-6
        if np.all(last_rows):
            return list(mats)
        transposed = (np.abs(mats[:, :3, 3]).max(axis=1) <= 1e-6) & (np.abs(mats[:, 3, 3] - 1) <= 1e-6)
        if np.all(transposed):
            notes.append("matrices stored transposed (translation in the last row); read as such")
            return list(np.swapaxes(mats, 1, 2))
    if n % 3 == 0:
        return [np.vstack([m, _LAST_ROW]) for m in rows.reshape(-1, 3, 4)]
    raise InputError(
        f"{where}: a block of {n} rows of 4 numbers is not a sequence of 4x4 matrices with last row 0 0 0 1"
    )


def parse_matrices(text: str, where: str) -> Matrices:
    """Every 4x4 matrix of a text file (module docstring), with its leading count checked.

    Raises
    ------
    InputError
        If the numbers do not form 4x4 matrices, or their count differs from the count line.
    """
    rows = _rows(text)
    blocks: list[list[list[float]]] = [[]]
    for row in rows:
        if row is None:
            if blocks[-1]:
                blocks.append([])
        else:
            blocks[-1].append(row)
    blocks = [b for b in blocks if b]
    notes: list[str] = []
    count = None
    if blocks and len(blocks[0][0]) == 1:
        value = blocks[0][0][0]
        if value != int(value) or value < 0:
            raise InputError(f"{where}: first number {value:g} is not a count of matrices")
        count = int(value)
        blocks[0] = blocks[0][1:]
        blocks = [b for b in blocks if b]
    mats: list[np.ndarray] = []
    for block in blocks:
        mats.extend(_block_matrices(block, where, notes))
    if not mats:
        raise InputError(f"{where}: no 4x4 matrices")
    if count is not None and count != len(mats):
        raise InputError(f"{where}: the first line says {count} matrices, the file holds {len(mats)}")
    return Matrices(np.array(mats), notes)


def read_matrices(path: Path) -> Matrices:
    """:func:`parse_matrices` of a file."""
    try:
        text = read_bytes(path).decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputError(f"{path}: not a text file ({err})") from err
    return parse_matrices(text, str(path))


def _try_matrices(path: Path) -> Matrices | None:
    try:
        if path.stat().st_size > _MAX_BYTES:
            return None
        return read_matrices(path)
    except InputError:
        return None


@dataclass
class PoseFiles:
    """The 4x4 pose files of a folder: numbered files (one pose each), or one file of several."""

    folder: Path
    numbered: dict[int, Path] = field(default_factory=dict)  # number in the name -> file
    single: Path | None = None
    pattern: str = ""  # e.g. "pose_*.txt", for messages


def _last_number(stem: str) -> tuple[str, int] | None:
    found = list(re.finditer(r"[0-9]+", stem))
    if not found:
        return None
    m = found[-1]
    return stem[: m.start()] + "*" + stem[m.end() :], int(m.group())


def find_pose_files(root: Path) -> PoseFiles | None:
    """The 4x4 pose files of a recording folder, or None if it has none.

    Looked for in ``poses/`` (``robot_poses/``, ``pose/``), else in the folder: the largest group of
    numbered text files holding one matrix each (``pose_*.txt``), else the one text file holding
    several matrices.

    Raises
    ------
    InputError
        If two groups of numbered files, or several files of several matrices, are equally likely
        (the message lists them), or two files share a number.
    """
    folders = [root / name for name in POSE_FOLDERS if (root / name).is_dir()] + [root]
    for folder in folders:
        groups: dict[str, dict[int, Path]] = {}
        multi: list[Path] = []
        for path in sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in TEXT_SUFFIXES):
            mats = _try_matrices(path)
            if mats is None:
                continue
            numbered = _last_number(path.stem)
            if len(mats.T) == 1 and numbered is not None:
                key, n = numbered
                group = groups.setdefault(key + path.suffix, {})
                if n in group:
                    raise InputError(f"{folder}: {group[n].name} and {path.name} both carry number {n}")
                group[n] = path
            elif len(mats.T) > 1:
                multi.append(path)
        groups = {k: g for k, g in groups.items() if len(g) >= 2}
        if groups:
            ranked = sorted(groups.items(), key=lambda kv: -len(kv[1]))
            if len(ranked) > 1 and len(ranked[1][1]) == len(ranked[0][1]):
                listed = ", ".join(f"{k} ({len(g)})" for k, g in ranked)
                raise InputError(f"{folder}: several groups of numbered 4x4 pose files ({listed}); keep one")
            pattern, numbered_files = ranked[0]
            return PoseFiles(folder=folder, numbered=dict(sorted(numbered_files.items())), pattern=pattern)
        if len(multi) > 1:
            raise InputError(
                f"{folder}: several files of 4x4 matrices ({', '.join(p.name for p in multi)}); keep the "
                "robot poses' alone"
            )
        if multi:
            return PoseFiles(folder=folder, single=multi[0], pattern=multi[0].name)
    return None


def length_unit(translations: np.ndarray, where: str) -> tuple[str, str]:
    """The unit of robot pose translations from their magnitudes: ``(unit, why)``.

    Raises
    ------
    InputError
        When the largest distance from the base lies between the two bounds (module constants):
        the message asks for ``--length-unit``.
    """
    largest = float(np.max(np.linalg.norm(translations, axis=-1))) if len(translations) else 0.0
    if largest >= MM_IF_LARGEST_AT_LEAST:
        why = f"beyond {MM_IF_LARGEST_AT_LEAST:g} m no robot reaches"
        return "mm", f"read as mm (largest translation {largest:.4g}; {why}); pass --length-unit m if not"
    if largest <= M_IF_LARGEST_AT_MOST:
        why = f"as mm every pose would lie within {M_IF_LARGEST_AT_MOST:g} mm of the base"
        return "m", f"read as m (largest translation {largest:.4g}; {why}); pass --length-unit mm if not"
    raise InputError(
        f"{where}: robot translations reach {largest:.4g}, which could be m or mm; pass --length-unit m or mm"
    )


def check_declared_unit(translations: np.ndarray, unit: str, where: str) -> None:
    """Refuse translations whose magnitudes contradict their declared unit (the message names the flag)."""
    largest = float(np.max(np.linalg.norm(translations, axis=-1))) if len(translations) else 0.0
    in_m = largest * LENGTH_UNITS[unit]
    if in_m >= MM_IF_LARGEST_AT_LEAST:
        raise InputError(
            f"{where}: robot translations reach {largest:.4g} {unit} ({in_m:.4g} m, beyond any robot); "
            "they look like mm: pass --length-unit mm"
        )
    if unit == "mm" and largest <= M_IF_LARGEST_AT_MOST and largest > 0:
        raise InputError(
            f"{where}: robot translations are all within {largest:.4g} mm of the base; they look like m: "
            "pass --length-unit m"
        )


def to_base_T_flange(T: np.ndarray, robot_poses: str | None, where: str) -> np.ndarray:
    """Validated rigid ``base_T_flange`` from poses as stored (``flange_T_base`` inverted)."""
    T = se3.check_se3(np.asarray(T, dtype=float), where)
    if robot_poses in (None, "base_T_flange"):
        return T
    if robot_poses == "flange_T_base":
        return se3.invert_T(T)
    raise InputError(f"--robot-poses {robot_poses!r}: expected base_T_flange or flange_T_base")
