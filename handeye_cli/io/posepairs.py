"""Pose pairs from other tools (our YAML/CSV table, camodocal, MoveIt, two pose streams) as a pose set.

Data from other tools arrives as ``base_T_flange`` and ``cam_T_target`` per
pair, in the layout of the tool that wrote it (docs/pose-pairs.md). The
format is found from the content (:mod:`handeye_cli.io.pairs_formats`), the
units and directions from the flags or the data
(:mod:`handeye_cli.io.pairs_conventions`), and reading gives the same
``poseset`` document that `filter` and `simulate --emit poseset` write, so
`solve` sees one format.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from handeye_cli.errors import InputError
from handeye_cli.io import pairs_formats as fmt
from handeye_cli.io.pairs_conventions import check_cov, convert, find_configuration, length_scale
from handeye_cli.io.posepairs_frames import _frames, gc_paused, pose_set_view  # noqa: F401 (re-exported)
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
_CONSTRAINT_KEYS = {"target_height_m", "target_z_in_base_m", "camera_z_on_flange_m", "sigma_m", "target_flat"}


@dataclass(frozen=True, kw_only=True)
class PairOptions:
    """The command line's reading of pose-pair inputs (None: the format's own, or found from the data).

    Attributes
    ----------
    length_unit : {"m", "mm"} or None
        Unit of the translations, robot and camera (``--length-unit``).
    camera_length_unit : {"m", "mm"} or None
        Unit of the camera translations when it differs (``--camera-length-unit``).
    robot_poses : {"base_T_flange", "flange_T_base"} or None
        What the file's robot poses are (``--robot-poses``); base_T_flange when None.
    camera_poses_are : {"cam_T_target", "target_T_cam"} or None
        What the file's camera poses are (``--camera-poses-are``).
    camera_poses : Path or None
        The camera pose stream, when the input is the robot's stream (``--camera-poses``).
    every, min_motion_deg, min_motion_mm, max_dt_ms, time_offset_ms
        Pairing of two streams (:class:`handeye_cli.io.pose_streams.StreamOptions`).
    """

    length_unit: str | None = None
    camera_length_unit: str | None = None
    robot_poses: str | None = None
    camera_poses_are: str | None = None
    camera_poses: Path | None = None
    every: int | None = None
    min_motion_deg: float | None = None
    min_motion_mm: float | None = None
    max_dt_ms: float | None = None
    time_offset_ms: float | None = None

    @classmethod
    def from_params(cls, params: dict) -> PairOptions:
        """The options among a command's parameters (typer's ``ctx.params``), by name."""
        return cls(**{f.name: params.get(f.name) for f in fields(cls)})

    def given(self) -> list[str]:
        """The options set, as flags."""
        return ["--" + f.name.replace("_", "-") for f in fields(self) if getattr(self, f.name) is not None]


def is_pose_pair_table(doc: object) -> bool:
    """A YAML mapping with ``pairs:`` and no ``schema:`` key (docs/pose-pairs.md)."""
    return isinstance(doc, dict) and "pairs" in doc and "schema" not in doc


def _value(option: object) -> str | None:
    return None if option is None else str(getattr(option, "value", option))


def convert_sides(
    raw: fmt.RawPairs, options: PairOptions, source: str
) -> tuple[np.ndarray, list | None, np.ndarray, list | None, list[str]]:
    """Robot and camera poses in metres as base_T_flange and cam_T_target, covariances carried."""
    notes: list[str] = []
    robot_is = _value(options.robot_poses) or "base_T_flange"
    if robot_is not in ("base_T_flange", "flange_T_base"):
        raise InputError(f"{source}: --robot-poses {robot_is!r}: expected base_T_flange or flange_T_base")
    camera_is = _value(options.camera_poses_are) or raw.camera_is
    if camera_is is None:
        raise InputError(
            f"{source}: the file does not say which way its camera poses go; "
            "pass --camera-poses-are cam_T_target or --camera-poses-are target_T_cam"
        )
    if camera_is not in ("cam_T_target", "target_T_cam"):
        raise InputError(f"{source}: --camera-poses-are {camera_is!r}: expected cam_T_target or target_T_cam")
    unit = _value(options.length_unit)
    s_rob, n_rob = length_scale(raw.robot, unit, "robot", source, "--length-unit")
    cam_unit, cam_flag = (
        (_value(options.camera_length_unit), "--camera-length-unit")
        if options.camera_length_unit is not None
        else (unit, "--length-unit")
    )
    s_cam, n_cam = length_scale(raw.camera, cam_unit, "camera", source, cam_flag)
    P, cov_P = convert(raw.robot, raw.cov_robot, s_rob, robot_is == "flange_T_base")
    C, cov_C = convert(raw.camera, raw.cov_camera, s_cam, camera_is == "target_T_cam")
    notes.append(
        f"robot poses read as {robot_is}{' (inverted)' if robot_is != 'base_T_flange' else ''}, "
        f"camera poses as {camera_is}{' (inverted)' if camera_is != 'cam_T_target' else ''}; {n_rob}; {n_cam}"
    )
    return P, cov_P, C, cov_C, notes


def poseset_from_raw(
    raw: fmt.RawPairs,
    *,
    source: str,
    provenance: dict,
    configuration: Configuration | None = None,
    options: PairOptions | None = None,
    log: Callable[[str], None] | None = None,
) -> dict:
    """The pose set of pose pairs as a file holds them, with the options' units and directions applied."""
    options = options or PairOptions()
    P, cov_P, C, cov_C, notes = convert_sides(raw, options, source)
    return build_poseset(raw, P, cov_P, C, cov_C, notes, source, provenance, configuration, log)


