"""`handeye batch`: every session of an archive through the stages its content needs.

A session is a sub-folder or file of the archive (or a line of a list file) holding a
recording, detections, a pose set or a pose-pair table. Each goes through the stages of its
kind (recording: detect, filter, solve, evaluate; detections: filter, solve, evaluate; pose set
or pose-pair table: solve, evaluate) with each stage's options from the pipeline file, the same
mapping ``provenance.parameters`` records (so an artefact's provenance replays).

How the work is done:

* A session runs in-process, stage after stage, through the same command functions as the
  shell (``handeye <stage> ... --config``), in a scratch folder; what it wrote comes back as
  bytes (so it can come back from a Dask worker on another machine too) and the caller writes
  it under ``OUT/<session>/``, atomically, then the session's record ``.batch.yaml`` last.
* Incremental like make: a session whose record names the same input content hash, the same
  parameters and outputs that are still there with the hashes it wrote is skipped; an
  interrupted run leaves no record, so the session is redone; ``force`` redoes everything.
* One session failing does not stop the others: its kind of failure and its message go in the
  summary.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import io
import json
import os
import re
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from handeye_cli import __version__
from handeye_cli.errors import InputError
from handeye_cli.stages.batch_archive import (  # noqa: F401  (re-exported: the archive's half of batch)
    NOT_SESSIONS,
    STAGES_FOR,
    Session,
    input_of,
    sessions_of,
)

KNOWN_STAGES = ("detect", "filter", "solve", "evaluate")
#: What each stage writes in a session's output folder.
OUTPUT_OF = {
    "detect": "detections.yaml",
    "filter": "poses.yaml",
    "solve": "calibration.yaml",
    "evaluate": "report.yaml",
}
RECORD = ".batch.yaml"
#: The record's copy of the session's X (4 x 4, m), with the summary columns it was written with.
RECORD_X = "X_matrix"
#: Options batch gives a stage unless the pipeline says otherwise: an archive wants the numbers, not
#: three PNG plots and a Markdown page per session (set them to false in the pipeline to get them).
BATCH_DEFAULTS = {"evaluate": {"no-plots": True, "no-markdown": True, "poses-curve": False}}
#: Exit code of a stage -> the failure's kind in the summary.
FAILURE_KIND = {1: "unsolvable", 2: "bad_input"}
_DATE = re.compile(r"(?<!\d)(\d{4})-?(\d{2})-?(\d{2})(?!\d)")


@dataclass(frozen=True)
class Pipeline:
    """Which stages run and each stage's options (option name -> value, as ``--config`` reads)."""

    stages: tuple[str, ...] | None = None  # None: the stages of each session's kind
    options: dict[str, dict] = field(default_factory=lambda: {k: dict(v) for k, v in BATCH_DEFAULTS.items()})

    @classmethod
    def from_doc(cls, doc: object, source: str) -> Pipeline:
        if doc is None:
            return cls()
        if not isinstance(doc, dict):
            raise InputError(f"{source}: expected a mapping of stage names to their options")
        unknown = sorted(set(doc) - {"stages", *KNOWN_STAGES})
        if unknown:
            raise InputError(
                f"{source}: unknown key {unknown[0]!r} (known: stages, {', '.join(KNOWN_STAGES)})"
            )
        stages = doc.get("stages")
        if stages is not None:
            if not isinstance(stages, list) or not all(s in KNOWN_STAGES for s in stages) or not stages:
                raise InputError(f"{source}: stages: expected a list of {', '.join(KNOWN_STAGES)}")
            stages = tuple(s for s in KNOWN_STAGES if s in stages)
        options = {}
        for stage in KNOWN_STAGES:
            value = doc.get(stage) or {}
            if not isinstance(value, dict):
                raise InputError(f"{source}: {stage}: expected a mapping of option names to values")
            bad = sorted(k for k in value if str(k).replace("-", "_") in ("output", "config", "quiet"))
            if bad:
                raise InputError(f"{source}: {stage}: {bad[0]!r} is set by batch itself")
            given = {str(k).replace("_", "-"): v for k, v in value.items()}
            options[stage] = dict(sorted({**BATCH_DEFAULTS.get(stage, {}), **given}.items()))
        return cls(stages, options)

    def to_doc(self) -> dict:
        doc: dict = {} if self.stages is None else {"stages": list(self.stages)}
        return {**doc, **{s: self.options[s] for s in KNOWN_STAGES if self.options.get(s)}}


