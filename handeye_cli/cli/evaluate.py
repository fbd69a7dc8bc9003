"""`handeye evaluate CALIBRATION POSES -o REPORT`: errors, cross-validation, solver comparison, plots."""

from __future__ import annotations

import os
from enum import StrEnum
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
from handeye_cli.cli._pose_options import CameraLengthUnit, CameraPosesAre, PairLengthUnit, RobotPoses
from handeye_cli.model import Configuration


class Refit(StrEnum):
    linearised = "linearised"
    exact = "exact"


def evaluate(
    ctx: typer.Context,
    calibration: Annotated[Path, typer.Argument(help="Calibration (.yaml/.mcap) from `handeye solve`.")],
    poses: Annotated[
        Path, typer.Argument(help="Pose set (.yaml/.mcap), pose-pair table (.yaml/.csv) or '-'.")
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Report (.yaml/.mcap) or '-'.")],
    ground_truth: Annotated[
        Path | None,
        typer.Option(
            help="Ground truth (.yaml/.mcap) to measure errors against [default: the poses' reference]."
        ),
    ] = None,
    configuration: Annotated[
        Configuration | None,
        typer.Option(
            help="eye_in_hand or eye_to_hand, when the pose input does not say (CSV) [default: the calibration's]."
        ),
    ] = None,
    cv: Annotated[
        str,
        typer.Option(
            "--cv",
            help="Cross-validation: auto (leave-one-out when the refits are linearised, else at most 10 "
            "folds, each re-solved), loo, kfold:K or none.",
        ),
    ] = "auto",
    refit: Annotated[
        Refit,
        typer.Option(
            help="How cross-validation folds and the poses curve are solved: linearised (one Gauss-Newton "
            "step of the refinement from the full solution, fast) or exact (each re-solved from scratch)."
        ),
    ] = Refit.linearised,
    solvers: Annotated[
        str, typer.Option(help="Solvers to compare on the same poses, comma-separated, or all or none.")
    ] = "none",
    markdown: Annotated[
        Path | None, typer.Option(help="Markdown report [default: OUTPUT with .md; none for '-o -'].")
    ] = None,
    plots: Annotated[
        Path | None,
        typer.Option(help="Directory of the PNG plots [default: OUTPUT's directory; none for '-o -']."),
    ] = None,
    no_markdown: Annotated[bool, typer.Option("--no-markdown", help="Write no Markdown report.")] = False,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="Draw no plots.")] = False,
    all_plots: Annotated[
        bool,
        typer.Option(
            "--all-plots",
            help="Besides the summary plot, draw the residuals, the poses curve and the 3D scene, each "
            "on its own (slower).",
        ),
    ] = False,
    poses_curve: Annotated[
        bool,
        typer.Option(
            "--poses-curve/--no-poses-curve",
            help="Solve on growing numbers of poses for the error-against-poses curve and plot.",
        ),
    ] = True,
    length_unit: PairLengthUnit = None,
    camera_length_unit: CameraLengthUnit = None,
    robot_poses: RobotPoses = None,
    camera_poses_are: CameraPosesAre = None,
    crlb: Annotated[
        bool,
        typer.Option(
            "--crlb",
            help="Print (and report under crlb) the Cramer-Rao bound of the set's geometry at the estimated "
            "noise, next to the reported 1-sigma.",
        ),
    ] = False,
    timing: Annotated[
        bool, typer.Option("--timing", help="Print the wall time of each step on stderr.")
    ] = False,
    seed: Seed = 0,
    config: ConfigFile = None,
    quiet: Quiet = False,
) -> None:
    """Measure a calibration on a pose set: loop residuals, reprojection RMS through the chain,
    repeat positioning error, errors against a known answer, cross-validation naming poses that
    stand out, and a comparison of solvers (printed as a table, with time). The Markdown report holds
    no wall times, so a re-run writes the same bytes.

    Example: handeye evaluate calib.yaml poses.yaml -o report.yaml --solvers all --cv kfold:5
    """
    with stage_errors("evaluate"):
        from handeye_cli.errors import InputError
        from handeye_cli.io.artefact import all_or_nothing, make_provenance, read_artefact
        from handeye_cli.io.plots import PLOTS
        from handeye_cli.io.posepairs import PairOptions, read_poses
        from handeye_cli.io.views import Calibration, PoseSet
        from handeye_cli.stages import evaluate as stage
        from handeye_cli.stages import evaluate_report as text
        from handeye_cli.stages.evaluate_plot import SUMMARY_PLOT

        clock = _Clock(timing, quiet)

        check_command(ctx, inputs=[calibration, poses, ground_truth], outputs=[output, markdown])
        check_output_path(output)
        to_stdout = str(output) == "-"
        md_path = None if no_markdown else markdown or (None if to_stdout else output.with_suffix(".md"))
        plot_dir = None if no_plots else plots or (None if to_stdout else output.resolve().parent)
        if md_path is not None:
            check_output_path(md_path)
        if plot_dir is not None and not plot_dir.is_dir():
            raise InputError(f"--plots {plot_dir}: not a directory; create it first")
        options = stage.EvaluateOptions(
            cv=cv,
            solvers=stage.parse_solvers(solvers),
            seed=seed,
            curve=poses_curve,
            refit=refit.value,
            crlb=crlb,
        )
        argv, params = invocation(ctx, "evaluate")
        inputs = {str(p): p for p in (calibration, poses, ground_truth) if p is not None}
        prov = make_provenance(argv, params, inputs)
        calib = Calibration.from_doc(read_artefact(calibration, "calibration"), calibration.name)
        # a CSV table does not say its configuration: the calibration's is the one meant, unless given
        cfg = configuration or (calib.configuration if poses.suffix.lower() == ".csv" else None)
        doc = read_poses(
            poses,
            provenance=prov,
            configuration=cfg,
            options=PairOptions.from_params(ctx.params),
            log=lambda message: log(message, quiet),
        )
        pose_set = PoseSet.from_doc(doc, poses.name)
        clock.lap("read the inputs")
        truth = None if ground_truth is None else read_artefact(ground_truth, "ground_truth")
        prefix = "report" if to_stdout else output.stem
        drawn = [SUMMARY_PLOT] + [k for k in PLOTS if all_plots and (poses_curve or k != "convergence")]
        plot_names = {} if plot_dir is None else {k: f"{prefix}_{k}.png" for k in drawn}
        result = stage.run(
            calib, pose_set, options=options, provenance=prov, ground_truth=truth,
            ground_truth_name=None if ground_truth is None else ground_truth.name,
            plots=tuple(plot_names.values()),
        )  # fmt: skip
        clock.lap("measured, cross-validated and compared")
        with all_or_nothing() as batch:  # the report, its Markdown and plots land together, or none
            if plot_dir is not None:
                from handeye_cli.io.plots import report_figures
                from handeye_cli.stages.evaluate_plot import summary_png

                figures = {SUMMARY_PLOT: summary_png(result.report)}
                if all_plots:
                    figures.update(report_figures(result.report, result.scene))
                for key, png in figures.items():
                    batch.write_bytes(plot_dir / plot_names[key], png)
                clock.lap("drew the plots")
            batch.write_artefact(output, result.report)
            if md_path is not None:
                links = {
                    k: Path(os.path.relpath(plot_dir / name, md_path.resolve().parent)).as_posix()
                    for k, name in plot_names.items()
                    if plot_dir is not None  # plot_names is empty without plots
                }
                batch.write_bytes(md_path, text.markdown(result.report, links).encode())
        if result.report.get("comparison"):
            log(text.comparison_table(result.report, result.timings_s), quiet)
        log(text.summary(result.report), quiet)
        clock.lap("wrote the report")


class _Clock:
    """Wall time of each step on stderr, with ``--timing`` (never in a written file)."""

    def __init__(self, on: bool, quiet: bool) -> None:
        import time

        self._now = time.perf_counter
        self._on, self._quiet = on and not quiet, quiet
        self._last = self._now()

    def lap(self, what: str) -> None:
        now = self._now()
        if self._on:
            log(f"timing: {what} in {now - self._last:.2f} s", self._quiet)
        self._last = now