def build_poseset(raw, P, cov_P, C, cov_C, notes, source, provenance, configuration, log) -> dict:
    """The pose set of converted poses (metres, base_T_flange, cam_T_target) and what the reader said."""
    notes = [f"{source}: {raw.kind}, {len(P)} pairs", *raw.notes, *notes]
    if configuration is not None:
        cfg = Configuration(configuration)
    elif raw.configuration is not None:
        try:
            cfg = Configuration(raw.configuration)
        except ValueError:
            raise InputError(
                f"{source}: configuration {raw.configuration!r}: expected eye_in_hand or eye_to_hand"
            ) from None
    elif raw.configuration_hint is not None:
        raise InputError(f"{source}: {raw.configuration_hint}")
    else:
        cfg, note = find_configuration(P, C, source)
        notes.append(note)
    out: dict = {"schema": schema_id("poseset"), "configuration": cfg.value}
    for key in ("dof", "constraints"):
        if raw.extra.get(key) is not None:
            out[key] = raw.extra[key]
    out["frames"] = _frames(raw, P, cov_P, C, cov_C)
    if raw.extra.get("dropped"):
        out["dropped"] = raw.extra["dropped"]
    if raw.extra.get("reference"):
        out["reference"] = raw.extra["reference"]
    out["provenance"] = provenance
    if log is not None:
        log(notes[0])
        for note in notes[1:]:
            log(f"  {note}")
    return out


def raw_from_table(doc: dict, source: str) -> fmt.RawPairs:
    """The YAML pose-pair table of docs/pose-pairs.md, poses as written (covariances optional)."""
    pairs = doc.get("pairs")
    if not isinstance(pairs, list) or not pairs:
        raise InputError(f"{source}: pairs: expected a non-empty list of pose pairs")
    P, C, stamps = [], [], []
    cov_P: list[np.ndarray | None] = []
    cov_C: list[np.ndarray | None] = []
    for i, pair in enumerate(pairs):
        if not isinstance(pair, dict) or "base_T_flange" not in pair or "cam_T_target" not in pair:
            raise InputError(f"{source}: pairs[{i}]: expected base_T_flange and cam_T_target")
        P.append(pose_from_dict(pair["base_T_flange"], f"{source}: pairs[{i}].base_T_flange"))
        C.append(pose_from_dict(pair["cam_T_target"], f"{source}: pairs[{i}].cam_T_target"))
        stamps.append(pair.get("stamp"))
        for key, out in (("cov_base_T_flange", cov_P), ("cov_cam_T_target", cov_C)):
            value = pair.get(key)
            out.append(None if value is None else check_cov(value, f"{source}: pairs[{i}].{key}"))
    extra: dict = {}
    if doc.get("dof") is not None:
        if doc["dof"] not in (4, 6):
            raise InputError(f"{source}: dof: expected 4 or 6, got {doc['dof']!r}")
        extra["dof"] = int(doc["dof"])
    constraints = doc.get("constraints")
    if constraints:
        unknown = sorted(set(constraints) - _CONSTRAINT_KEYS)
        if unknown:
            raise InputError(
                f"{source}: constraints: unknown key {unknown[0]!r} "
                f"(known: {', '.join(sorted(_CONSTRAINT_KEYS))})"
            )
        extra["constraints"] = {k: v for k, v in constraints.items() if v is not None}
    reference = doc.get("reference")
    if reference:
        ref: dict = {}
        for key in _REFERENCE_KEYS:
            if reference.get(key) is not None:
                ref[key] = pose_to_dict(pose_from_dict(reference[key], f"{source}: reference.{key}"))
        if "source" in reference:
            ref["source"] = str(reference["source"])
        extra["reference"] = ref
    return fmt.RawPairs(
        kind=fmt.TABLE_YAML,
        robot=np.stack(P),
        camera=np.stack(C),
        stamps_s=stamps,
        configuration=doc.get("configuration"),
        configuration_hint="no configuration; add 'configuration: eye_in_hand' or pass --configuration",
        cov_robot=cov_P if any(c is not None for c in cov_P) else None,
        cov_camera=cov_C if any(c is not None for c in cov_C) else None,
        extra=extra,
    )