# --- one session --------------------------------------------------------------------------------


def session_key(session: Session, pipeline: Pipeline) -> dict:
    """What decides a session's outputs: its input's content hash and the pipeline (with the tool)."""
    from handeye_cli.io.artefact import sha256_of

    doc = {"tool": f"handeye {__version__}", "pipeline": pipeline.to_doc()}
    params = "sha256:" + hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()
    return {"input_sha256": sha256_of(session.path), "parameters_sha256": params}


def stages_for(kind: str, pipeline: Pipeline) -> tuple[str, ...]:
    own = STAGES_FOR[kind]
    return own if pipeline.stages is None else tuple(s for s in own if s in pipeline.stages)


def run_session(session: Session, pipeline: Pipeline) -> dict:
    """Run one session in-process; return its summary row and the files it wrote, as bytes.

    Never raises for the session's own data: a stage that fails ends the session with the
    failure's kind (``bad_input``, ``unsolvable``, ``error`` for anything unexpected) and its
    one-line message.
    """
    row: dict = {"session": session.name}
    files: dict[str, bytes] = {}
    try:
        row.update(session_key(session, pipeline))
        kind, path = input_of(session)
        stages = stages_for(kind, pipeline)
    except InputError as err:
        return {"row": {**row, "status": "bad_input", "message": _one_line(str(err))}, "files": files}
    with tempfile.TemporaryDirectory(prefix="handeye-batch-") as scratch:
        work = Path(scratch)
        status, message = _run_stages(kind, path, stages, pipeline, work)
        for name in OUTPUT_OF.values():
            if (work / name).is_file():
                files[name] = (work / name).read_bytes()
        for extra in sorted(work.iterdir()):  # Markdown report, plots
            if extra.is_file() and extra.name not in files and not extra.name.startswith("."):
                files[extra.name] = extra.read_bytes()
    row.update(status=status, message=message, date=_date(session, files))
    row.update(_calibration_columns(files.get("calibration.yaml")))
    return {"row": row, "files": files}


def _run_stages(
    kind: str, path: Path, stages: tuple[str, ...], pipeline: Pipeline, work: Path
) -> tuple[str, str]:
    from handeye_cli.io.yaml_codec import dump

    current = path
    poses = path if kind in ("poseset", "pairs") else None
    for stage in stages:
        out = work / OUTPUT_OF[stage]
        config = work / f".{stage}.config.yaml"
        config.write_bytes(dump(pipeline.options.get(stage, {})) if pipeline.options.get(stage) else b"{}\n")
        if stage == "evaluate":
            args = ["evaluate", str(work / OUTPUT_OF["solve"]), str(poses), "-o", str(out)]
        else:
            args = [stage, str(current), "-o", str(out)]
        code, err = invoke([*args, "--config", str(config), "-q"])
        if code != 0:
            kind_of_failure = FAILURE_KIND.get(code, "error")
            return kind_of_failure, f"{stage}: {err}" if not err.startswith(f"handeye {stage}") else err
        current = out
        if stage == "filter":
            poses = out
    return "ok", ""


def invoke(args: list[str]) -> tuple[int, str]:
    """Run ``handeye ARGS`` in this process; return the exit code and the last stderr line."""
    import click

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = _command().main(args, prog_name="handeye", standalone_mode=False)
            code = 0 if code is None else int(code)
        except click.exceptions.Exit as exit_:
            code = exit_.exit_code
        except click.ClickException as usage:
            print(f"handeye {args[0]}: {usage.format_message()}", file=err)
            code = usage.exit_code
        except Exception as bug:  # a bug in a stage must not take the other sessions down
            print(f"handeye {args[0]}: internal error: {type(bug).__name__}: {bug}", file=err)
            code = 3
    lines = [line for line in err.getvalue().splitlines() if line.strip()]
    return code, _one_line(lines[-1]) if lines and code else ""


