"""`handeye batch ARCHIVE -o OUT`: re-solve every session of an archive, locally or on Dask."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from handeye_cli.cli._common import Quiet, check_command, log, stage_errors


def batch(
    ctx: typer.Context,
    archive: Annotated[
        Path,
        typer.Argument(
            help="Folder of sessions (each a sub-folder or file: recording, detections, poses, pose-pair "
            "table) or a text file listing them, one path a line."
        ),
    ],
    output: Annotated[
        Path, typer.Option("-o", "--output", help="Folder of the results: OUT/<session>/, summary, drift.")
    ],
    pipeline: Annotated[
        Path | None,
        typer.Option(
            help="YAML naming the stages (stages: [...]) and each stage's options (detect: {...}, filter: "
            "{...}, solve: {...}, evaluate: {...}), keyed by option name as provenance.parameters records.",
        ),
    ] = None,
    jobs: Annotated[
        int | None,
        typer.Option("--jobs", "-j", min=1, max=1024, help="Worker processes [default: all cores]."),
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option(help="Dask scheduler address (tcp://host:8786): one task per session on that cluster."),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Redo sessions whose outputs are up to date.")
    ] = False,
    jump_sigma: Annotated[
        float,
        typer.Option(
            min=0.1,
            max=1e3,
            help="A change between consecutive sessions beyond this many combined sigmas "
            "is a jump in the drift report.",
        ),
    ] = 3.0,
    quiet: Quiet = False,
) -> None:
    """Run every session through the stages its content needs, with default options or those of
    --pipeline: recording -> detect, filter, solve, evaluate; detections -> filter, solve, evaluate;
    pose set or pose-pair table -> solve, evaluate. Writes OUT/<session>/ (artefacts and a record of
    what made them), OUT/summary.csv and OUT/summary.yaml (one row per session: status, calibration,
    1-sigma, loop residuals, observability, date) and OUT/drift.png. A session whose outputs were
    made from the same input bytes and parameters is skipped. Exit 1 when any session failed.

    Example: handeye batch sessions/ -o results/ --pipeline pipeline.yaml -j 2
    """
    with stage_errors("batch"):
        import math

        from handeye_cli.errors import InputError, UnsolvableError
        from handeye_cli.io.artefact import atomic_write_bytes, make_provenance, write_artefact
        from handeye_cli.io.yaml_codec import load
        from handeye_cli.stages import batch as stage
        from handeye_cli.stages import batch_summary as summary_mod

        check_command(ctx, inputs=[archive, pipeline], outputs=[output])
        if not math.isfinite(jump_sigma):
            raise InputError(f"--jump-sigma {jump_sigma}: expected a finite number")
        if output.exists() and not output.is_dir():
            raise InputError(f"{output}: exists and is not a folder")
        if not output.resolve().parent.is_dir():
            raise InputError(f"{output}: cannot write, directory '{output.resolve().parent}' does not exist")
        plan = stage.Pipeline()
        if pipeline is not None:
            from handeye_cli.io.artefact import read_bytes

            plan = stage.Pipeline.from_doc(load(read_bytes(pipeline), str(pipeline)), str(pipeline))
        # how the work was spread (--jobs, --scheduler, --force) is not part of the result
        params = {"pipeline": plan.to_doc(), "jump-sigma": jump_sigma}
        # basenames, as every artefact's provenance has them
        argv = ["batch", archive.name, "-o", output.name]
        argv += ["--pipeline", pipeline.name] if pipeline is not None else []
        argv += ["--jump-sigma", str(jump_sigma)] if jump_sigma != 3.0 else []
        inputs = {str(pipeline): pipeline} if pipeline is not None else {}
        prov = make_provenance(argv, params, inputs)
        summary, rows = stage.run(
            archive,
            output,
            plan,
            jobs=jobs or stage.default_jobs(),
            scheduler=scheduler,
            force=force,
            jump_sigma=jump_sigma,
            provenance=prov,
            log=lambda message: log(message, quiet),
        )
        atomic_write_bytes(output / "summary.csv", summary_mod.summary_csv(summary["rows"]))
        write_artefact(output / "summary.yaml", summary)
        atomic_write_bytes(output / "drift.png", summary_mod.drift_png(rows))
        counts = ", ".join(f"{n} {status}" for status, n in summary["status_counts"].items())
        log(f"{summary['sessions']} sessions: {counts}; summary in {output / 'summary.csv'}", quiet)
        for jump in summary["jumps"]:
            unit = "deg" if jump["what"] == "rotation" else "mm"
            log(
                f"jump: {jump['transform']} {jump['what']} {jump['before']} -> {jump['after']}: "
                f"{jump[f'step_{unit}']:.3f} {unit}, more than the {jump[f'allowed_{unit}']:.3f} {unit} "
                f"its 1-sigma allow",
                quiet,
            )
        failed = [r for r in summary["rows"] if r["status"] != "ok"]
        if failed:
            raise UnsolvableError(
                f"{len(failed)} of {summary['sessions']} sessions failed (first: {failed[0]['session']}: "
                f"{failed[0]['status']}: {failed[0]['message']}); see {output / 'summary.csv'}"
            )