def poseset_from_table(
    doc: dict,
    *,
    source: str,
    provenance: dict,
    configuration: Configuration | None = None,
    options: PairOptions | None = None,
    log: Callable[[str], None] | None = None,
) -> dict:
    """Pose set from a YAML pose-pair table (already parsed).

    Raises
    ------
    InputError
        Naming the pair, e.g. ``poses.yaml: pairs[3].cam_T_target: rotation not orthonormal``.
    """
    return poseset_from_raw(
        raw_from_table(doc, source),
        source=source,
        provenance=provenance,
        configuration=configuration,
        options=options,
        log=log,
    )


def raw_from_csv(data: bytes, source: str) -> fmt.RawPairs:
    """The CSV form of the table (quaternion or 4x4 columns; seconds), poses as written."""
    fast = _csv_at_once(data)
    if fast is not None:
        return _csv_pairs(*fast)
    try:
        rows = list(csv.reader(io.StringIO(data.decode("utf-8-sig"))))
    except UnicodeDecodeError as err:
        raise InputError(f"{source}: not a UTF-8 text file ({err})") from err
    except csv.Error as err:
        raise InputError(f"{source}: not readable as CSV ({err})") from err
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
            "or stamp,flange_m00,...,target_m23 (docs/pose-pairs.md), or a pose stream t,x,y,z,qx,qy,qz,qw"
        )
    fast = _csv_poses_fast(rows[1:], len(header), quat)
    if fast is not None:
        return _csv_pairs(*fast)
    P: list[np.ndarray] = []  # row by row, for the message naming the first bad line
    C: list[np.ndarray] = []
    stamps: list[float | None] = []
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
                pose = {"translation_m": chunk[:3].tolist(), "quat_xyzw": chunk[3:].tolist()}
                out.append(pose_from_dict(pose, where))
            else:
                out.append(pose_from_dict(np.vstack([chunk.reshape(3, 4), [0, 0, 0, 1]]), where))
        stamps.append(stamp)
    if not P:
        raise InputError(f"{source}: no pose pairs after the header")
    return _csv_pairs(np.stack(P), np.stack(C), stamps)


def _csv_pairs(P: np.ndarray, C: np.ndarray, stamps: list) -> fmt.RawPairs:
    """The CSV table's pairs ``(P, C)`` (N, 4, 4) and stamps (s, or None), poses as written."""
    return fmt.RawPairs(
        kind=fmt.TABLE_CSV,
        robot=P,
        camera=C,
        stamps_s=stamps,
        configuration_hint="a CSV pose-pair table has no configuration; pass --configuration",
    )