@functools.cache
def _command():
    """The click command of the whole CLI, built once per process: typer builds it from the signatures
    (measured 0.16 CPU s on a loaded machine), which every stage of every session would pay again."""
    from typer.main import get_command

    from handeye_cli.cli.app import app

    return get_command(app)


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _date(session: Session, files: dict[str, bytes]) -> str:
    """The session's date where known: from its name (YYYY-MM-DD or YYYYMMDD), else ''."""
    match = _DATE.search(session.name)
    if match and 1 <= int(match[2]) <= 12 and 1 <= int(match[3]) <= 31:
        return f"{match[1]}-{match[2]}-{match[3]}"
    return ""


def _calibration_columns(data: bytes | None) -> dict:
    if data is None:
        return {}
    from handeye_cli.core import se3
    from handeye_cli.io.yaml_codec import load
    from handeye_cli.model import pose_from_dict

    calib = load(data, "calibration.yaml")
    name = "base_T_cam" if calib["configuration"] == "eye_to_hand" else "flange_T_cam"
    X = pose_from_dict(calib[name], name)
    cols: dict = {
        "configuration": calib["configuration"],
        "dof": calib["dof"],
        "solver": calib["solver"],
        "transform": name,
        "X": X,
    }
    cols.update(zip(("tx_mm", "ty_mm", "tz_mm"), (1e3 * X[:3, 3]).tolist(), strict=True))
    cols.update(
        zip(
            ("rx_deg", "ry_deg", "rz_deg"),
            np.degrees(se3.rotvec_from_matrix(X[:3, :3])).tolist(),
            strict=True,
        )
    )
    for entry in calib.get("uncertainty", {}).get("transforms", []):
        if entry.get("name") == name:
            cols.update(
                zip(("sigma_tx_mm", "sigma_ty_mm", "sigma_tz_mm"), entry["trans_sigma_mm"], strict=True)
            )
            cols.update(
                zip(("sigma_rx_deg", "sigma_ry_deg", "sigma_rz_deg"), entry["rot_sigma_deg"], strict=True)
            )
    diagnostics = calib.get("diagnostics", {})
    for key in ("loop_rot_rms_deg", "loop_trans_rms_mm", "n_poses"):
        if key in diagnostics:
            cols[key] = diagnostics[key]
    obs = calib.get("observability", {})
    unobservable = calib.get("uncertainty", {}).get("unobservable", [])
    parts = [f"rank {obs['rank']}"] if "rank" in obs else []
    parts += [f"condition {obs['condition_number']:.3g}"] if "condition_number" in obs else []
    parts += [f"unobservable: {u.split(':')[0]}" for u in unobservable]
    cols["observability"] = "; ".join(parts)
    return cols


# --- the whole archive --------------------------------------------------------------------------


def record_matches(out_dir: Path, row: dict) -> dict | None:
    """The session's record if it says the outputs are current for this input and parameters."""
    from handeye_cli.io.artefact import sha256_of
    from handeye_cli.io.yaml_codec import load

    path = out_dir / RECORD
    if not path.is_file():
        return None
    try:
        record = load(path.read_bytes(), str(path))
    except InputError:
        return None
    same = all(record.get(k) == row.get(k) for k in ("input_sha256", "parameters_sha256"))
    if not same or not isinstance(record.get("outputs"), dict):
        return None
    for name, digest in record["outputs"].items():
        if not (out_dir / name).is_file() or sha256_of(out_dir / name) != digest:
            return None
    return record


def write_session(out_dir: Path, result: dict) -> None:
    """Write a session's files, then its record (last: a half-written session never counts as done)."""
    from handeye_cli.io.artefact import atomic_write_bytes, sha256_of
    from handeye_cli.io.yaml_codec import dump

    out_dir.mkdir(parents=True, exist_ok=True)
    with contextlib.suppress(FileNotFoundError):
        (out_dir / RECORD).unlink()
    for name, data in sorted(result["files"].items()):
        atomic_write_bytes(out_dir / name, data)
    row = {k: v for k, v in result["row"].items() if k != "X"}
    if "X" in result["row"]:  # so that a re-run need not decode the calibration again
        row[RECORD_X] = np.asarray(result["row"]["X"], dtype=float).tolist()
    record = {
        "input_sha256": row.get("input_sha256"),
        "parameters_sha256": row.get("parameters_sha256"),
        "outputs": {name: sha256_of(data) for name, data in sorted(result["files"].items())},
        "row": row,
    }
    atomic_write_bytes(out_dir / RECORD, dump(record))


