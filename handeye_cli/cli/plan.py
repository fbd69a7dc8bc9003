"""`handeye plan SCENARIO -o PLAN`: calibration poses to visit, chosen by the accuracy they predict."""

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


def plan(
    ctx: typer.Context,
    scenario: Annotated[
        Path,
        typer.Argument(
            help="Scenario YAML (schemas/scenario.v1.json; truth = rough poses) or '-'. Its board: at most "
            "10000 squares, a sanity limit that max_squares: N in the board raises."
        ),
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Plan (.yaml/.mcap) or '-'.")],
    csv: Annotated[
        Path | None,
        typer.Option(help="Also write the poses as CSV, base frame, mm and deg (KUKA A B C for arms)."),
    ] = None,
    poses: Annotated[
        int | None, typer.Option(help="Poses to plan [default: the scenario's robot.n_poses].")
    ] = None,
    candidates: Annotated[
        int, typer.Option(help="Candidate poses drawn near the ideal ones (1 to 10000).")
    ] = 400,
    margin_px: Annotated[
        float, typer.Option(help="Every corner at least this far inside every image, px.")
    ] = 8.0,
    max_view_angle_deg: Annotated[
        float, typer.Option(help="Board normal within this angle of the ray to every camera, deg.")
    ] = 60.0,
    corner_sigma_px: Annotated[
        float | None, typer.Option(help="Expected corner noise, 1-sigma, px [default: the scenario's].")
    ] = None,
    robot_sigma_mm: Annotated[
        float | None,
        typer.Option(help="Expected robot position noise, 1-sigma, mm [default: the scenario's]."),
    ] = None,
    robot_sigma_deg: Annotated[
        float | None,
        typer.Option(help="Expected robot rotation noise, 1-sigma, deg [default: the scenario's]."),
    ] = None,
    seed: Seed = 0,
    config: ConfigFile = None,
    quiet: Quiet = False,
) -> None:
    """Plan calibration poses: spread over the workspace, board in full view, solvable, most accurate.

    Ideal poses are spread over the workspace (parallel4: the cylinder and
    yaw range; arm6: the view cone around the board); candidates near each
    (a larger translation, a small rotation) are kept when every camera sees
    the whole board at a usable angle, and chosen greedily by the predicted
    covariance of the camera pose. The scenario's truth is read as the rough
    camera and board poses, its errors as the expected noise. The plan gives
    the predicted 1-sigma error of the calibration; any first k poses of it
    are a good plan too.

    Example: handeye plan scenario.yaml -o plan.yaml --csv plan.csv --poses 15
    """
    with stage_errors("plan"):
        from handeye_cli.errors import InputError
        from handeye_cli.io.artefact import all_or_nothing, make_provenance, read_artefact
        from handeye_cli.stages import plan as stage

        check_command(ctx, inputs=[scenario], outputs=[output, csv])
        check_output_path(output)
        if csv is not None:
            if str(csv) == "-" and str(output) == "-":
                raise InputError("--csv - and -o - would both write to stdout; give one of them a file")
            check_output_path(csv)
        argv, params = invocation(ctx, "plan")
        prov = make_provenance(argv, params, {str(scenario): scenario})
        doc = read_artefact(scenario, "scenario")
        options = stage.PlanOptions(
            poses=poses,
            candidates=candidates,
            seed=seed,
            margin_px=margin_px,
            max_view_angle_deg=max_view_angle_deg,
            corner_sigma_px=corner_sigma_px,
            robot_sigma_mm=robot_sigma_mm,
            robot_sigma_deg=robot_sigma_deg,
        )
        result = stage.run(doc, source=str(scenario), options=options, provenance=prov)
        with all_or_nothing() as batch:  # the plan and its CSV land together, or neither
            batch.write_artefact(output, result)
            if csv is not None:
                batch.write_bytes(csv, stage.csv_text(result).encode())
        log(stage.summary(result), quiet)