def _csv_at_once(data: bytes) -> tuple | None:
    """A plain numeric CSV table (our header, numbers only) read by numpy in one call, then
    :func:`_csv_poses_fast`; None for anything else (quotes, empty fields, a bad line), which the
    csv module reads row by row and names the line of."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return None
    head, _, body = text.partition("\n")
    header = [h.strip() for h in head.split(",")]
    quat = header == CSV_QUAT_COLUMNS
    if not (quat or header == CSV_MATRIX_COLUMNS) or not body.strip():
        return None
    try:
        values = np.loadtxt(io.StringIO(body), delimiter=",", comments=None, ndmin=2, dtype=float)
    except ValueError:
        return None
    if values.shape[1] != len(header):
        return None
    return _csv_poses_of(values, quat)


def _csv_poses_fast(body: list[list[str]], width: int, quat: bool) -> tuple | None:
    """The CSV table's poses in one go (as ``pose_from_dict`` reads them, row by row); None when any
    row would fail a check (a missing stamp, a bad number or pose), so that the row-by-row reading
    names the line."""
    if not body or any(len(row) != width for row in body):
        return None
    try:
        values = np.array(body, dtype=float)
    except ValueError:
        return None
    return _csv_poses_of(values, quat)


def _csv_poses_of(values: np.ndarray, quat: bool) -> tuple | None:
    """:func:`_csv_poses_fast` of the table's numbers, (rows, 1 + 2 k)."""
    from handeye_cli.core import se3

    stamps, poses = values[:, 0], values[:, 1:]
    if not np.all(np.isfinite(poses)):
        return None
    half = poses.shape[1] // 2
    out = []
    for chunk in (poses[:, :half], poses[:, half:]):
        if quat:
            q = chunk[:, 3:]
            if np.any(np.abs(np.linalg.norm(q, axis=-1) - 1.0) > 1e-3):
                return None
            out.append(se3.make_T(se3.matrix_from_quat_xyzw(q), chunk[:, :3]))
            continue
        R = chunk.reshape(-1, 3, 4)[:, :, :3].copy()
        err = se3.orthonormality_error(R)
        if np.any(err > se3.ORTHO_REFUSE_TOL) or np.any(np.linalg.det(R) < 0):
            return None
        tidy = err > 1e-12  # as check_rotation treats one rotation
        R[tidy] = se3.project_to_SO3(R[tidy])
        out.append(se3.make_T(R, chunk.reshape(-1, 3, 4)[:, :, 3]))
    return out[0], out[1], stamps.tolist()


def poseset_from_csv(
    data: bytes, *, source: str, provenance: dict, configuration: Configuration | None
) -> dict:
    """Pose set from the CSV form (quaternion or 4x4 columns; metres, seconds)."""
    return poseset_from_raw(
        raw_from_csv(data, source), source=source, provenance=provenance, configuration=configuration
    )


def read_poses(
    path: Path,
    *,
    provenance: dict,
    configuration: Configuration | None = None,
    kinds: tuple[str, ...] = ("poseset",),
    options: PairOptions | None = None,
    log: Callable[[str], None] | None = None,
) -> dict:
    """Our artefact of one of ``kinds`` (YAML/MCAP), or pose pairs in any layout of docs/pose-pairs.md.

    The layout is found from the content: our YAML table (``pairs:``) or CSV
    table, camodocal's OpenCV FileStorage YAML, MoveIt's ``pose_samples.json``,
    or a pose stream paired with ``options.camera_poses``. ``log`` receives
    what was found and decided (the units, directions, configuration, pairing).
    """
    from handeye_cli.io.artefact import decode_artefact, read_bytes
    from handeye_cli.io.yaml_codec import load as load_yaml

    options = options or PairOptions()
    source = str(path)
    data = read_bytes(path)
    kind = fmt.sniff(data, Path(source).suffix)
    if kind != fmt.POSE_STREAM and options.camera_poses is not None:
        raise InputError(
            f"{source}: --camera-poses pairs two pose streams; this file is a {kind.split(' (')[0]}"
        )

    def from_raw(raw: fmt.RawPairs) -> dict:
        return poseset_from_raw(
            raw, source=source, provenance=provenance, configuration=configuration, options=options, log=log
        )

    if kind == fmt.POSE_STREAM:
        from handeye_cli.io.pose_streams import poseset_from_streams

        return poseset_from_streams(data, source, provenance, configuration, options, log)
    if kind == fmt.OPENCV_YAML:
        return from_raw(fmt.read_opencv_pairs(data, source))
    if kind == fmt.MOVEIT_JSON:
        return from_raw(fmt.read_moveit_json(data, source))
    if kind == fmt.TABLE_CSV:
        return from_raw(raw_from_csv(data, source))
    if kind == "yaml":
        doc = load_yaml(data, source)
        if is_pose_pair_table(doc):
            return from_raw(raw_from_table(doc, source))
    doc = decode_artefact(data, source)
    kind = doc["schema"].split("/")[1]
    if kind not in kinds:
        raise InputError(f"{source}: expected {' or '.join(kinds)}, got a {kind} artefact")
    given = options.given()
    if given:
        raise InputError(
            f"{source}: {given[0]} applies to pose-pair files from other tools, not to a {kind} artefact"
        )
    return doc