def plan(sessions: list[Session], pipeline: Pipeline, out: Path, force: bool) -> tuple[list[Session], dict]:
    """Split sessions into those to run and those whose record is current (name -> row)."""
    todo, done = [], {}
    for session in sessions:
        record = None if force else record_matches(out / session.name, session_key(session, pipeline))
        if record is None:
            todo.append(session)
        else:
            done[session.name] = _with_X(record["row"], out / session.name)
    return todo, done


def _with_X(row: dict, out_dir: Path) -> dict:
    if isinstance(row.get(RECORD_X), list):  # the record's own copy of the calibration's columns and X
        return {**{k: v for k, v in row.items() if k != RECORD_X}, "X": np.array(row[RECORD_X], dtype=float)}
    calib = out_dir / "calibration.yaml"
    return {**row, **_calibration_columns(calib.read_bytes())} if calib.is_file() else row


def run_all(
    sessions: list[Session],
    pipeline: Pipeline,
    *,
    jobs: int,
    scheduler: str | None = None,
) -> Iterator[dict]:
    """Results of every session (in completion order), on a process pool or a Dask cluster."""
    if not sessions:
        return
    if scheduler is not None:
        yield from _run_dask(sessions, pipeline, scheduler)
    elif jobs <= 1 or len(sessions) == 1:
        for session in sessions:
            yield run_session(session, pipeline)
    else:
        yield from _run_pool(sessions, pipeline, jobs)


#: Modules the pool's fork server imports before it forks the workers: the CLI and what every session runs.
POOL_PRELOAD = (
    "handeye_cli.stages.batch",
    "handeye_cli.cli.app",
    "handeye_cli.stages.solve",
    "handeye_cli.stages.evaluate",
    "handeye_cli.core.solve.bundle",
)


def _run_pool(sessions: list[Session], pipeline: Pipeline, jobs: int) -> Iterator[dict]:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    context = multiprocessing.get_context("forkserver")
    # the workers fork from a server that has imported the stages once (not each worker on its own)
    context.set_forkserver_preload(list(POOL_PRELOAD))
    with ProcessPoolExecutor(max_workers=min(jobs, len(sessions)), mp_context=context) as pool:
        futures = [pool.submit(run_session, s, pipeline) for s in sessions]
        for future in as_completed(futures):
            yield future.result()


def _run_dask(sessions: list[Session], pipeline: Pipeline, address: str) -> Iterator[dict]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError("--scheduler needs dask.distributed: pip install 'handeye[dask]'") from None
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError) as err:
        raise InputError(f"--scheduler {address}: cannot connect ({_one_line(str(err))})") from None
    with client:
        futures = client.map(run_session, sessions, pipeline=pipeline, pure=False)
        for future in as_completed(futures):
            yield future.result()


def run(
    archive: Path,
    out: Path,
    pipeline: Pipeline,
    *,
    jobs: int,
    scheduler: str | None,
    force: bool,
    jump_sigma: float,
    provenance: dict,
    log: Callable[[str], None],
) -> tuple[dict, list[dict]]:
    """Run the archive into ``out``; return the summary document and the rows (with X)."""
    sessions = sessions_of(archive)
    out.mkdir(parents=True, exist_ok=True)
    todo, done = plan(sessions, pipeline, out, force)
    log(f"{len(sessions)} sessions: {len(done)} up to date, {len(todo)} to run")
    rows = list(done.values())
    for i, result in enumerate(run_all(todo, pipeline, jobs=jobs, scheduler=scheduler), 1):
        write_session(out / result["row"]["session"], result)
        row = result["row"]
        rows.append(row)
        note = "" if row["status"] == "ok" else f": {row['status']}: {row['message']}"
        log(f"[{i}/{len(todo)}] {row['session']}{note}")
    from handeye_cli.stages.batch_summary import drift, summary_doc, summary_rows

    jumps = drift(rows, jump_sigma)
    return summary_doc(summary_rows(rows), jumps, provenance), rows


def default_jobs() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
