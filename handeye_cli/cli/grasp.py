"""`handeye grasp CALIBRATION OBJECTS -o TARGETS`: grasp poses in the base frame from seen objects."""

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


class FlangeZ(StrEnum):
    up = "up"
    down = "down"


def _read_mapping(path: Path) -> dict:
    """A plain YAML mapping, or an artefact (validated) when it names its schema or is an MCAP."""
    from handeye_cli.io import schema, yaml_codec
    from handeye_cli.io.artefact import decode_artefact, read_bytes

    data = read_bytes(path)
    if path.suffix.lower() == ".mcap":
        return decode_artefact(data, str(path), fmt="mcap")
    doc = yaml_codec.load(data, str(path))
    return schema.validate(doc, source=str(path)) if "schema" in doc else doc


def grasp(
    ctx: typer.Context,
    calibration: Annotated[Path, typer.Argument(help="Calibration (.yaml/.mcap) from `handeye solve`.")],
    objects: Annotated[Path, typer.Argument(help="Object observations (.yaml/.mcap) or '-'.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Grasp targets (.yaml/.mcap) or '-'.")],
    approach_mm: Annotated[
        float,
        typer.Option(help="Approach pose distance before the grasp (4-DOF: above it along base z), mm."),
    ] = 50.0,
    current_pose: Annotated[
        Path | None,
        typer.Option(
            help="Current flange pose YAML (base_T_flange) [default: the observation pose, if any]."
        ),
    ] = None,
    workspace: Annotated[
        Path | None,
        typer.Option(help="Workspace YAML, or a pose set / recording with robot.workspace."),
    ] = None,
    workspace_cylinder_mm: Annotated[
        str | None, typer.Option(help="Vertical cylinder X,Y,Z_MIN,Z_MAX,R in base, mm.")
    ] = None,
    workspace_box_mm: Annotated[
        str | None, typer.Option(help="Box X_MIN,X_MAX,Y_MIN,Y_MAX,Z_MIN,Z_MAX in base, mm.")
    ] = None,
    yaw_range_deg: Annotated[str | None, typer.Option(help="4-DOF flange yaw range LO,HI, deg.")] = None,
    flange_z: Annotated[
        FlangeZ | None,
        typer.Option(help="4-DOF: the flange z axis points up or down [default: from the data]."),
    ] = None,
    dof: Annotated[int | None, typer.Option(help="Robot DOF, 4 or 6 [default: the calibration's].")] = None,
    object_sigma_mm: Annotated[
        float, typer.Option(help="1-sigma of each observed position per camera axis, mm (added to sigma_mm).")
    ] = 0.0,
    max_distance_m: Annotated[
        float,
        typer.Option(
            help="Flag targets farther than this from the base origin, m (a sanity limit: no robot "
            "reaches 20 m; 0 turns it off)."
        ),
    ] = 20.0,
    config: ConfigFile = None,
    quiet: Quiet = False,
) -> None:
    """Grasp targets in the robot base frame for objects seen by a calibrated camera.

    4-DOF robots get x, y, z and a yaw from the object's principal axis (inside
    the yaw range, the axis being a line); 6-DOF arms a full pose with z along
    the approach. Targets outside the workspace or the yaw range are flagged
    with the reason, never moved. sigma_mm propagates the calibration's 1-sigma.

    Example: handeye grasp calib.yaml objects.yaml -o targets.yaml --workspace-cylinder-mm 0,0,-900,-700,250
    """
    with stage_errors("grasp"):
        from handeye_cli.io.artefact import make_provenance, read_artefact, write_artefact
        from handeye_cli.io.views import Calibration
        from handeye_cli.stages import grasp as stage

        check_command(ctx, inputs=[calibration, objects, current_pose, workspace], outputs=[output])
        check_output_path(output)
        calib_view = Calibration.from_doc(read_artefact(calibration, "calibration"), str(calibration))
        objects_doc = read_artefact(objects, "objects")
        ws = (
            stage.workspace_from_doc(_read_mapping(workspace), str(workspace))
            if workspace
            else stage.Workspace()
        )
        ws = stage.workspace_from_options(
            ws, cylinder_mm=workspace_cylinder_mm, box_mm=workspace_box_mm, yaw_range_deg=yaw_range_deg
        )
        current = None
        if current_pose is not None:
            current = stage.current_pose_from_doc(_read_mapping(current_pose), str(current_pose))
        argv, params = invocation(ctx, "grasp")
        inputs = {str(p): p for p in (calibration, objects, current_pose, workspace) if p is not None}
        prov = make_provenance(argv, params, inputs)
        options = stage.GraspOptions(
            approach_m=approach_mm / 1e3,
            dof=dof,
            flange_z=None if flange_z is None else flange_z.value,
            workspace=ws,
            base_T_current=current,
            object_sigma_m=object_sigma_mm / 1e3,
            max_distance_m=max_distance_m or None,
        )
        doc = stage.run(
            calib_view,
            objects_doc,
            objects_source=str(objects),
            options=options,
            provenance=prov,
        )
        write_artefact(output, doc)
        log(stage.summary(doc), quiet)
