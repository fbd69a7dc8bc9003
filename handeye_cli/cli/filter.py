"""`handeye filter DETECTIONS -o POSES`: keep only the frames and motions that determine the answer."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from handeye_cli.cli._common import (
    ConfigFile,
    Quiet,
    Seed,
    check_command,
    check_output_path,
    invocation,
    log,
    stage_errors,
)
from handeye_cli.cli._pose_options import (
    CameraLengthUnit,
    CameraPoses,
    CameraPosesAre,
    Every,
    MaxDtMs,
    MinMotionDeg,
    MinMotionMm,
    PairLengthUnit,
    RobotPoses,
    TimeOffsetMs,
)
from handeye_cli.model import Configuration


def filter_(
    ctx: typer.Context,
    detections: Annotated[
        Path, typer.Argument(help="Detections, a pose set, or a pose-pair table (.yaml/.mcap/.csv) or '-'.")
    ],
    output: Annotated[
        Path, typer.Option("-o", "--output", help="Pose set for `solve` (.yaml/.mcap) or '-'.")
    ],
    configuration: Annotated[
        Configuration | None,
        typer.Option(help="eye_in_hand or eye_to_hand, when the input does not say (CSV)."),
    ] = None,
    dof: Annotated[int | None, typer.Option(help="Robot DOF, 6 or 4 [default: found from the data].")] = None,
    max_reproj_px: Annotated[
        str,
        typer.Option(
            metavar="auto|PX",
            help="Drop board poses that fit their corners worse, px; auto: per camera, the median RMS plus "
            "5 robust sigmas (1.4826 MAD) of its frames, at least 0.5 px.",
        ),
    ] = "auto",
    keep_moving: Annotated[bool, typer.Option(help="Keep images taken while the robot moved.")] = False,
    angle_tol_deg: Annotated[
        str,
        typer.Option(
            metavar="auto|DEG",
            help="Screw invariant: robot and camera rotation angles agree within, deg; auto: 5 robust "
            "sigmas of the set's angle differences, at least 0.02 deg.",
        ),
    ] = "auto",
    pitch_tol_mm: Annotated[
        str,
        typer.Option(
            metavar="auto|MM",
            help="Screw invariant: translations along the screw axis agree within, mm; auto: 5 robust "
            "sigmas of the set's pitch differences, at least 0.1 mm.",
        ),
    ] = "auto",
    min_inliers: Annotated[int, typer.Option(help="RANSAC needs at least this many consistent frames.")] = 6,
    ransac: Annotated[bool, typer.Option("--ransac/--no-ransac", help="Remove inconsistent frames.")] = True,
    convention_check: Annotated[
        bool,
        typer.Option(
            "--convention-check/--no-convention-check",
            help="Stop (exit 2) when inverted poses or mm-for-m fit better.",
        ),
    ] = True,
    max_poses: Annotated[
        int | None, typer.Option(help="Keep the N poses that condition the problem best (not the first N).")
    ] = None,
    length_unit: PairLengthUnit = None,
    camera_length_unit: CameraLengthUnit = None,
    robot_poses: RobotPoses = None,
    camera_poses_are: CameraPosesAre = None,
    camera_poses: CameraPoses = None,
    every: Every = None,
    min_motion_deg: MinMotionDeg = None,
    min_motion_mm: MinMotionMm = None,
    max_dt_ms: MaxDtMs = None,
    time_offset_ms: TimeOffsetMs = None,
    seed: Seed = 0,
    config: ConfigFile = None,
    quiet: Quiet = False,
) -> None:
    """Drop failed, badly fitting and moving frames, then inconsistent motions; check solvability.

    Each frame dropped is listed with its reason. The robot type is found from
    the data (all rotations about one axis: 4-DOF) and stated; a pose set
    whose conventions look wrong (robot or camera poses inverted, mm for m)
    stops with exit 2 naming the likely mistake.

    Example: handeye filter detections.yaml -o poses.yaml --max-poses 15
    """
    with stage_errors("filter"):
        from handeye_cli.io.artefact import make_provenance, write_artefact
        from handeye_cli.io.posepairs import PairOptions, read_poses
        from handeye_cli.io.views import Detections, PoseSet
        from handeye_cli.stages import filter as stage

        check_command(ctx, inputs=[detections, camera_poses], outputs=[output])
        check_output_path(output)
        argv, params = invocation(ctx, "filter")
        prov = make_provenance(argv, params, {str(p): p for p in (detections, camera_poses) if p is not None})
        doc = read_poses(
            detections,
            provenance=prov,
            configuration=configuration,
            kinds=("detections", "poseset"),
            options=PairOptions.from_params(ctx.params),
            log=lambda message: log(message, quiet),
        )
        options = stage.FilterOptions(
            max_reproj_px=stage.tolerance_option(max_reproj_px, "--max-reproj-px"),
            keep_moving=keep_moving,
            angle_tol_deg=stage.tolerance_option(angle_tol_deg, "--angle-tol-deg"),
            pitch_tol_mm=stage.tolerance_option(pitch_tol_mm, "--pitch-tol-mm"),
            min_inliers=min_inliers,
            ransac=ransac,
            conventions=convention_check,
            max_poses=max_poses,
            dof=dof,
            seed=seed,
        )
        view = (Detections if doc["schema"].startswith("handeye/detections/") else PoseSet).from_doc(
            doc, str(detections)
        )
        poses = stage.run(view, options=options, provenance=prov)
        write_artefact(output, poses.to_dict())
        log(stage.summary(poses), quiet)
