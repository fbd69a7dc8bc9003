"""`handeye solve POSES -o CALIBRATION`: the camera pose from a pose set or a pose-pair table."""

from __future__ import annotations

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


class Solver(StrEnum):
    """Kept in step with handeye_cli.core.solve.SOLVERS (a test checks), without importing the solvers here."""

    kronecker = "kronecker"
    tsai = "tsai"
    park = "park"
    horaud = "horaud"
    andreff = "andreff"
    daniilidis = "daniilidis"
    shah = "shah"
    li = "li"
    sylvester = "sylvester"


class Pairs(StrEnum):
    all = "all"
    consecutive = "consecutive"
    star = "star"


class Loss(StrEnum):
    linear = "linear"
    soft_l1 = "soft_l1"
    huber = "huber"
    cauchy = "cauchy"


class Systematic(StrEnum):
    none = "none"
    scale = "scale"
    affine = "affine"
    yaw_scale = "yaw_scale"
    scale_yaw_scale = "scale+yaw_scale"


class Export(StrEnum):
    none = "none"
    ros = "ros"


def _mm(value: float | None) -> float | None:
    return None if value is None else value / 1e3


def solve(
    ctx: typer.Context,
    poses: Annotated[
        Path, typer.Argument(help="Pose set (.yaml/.mcap), pose-pair table (.yaml/.csv) or '-'.")
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Calibration (.yaml/.mcap) or '-'.")],
    solver: Annotated[
        Solver, typer.Option(help="Linear solver; kronecker handles 4-DOF robots.")
    ] = Solver.kronecker,
    configuration: Annotated[
        Configuration | None,
        typer.Option(help="eye_in_hand or eye_to_hand, when the input does not say (CSV)."),
    ] = None,
    dof: Annotated[int | None, typer.Option(help="Robot DOF, 6 or 4 [default: found from the data].")] = None,
    target_height_mm: Annotated[
        float | None,
        typer.Option(help="4-DOF eye-to-hand: board origin above the TCP origin along base z, mm."),
    ] = None,
    target_z_in_base_mm: Annotated[
        float | None, typer.Option(help="4-DOF eye-in-hand: the board origin's z in the base frame, mm.")
    ] = None,
    camera_z_on_flange_mm: Annotated[
        float | None, typer.Option(help="4-DOF: the camera's known height along the flange z axis, mm.")
    ] = None,
    constraint_sigma_mm: Annotated[
        float | None, typer.Option(help="1-sigma of the height given, mm.")
    ] = None,
    target_flat: Annotated[
        bool | None, typer.Option("--target-flat/--target-not-flat", help="Board mounted flat on the flange.")
    ] = None,
    refine: Annotated[
        bool | None,
        typer.Option(
            "--refine/--no-refine",
            help="Maximum-likelihood refinement (robot noise, noise from the data; --no-refine: the linear solve "
            "alone) [default: on].",
        ),
    ] = None,
    robot_sigma_mm: Annotated[
        float, typer.Option(help="Robot accuracy, 1-sigma per axis, mm (the start of --estimate-noise).")
    ] = 0.2,
    robot_sigma_deg: Annotated[
        float, typer.Option(help="Robot accuracy, 1-sigma per axis, deg (the start of --estimate-noise).")
    ] = 0.02,
    estimate_noise: Annotated[
        bool,
        typer.Option(
            "--estimate-noise/--fixed-noise",
            help="Refinement: estimate the robot's and the camera's noise from the residuals "
            "(variance components), or trust the sigmas given.",
        ),
    ] = True,
    cam_sigma_mm: Annotated[
        float | None, typer.Option(help="Board pose accuracy, mm [default: from the linear residuals].")
    ] = None,
    cam_sigma_deg: Annotated[
        float | None, typer.Option(help="Board pose accuracy, deg [default: from the linear residuals].")
    ] = None,
    loss: Annotated[
        Loss | None,
        typer.Option(
            help="Robust loss of the refinement, per pose (with corners: per frame, on its robot pose) "
            "[default: huber; linear: none]."
        ),
    ] = None,
    corner_sigma_px: Annotated[
        float | None,
        typer.Option(help="Corner accuracy, 1-sigma per axis, px [default: from the PnP residuals]."),
    ] = None,
    estimate_rig: Annotated[
        bool,
        typer.Option(help="Estimate the rig's cam0_T_camK in the refinement instead of keeping it fixed."),
    ] = False,
    systematic: Annotated[
        Systematic, typer.Option(help="Systematic robot error model estimated in the refinement.")
    ] = Systematic.none,
    pairs: Annotated[Pairs, typer.Option(help="Motion pairs of the linear solvers.")] = Pairs.all,
    convention_check: Annotated[
        bool,
        typer.Option(
            "--convention-check/--no-convention-check",
            help="Pose-pair tables: stop (exit 2) when inverted poses or mm-for-m fit better, as filter does.",
        ),
    ] = True,
    export: Annotated[
        Export, typer.Option(help="Also write a ROS 2 static-transform launch file.")
    ] = Export.none,
    ros_parent_frame: Annotated[
        str | None, typer.Option(help="ROS parent frame [base_link or tool0].")
    ] = None,
    ros_child_frame: Annotated[str, typer.Option(help="ROS child frame.")] = "camera_optical_frame",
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
    max_distance_m: Annotated[
        float,
        typer.Option(
            help="Refuse a camera or board farther than this from the robot, m (a sanity limit; 0: none)."
        ),
    ] = 20.0,
    config: ConfigFile = None,
    quiet: Quiet = False,
) -> None:
    """Solve AX = XB (and AX = YB) for the camera pose, in both configurations, 6-DOF and 4-DOF.

    A 4-DOF robot (all rotations about the vertical) cannot show the camera
    height: give it with --target-height-mm (eye-to-hand) or
    --target-z-in-base-mm (eye-in-hand), or in the pose set's constraints.

    Example: handeye solve poses.yaml -o calib.yaml --target-height-mm 45
    """
    with stage_errors("solve"):
        from handeye_cli.io.artefact import all_or_nothing, make_provenance
        from handeye_cli.io.posepairs import PairOptions, read_poses
        from handeye_cli.stages import solve as stage

        check_command(ctx, inputs=[poses, camera_poses], outputs=[output])
        check_output_path(output)
        argv, params = invocation(ctx, "solve")
        prov = make_provenance(argv, params, {str(p): p for p in (poses, camera_poses) if p is not None})
        doc = read_poses(
            poses,
            provenance=prov,
            configuration=configuration,
            options=PairOptions.from_params(ctx.params),
            log=lambda message: log(message, quiet),
        )
        pose_set = stage.pose_arrays(doc, str(poses))  # its view, decoded once for the check and the solve
        if convention_check and doc.get("provenance") is prov:  # a pose-pair table, not checked by filter
            stage.check_conventions(pose_set, dof, pairs.value)
        options = stage.SolveOptions(
            solver=solver.value,
            dof=dof,
            pairs=pairs.value,
            constraints={
                "target_height_m": _mm(target_height_mm),
                "target_z_in_base_m": _mm(target_z_in_base_mm),
                "camera_z_on_flange_m": _mm(camera_z_on_flange_mm),
                "sigma_m": _mm(constraint_sigma_mm),
                "target_flat": target_flat,
            },
            refine=refine,
            robot_sigma_mm=robot_sigma_mm,
            robot_sigma_deg=robot_sigma_deg,
            cam_sigma_mm=cam_sigma_mm,
            cam_sigma_deg=cam_sigma_deg,
            loss=None if loss is None else loss.value,
            corner_sigma_px=corner_sigma_px,
            estimate_rig=estimate_rig,
            systematic=systematic.value,
            estimate_noise=estimate_noise,
        )
        calibration = stage.run(pose_set, options=options, provenance=prov)
        stage.check_distances(calibration, max_distance_m)
        calib = calibration.to_dict()
        with all_or_nothing() as batch:  # the calibration and its launch file land together, or neither
            batch.write_artefact(output, calib)
            if export is Export.ros:
                default_parent = "base_link" if calib["configuration"] == "eye_to_hand" else "tool0"
                text = stage.ros_static_transform(calib, ros_parent_frame or default_parent, ros_child_frame)
                target = (
                    Path("handeye_static_tf.launch.py")
                    if str(output) == "-"
                    else output.with_suffix(".launch.py")
                )
                batch.write_bytes(target, text.encode())
        log(stage.summary(calib), quiet)
