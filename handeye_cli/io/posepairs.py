"""The plain pose-pair table (YAML or CSV) of pose-pairs.md, read into a pose set.

Data from other tools arrives as a table of ``base_T_flange`` and
``cam_T_target`` per pair. Reading it gives the same ``poseset`` document
that `filter` and `simulate --emit poseset` write, so `solve` sees one
format.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from handeye_cli.errors import InputError
from handeye_cli.model import Configuration, pose_from_dict, pose_to_dict, schema_id

CSV_QUAT_COLUMNS = [
    "stamp",
    *(f"flange_{k}" for k in ("tx", "ty", "tz", "qx", "qy", "qz", "qw")),
    *(f"target_{k}" for k in ("tx", "ty", "tz", "qx", "qy", "qz", "qw")),
]
CSV_MATRIX_COLUMNS = [
    "stamp",
    *(f"flange_m{r}{c}" for r in range(3) for c in range(4)),
    *(f"target_m{r}{c}" for r in range(3) for c in range(4)),
]
_REFERENCE_KEYS = ("base_T_cam", "flange_T_target", "flange_T_cam", "base_T_target")


def is_pose_pair_table(doc: object) -> bool:
    """A YAML mapping with ``pairs:`` and no ``schema:`` key (pose-pairs.md)."""
    return isinstance(doc, dict) and "pairs" in doc and "schema" not in doc


def _frames(base_T_flange: list[np.ndarray], cam_T_target: list[np.ndarray], stamps: list) -> list[dict]:
    frames = []
    for i, (P, C, stamp) in enumerate(zip(base_T_flange, cam_T_target, stamps, strict=True)):
        frame: dict = {"index": i}
        if stamp is not None:
            frame["stamp_ns"] = int(round(float(stamp) * 1e9))
        frame["base_T_flange"] = pose_to_dict(P)
        frame["observations"] = [{"camera_id": "cam0", "cam_T_target": pose_to_dict(C)}]
        frames.append(frame)
    return frames


def _configuration(value: object, override: Configuration | None, source: str) -> Configuration:
    if override is not None:
        return override
    if value is None:
        raise InputError(
            f"{source}: no configuration; add 'configuration: eye_in_hand' or pass --configuration"
        )
    try:
        return Configuration(value)
    except ValueError:
        raise InputError(f"{source}: configuration {value!r}: expected eye_in_hand or eye_to_hand") from None


def poseset_from_table(
    doc: dict, *, source: str, provenance: dict, configuration: Configuration | None = None
) -> dict:
    """Pose set from a YAML pose-pair table (already parsed).

    Raises
    ------
    InputError
        Naming the pair, e.g. ``poses.yaml: pairs[3].cam_T_target: rotation not orthonormal``.
    """
    pairs = doc.get("pairs")
    if not isinstance(pairs, list) or not pairs:
        raise InputError(f"{source}: pairs: expected a non-empty list of pose pairs")
    cfg = _configuration(doc.get("configuration"), configuration, source)
    P, C, stamps = [], [], []
    for i, pair in enumerate(pairs):
        if not isinstance(pair, dict) or "base_T_flange" not in pair or "cam_T_target" not in pair:
            raise InputError(f"{source}: pairs[{i}]: expected base_T_flange and cam_T_target")
        P.append(pose_from_dict(pair["base_T_flange"], f"{source}: pairs[{i}].base_T_flange"))
        C.append(pose_from_dict(pair["cam_T_target"], f"{source}: pairs[{i}].cam_T_target"))
        stamps.append(pair.get("stamp"))
    out: dict = {"schema": schema_id("poseset"), "configuration": cfg.value}
    if doc.get("dof") is not None:
        if doc["dof"] not in (4, 6):
            raise InputError(f"{source}: dof: expected 4 or 6, got {doc['dof']!r}")
        out["dof"] = int(doc["dof"])
    constraints = doc.get("constraints")
    if constraints:
        known = {"target_height_m", "target_z_in_base_m", "camera_z_on_flange_m", "sigma_m", "target_flat"}
        unknown = sorted(set(constraints) - known)
        if unknown:
            raise InputError(
                f"{source}: constraints: unknown key {unknown[0]!r} (known: {', '.join(sorted(known))})"
            )
        out["constraints"] = {k: v for k, v in constraints.items() if v is not None}
    out["frames"] = _frames(P, C, stamps)
    reference = doc.get("reference")
    if reference:
        ref: dict = {}
        for key in _REFERENCE_KEYS:
            if reference.get(key) is not None:
                ref[key] = pose_to_dict(pose_from_dict(reference[key], f"{source}: reference.{key}"))
        if "source" in reference:
            ref["source"] = str(reference["source"])
        out["reference"] = ref
    out["provenance"] = provenance
    return out


def poseset_from_csv(
    data: bytes, *, source: str, provenance: dict, configuration: Configuration | None
) -> dict:
    """Pose set from the CSV form (quaternion or 4x4 columns; metres, seconds)."""
    if configuration is None:
        raise InputError(f"{source}: a CSV pose-pair table has no configuration; pass --configuration")
    try:
        rows = list(csv.reader(io.StringIO(data.decode("utf-8-sig"))))
    except UnicodeDecodeError as err:
        raise InputError(f"{source}: not a UTF-8 text file ({err})") from err
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise InputError(f"{source}: empty CSV file")
    header = [h.strip() for h in rows[0]]
    if header == CSV_QUAT_COLUMNS:
        quat = True
    elif header == CSV_MATRIX_COLUMNS:
        quat = False
    else:
        raise InputError(
            f"{source}: line 1: unknown CSV header; expected {','.join(CSV_QUAT_COLUMNS[:4])},... "
            "or stamp,flange_m00,...,target_m23 (pose-pairs.md)"
        )
    P, C, stamps = [], [], []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(f"{source}: line {line}: expected {len(header)} values, got {len(row)}")
        try:
            values = np.array([float(v) for v in row[1:]])
            stamp = float(row[0]) if row[0].strip() else None
        except ValueError as err:
            raise InputError(f"{source}: line {line}: not a number ({err})") from err
        for name, chunk, out in (
            ("flange", values[: len(values) // 2], P),
            ("target", values[len(values) // 2 :], C),
        ):
            where = f"{source}: line {line} ({name})"
            if quat:
                out.append(
                    pose_from_dict(
                        {"translation_m": chunk[:3].tolist(), "quat_xyzw": chunk[3:].tolist()}, where
                    )
                )
            else:
                out.append(pose_from_dict(np.vstack([chunk.reshape(3, 4), [0, 0, 0, 1]]), where))
        stamps.append(stamp)
    if not P:
        raise InputError(f"{source}: no pose pairs after the header")
    return {
        "schema": schema_id("poseset"),
        "configuration": configuration.value,
        "frames": _frames(P, C, stamps),
        "provenance": provenance,
    }


def read_poses(
    path: Path,
    *,
    provenance: dict,
    configuration: Configuration | None = None,
    kinds: tuple[str, ...] = ("poseset",),
) -> dict:
    """Our artefact of one of ``kinds`` (YAML/MCAP), a YAML pose-pair table or a CSV table (as a pose set)."""
    from handeye_cli.io.artefact import decode_artefact, read_bytes
    from handeye_cli.io.yaml_codec import load as load_yaml

    source = str(path)
    data = read_bytes(path)
    if path.suffix.lower() == ".csv":
        return poseset_from_csv(data, source=source, provenance=provenance, configuration=configuration)
    if not data.startswith(b"\x89MCAP"):
        doc = load_yaml(data, source)
        if is_pose_pair_table(doc):
            return poseset_from_table(doc, source=source, provenance=provenance, configuration=configuration)
    doc = decode_artefact(data, source)
    kind = doc["schema"].split("/")[1]
    if kind not in kinds:
        raise InputError(f"{source}: expected {' or '.join(kinds)}, got a {kind} artefact")
    return doc
