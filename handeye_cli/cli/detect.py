"""`handeye detect RECORDING -o DETECTIONS`: board poses per image, matched to robot poses."""

from __future__ import annotations

import os
import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from handeye_cli.cli._common import (
    ConfigFile,
    Quiet,
    check_command,
    check_output_path,
    invocation,
    log,
    read_board,
    read_static_tf,
    stage_errors,
)
from handeye_cli.cli._pose_options import LengthUnit, RobotPoses
from handeye_cli.model import Configuration


class Layout(StrEnum):
    """Folder layouts (io/readers/folder.py)."""

    visp = "visp"
    matrices = "matrices"
    ours = "ours"
    generic = "generic"


def detect(
    ctx: typer.Context,
    recording: Annotated[
        Path,
        typer.Argument(help="ROS 2 bag (folder or .mcap), Foxglove MCAP, or a folder of images and poses."),
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Detections (.yaml/.mcap) or '-'.")],
    board: Annotated[
        Path | None,
        typer.Option(
            help="Board spec YAML (type, squares_x, squares_y, square_mm, ...; at most 10000 squares, "
            "a sanity limit that max_squares: N in the spec raises) [default: the recording's]."
        ),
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
    layout: Annotated[
        Layout | None,
        typer.Option(
            help="A folder's layout: visp, matrices (4x4 text files), ours, generic [default: found]."
        ),
    ] = None,
    intrinsics: Annotated[
        Path | None,
        typer.Option(
            help="A folder's intrinsics file: OpenCV FileStorage, ROS camera_info, ViSP XML, Kalibr "
            "camchain or .npz [default: the folder's one]."
        ),
    ] = None,
    length_unit: LengthUnit = None,
    robot_poses: RobotPoses = None,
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
    jobs: Annotated[
        int, typer.Option("--jobs", "-j", help="Worker processes, 0 (all cores) to 1024 (a sanity limit).")
    ] = 0,
    detector_config: Annotated[
        Path | None,
        typer.Option(
            help="YAML of marker detector settings: min_markers, max_reproj_rms_px, refine_markers, "
            "cv2.aruco.DetectorParameters names (docs/boards.md)."
        ),
    ] = None,
    config: ConfigFile = None,
    quiet: Quiet = False,
) -> None:
    """Detect the board in every image of a recording and pair it with the robot pose at its stamp.

    Every frame is kept, failures with a reason (board_not_found, no_robot_pose, ...), so `filter`
    can say why it was dropped; the corners are kept for the refinement in `solve`.

    Example: handeye detect sample_data/e2h_parallel4/session.mcap -o detections.yaml
    """
    with stage_errors("detect"):
        from handeye_cli.errors import InputError
        from handeye_cli.io.artefact import make_provenance, write_artefact
        from handeye_cli.io.readers import open_recording
        from handeye_cli.io.recording import read_manifest
        from handeye_cli.stages import detect as stage

        check_command(ctx, inputs=[recording, board, static_tf, intrinsics], outputs=[output])
        if str(recording) == "-":
            raise InputError("-: a recording cannot be read from stdin; give its file or folder")
        check_output_path(output)
        argv, params = invocation(ctx, "detect")
        inputs: dict = {str(recording): recording}
        manifest = read_manifest(recording) or {}
        given = None
        if board is not None:
            given = read_board(board)  # a board spec, or a scenario / recording naming one
            inputs[str(board)] = board
        board_spec, cfg = stage.board_and_configuration(
            manifest, str(recording), given, configuration.value if configuration else None
        )
        links = read_static_tf(static_tf) if static_tf else None
        rec = open_recording(
            recording,
            image_topics=image_topic or None,
            base_frame=base_frame,
            flange_frame=flange_frame,
            pose_topic=pose_topic,
            static_tf=links,
            pose_format=pose_format,
            layout=layout.value if layout else None,
            length_unit=length_unit.value if length_unit else None,
            robot_poses=robot_poses.value if robot_poses else None,
            intrinsics=intrinsics,
        )
        if intrinsics is not None:
            inputs[str(intrinsics)] = intrinsics
        for warning in rec.warnings:
            log(f"warning: {warning}", quiet)
        for note in getattr(rec, "notes", []):
            log(f"note: {note}", quiet)
        known_cameras = stage.known_cameras(manifest, getattr(rec, "rig", None), intrinsics is not None)
        options = stage.DetectOptions(
            max_dt_ms=max_dt_ms,
            max_speed_mm_s=max_speed_mm_s,
            max_speed_deg_s=max_speed_deg_s,
            time_offset_ms=None if estimate_time_offset else time_offset_ms,
            sync_tol_ms=sync_tol_ms,
            jobs=jobs or os.cpu_count() or 1,
            detector_config=_detector_config(detector_config, inputs),
        )
        prov = make_provenance(argv, params, inputs)
        with _progress(quiet) as advance:
            detections = stage.run(
                rec,
                board_spec,
                options=options,
                provenance=prov,
                configuration=cfg,
                constraints=manifest.get("constraints"),
                known_cameras=known_cameras,
                robot=manifest.get("robot"),
                progress=advance,
            )
        # built by the stage from checked inputs; tests/cli/test_detect*.py validate its outputs
        write_artefact(output, detections.to_dict(), check=False)
        log(stage.summary(detections), quiet)


def _detector_config(path: Path | None, inputs: dict):
    """``--detector-config``: the marker detector settings (core/markers.py), validated, or None."""
    if path is None:
        return None
    from handeye_cli.core.markers import detector_config_from_dict

    inputs[str(path)] = path
    return detector_config_from_dict(_read_yaml(path, "a mapping of detector settings"), str(path))


def _read_yaml(path: Path, expected: str) -> object:
    """A small YAML input (board spec, fixed tf links) with one-line errors."""
    from handeye_cli.errors import InputError
    from handeye_cli.io.artefact import read_bytes
    from handeye_cli.io.yaml_codec import load_any

    doc = load_any(read_bytes(path), str(path))  # bounded: alias bombs, huge integers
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
