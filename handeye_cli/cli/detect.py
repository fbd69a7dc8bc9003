"""`handeye detect RECORDING -o DETECTIONS`: board poses per image, matched to robot poses."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Annotated

import typer

from handeye_cli.cli._common import ConfigFile, Quiet, check_output_path, invocation, log, stage_errors
from handeye_cli.cli.app import app
from handeye_cli.model import Configuration


@app.command(short_help="Find the board in every image. e.g. handeye detect session.mcap -o det.yaml")
def detect(
    ctx: typer.Context,
    recording: Annotated[
        Path,
        typer.Argument(help="ROS 2 bag (folder or .mcap), Foxglove MCAP, or a folder of images and poses."),
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Detections (.yaml/.mcap) or '-'.")],
    board: Annotated[
        Path | None,
        typer.Option(help="Board spec YAML (type, squares_x, squares_y, square_mm, ...) [default: ours]."),
    ] = None,
    configuration: Annotated[
        Configuration | None, typer.Option(help="eye_in_hand or eye_to_hand [default: the recording's].")
    ] = None,
    image_topic: Annotated[
        list[str] | None, typer.Option(help="Image topic, once per camera; cam0 first [default: found].")
    ] = None,
    base_frame: Annotated[
        str | None, typer.Option(help="tf frame of the robot base [default: found].")
    ] = None,
    flange_frame: Annotated[
        str | None, typer.Option(help="tf frame of the flange / tool [default: found].")
    ] = None,
    pose_topic: Annotated[
        str | None, typer.Option(help="PoseStamped topic of the flange [default: found].")
    ] = None,
    static_tf: Annotated[
        Path | None, typer.Option(help="YAML list of fixed links {parent, child, translation_m, quat_xyzw}.")
    ] = None,
    pose_format: Annotated[
        str | None,
        typer.Option(help="Controller pose preset of a folder's CSV (kuka, fanuc, abb, ur, scara, ...)."),
    ] = None,
    max_dt_ms: Annotated[
        float, typer.Option(help="Nearest robot pose to an image stamp, at most, ms.")
    ] = 10.0,
    max_speed_mm_s: Annotated[
        float, typer.Option(help="Faster than this, the image was taken moving, mm/s.")
    ] = 2.0,
    max_speed_deg_s: Annotated[
        float, typer.Option(help="Turning faster than this is moving too, deg/s.")
    ] = 0.5,
    time_offset_ms: Annotated[float, typer.Option(help="Camera clock minus robot clock, ms.")] = 0.0,
    estimate_time_offset: Annotated[
        bool, typer.Option(help="Estimate a constant camera-to-robot clock offset (needs turning motion).")
    ] = False,
    sync_tol_ms: Annotated[
        float, typer.Option(help="Images of a rig this close in time form one frame, ms.")
    ] = 5.0,
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Worker processes [default: all cores].")] = 0,
    config: ConfigFile = None,
    quiet: Quiet = False,
) -> None:
    """Detect the board in every image of a recording and pair it with the robot pose at its stamp.

    Every frame is kept, failures with a reason (board_not_found, no_robot_pose, ...), so `filter`
    can say why it was dropped; the corners are kept for the refinement in `solve`.

    Example: handeye detect sample_data/e2h_parallel4/session.mcap -o detections.yaml
    """
    with stage_errors("detect"):
        from handeye_cli.convert import board_from_dict
        from handeye_cli.errors import InputError
        from handeye_cli.io.artefact import make_provenance, write_artefact
        from handeye_cli.io.readers import open_recording
        from handeye_cli.io.recording import read_manifest
        from handeye_cli.stages import detect as stage

        check_output_path(output)
        argv, params = invocation(ctx, "detect")
        inputs: dict = {str(recording): recording}
        manifest = read_manifest(recording) or {}
        if board is not None:
            spec = _read_yaml(board, "a board mapping (type, squares_x, squares_y, square_mm, ...)")
            # a scenario or recording file names its board under `board:`
            board_spec = board_from_dict(spec.get("board", spec) if isinstance(spec, dict) else spec)
            inputs[str(board)] = board
        elif "board" in manifest:
            board_spec = board_from_dict(manifest["board"])
        else:
            raise InputError(
                f"{recording}: the recording does not describe its board; pass --board board.yaml"
            )
        cfg = configuration.value if configuration else manifest.get("configuration")
        if cfg is None:
            raise InputError(
                f"{recording}: the recording does not say eye_in_hand or eye_to_hand; pass --configuration"
            )
        links = (
            _read_yaml(static_tf, "a list of links {parent, child, translation_m, quat_xyzw}")
            if static_tf
            else None
        )
        rec = open_recording(
            recording,
            image_topics=image_topic or None,
            base_frame=base_frame,
            flange_frame=flange_frame,
            pose_topic=pose_topic,
            static_tf=links,
            pose_format=pose_format,
        )
        for warning in rec.warnings:
            log(f"warning: {warning}", quiet)
        options = stage.DetectOptions(
            max_dt_ms=max_dt_ms,
            max_speed_mm_s=max_speed_mm_s,
            max_speed_deg_s=max_speed_deg_s,
            time_offset_ms=None if estimate_time_offset else time_offset_ms,
            sync_tol_ms=sync_tol_ms,
            jobs=jobs or os.cpu_count() or 1,
        )
        prov = make_provenance(argv, params, inputs)
        with _progress(quiet) as advance:
            doc = stage.run(
                rec,
                board_spec,
                options=options,
                provenance=prov,
                configuration=cfg,
                constraints=manifest.get("constraints"),
                known_cameras=manifest.get("cameras"),
                robot=manifest.get("robot"),
                progress=advance,
            )
        write_artefact(output, doc)
        log(stage.summary(doc), quiet)


def _read_yaml(path: Path, expected: str) -> object:
    """A small YAML input (board spec, fixed tf links) with one-line errors."""
    import yaml

    from handeye_cli.errors import InputError
    from handeye_cli.io.artefact import read_bytes

    try:
        doc = yaml.safe_load(read_bytes(path))
    except yaml.YAMLError as err:
        raise InputError(f"{path}: not valid YAML ({' '.join(str(err).split())})") from err
    if not isinstance(doc, (dict, list)):
        raise InputError(f"{path}: expected {expected}")
    return doc


class _progress:
    """A progress bar on stderr, hidden when stderr is not a terminal or with --quiet."""

    def __init__(self, quiet: bool):
        self.enabled = not quiet and sys.stderr.isatty()
        self.bar = None

    def __enter__(self):
        if not self.enabled:
            return None
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        self.bar = Progress(
            TextColumn("detect"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), transient=True
        )
        self.bar.start()
        task = self.bar.add_task("images", total=None)
        return lambda n: self.bar.advance(task, n)

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.stop()
        return False
