"""`handeye simulate SCENARIO -o OUTPUT`: a recording (or a later stage's input) with ground truth."""

from __future__ import annotations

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


class Emit(StrEnum):
    recording = "recording"
    detections = "detections"
    poseset = "poseset"


def _sibling(output: Path, suffix: str) -> Path:
    if output.suffix:
        return output.with_name(f"{output.stem}.{suffix}.yaml")
    return output / f"{suffix}.yaml"


def _inside(path: Path, folder: Path) -> bool:
    return path.resolve().parent == folder.resolve()


def simulate(
    ctx: typer.Context,
    scenario: Annotated[
        Path,
        typer.Argument(
            help="Scenario YAML (schemas/scenario.v1.json); '-' for stdin. Its board: at most 10000 squares, "
            "a sanity limit that max_squares: N in the board raises."
        ),
    ],
    output: Annotated[
        Path,
        typer.Option(
            "-o",
            "--output",
            help="Recording: a .mcap file or a folder (no suffix); for --emit, a .yaml/.mcap.",
        ),
    ],
    emit: Annotated[
        Emit, typer.Option(help="What to write: a recording with images, or a later stage's input.")
    ] = (Emit.recording),
    ground_truth: Annotated[
        Path | None,
        typer.Option(
            help="Where to write the ground truth [default: OUTPUT.ground_truth.yaml, or inside the folder]."
        ),
    ] = None,
    objects: Annotated[
        Path | None,
        typer.Option(
            help="Object observations for `grasp`, when the scenario has objects [default: beside OUTPUT]."
        ),
    ] = None,
    seed: Seed = 0,
    config: ConfigFile = None,
    quiet: Quiet = False,
) -> None:
    """Simulate a calibration session from a scenario, deterministic for a given --seed.

    Example: handeye simulate sample_data/e2h_parallel4/scenario.yaml -o session.mcap --seed 0
    """
    with stage_errors("simulate"):
        from handeye_cli.errors import InputError
        from handeye_cli.io.artefact import all_or_nothing, make_provenance, read_artefact
        from handeye_cli.io.recording import write_recording_folder, write_recording_mcap
        from handeye_cli.io.yaml_codec import dump as dump_yaml
        from handeye_cli.stages import simulate as stage

        is_folder = emit is Emit.recording and output.suffix == ""
        to_stdout = str(output) == "-"
        gt_path = ground_truth or (None if to_stdout else _sibling(output, "ground_truth"))
        obj_path = objects or (None if to_stdout else _sibling(output, "objects"))
        check_command(ctx, inputs=[scenario], outputs=[output, gt_path, obj_path])
        if emit is Emit.recording and not is_folder and output.suffix != ".mcap":
            raise InputError(f"{output}: a recording is a .mcap file or a folder (no suffix)")
        if emit is Emit.recording and to_stdout:
            raise InputError("-o -: a recording cannot go to stdout; give a .mcap file or a folder")
        if gt_path is None:
            raise InputError("-o -: the ground truth needs a file of its own; pass --ground-truth")
        # every output's directory must exist (or be the recording folder) before anything is done
        for path in (output, gt_path, obj_path):
            if path is not None and not (is_folder and _inside(path, output)):
                check_output_path(path)
        doc = read_artefact(scenario, "scenario")
        argv, params = invocation(ctx, "simulate")
        prov = make_provenance(argv, params, {str(scenario): scenario})
        sess = stage.run(doc, source=str(scenario), seed=seed)
        log(f"simulated {len(sess.session.frames)} frames ({sess.session.scenario.name})", quiet)

        truth = stage.ground_truth_doc(sess, prov)
        objects_doc = stage.objects_doc(sess, prov) if obj_path is not None else None
        # companions: outputs inside the recording folder, written with it (and replaced with it)
        inside: dict[str, bytes] = {}
        with all_or_nothing() as batch:  # all outputs land, or none
            for path, out_doc in ((gt_path, truth), (obj_path, objects_doc)):
                if path is None or out_doc is None:  # no objects file without objects
                    continue
                if is_folder and _inside(path, output):
                    from handeye_cli.io import schema

                    schema.validate(out_doc, source=str(path))
                    inside[Path(path).name] = dump_yaml(out_doc)
                else:
                    batch.write_artefact(path, out_doc)
            if emit is Emit.recording:
                manifest = stage.recording_doc(sess, prov, channels=not is_folder)
                images = stage.render_images(sess)
                cameras, poses = manifest["cameras"], stage.robot_stream(sess)
                if is_folder:
                    write_recording_folder(
                        output, manifest=manifest, cameras=cameras, images=images, robot_poses=poses,
                        companions=inside,
                    )  # fmt: skip
                else:
                    write_recording_mcap(
                        output, manifest=manifest, cameras=cameras, images=images, robot_poses=poses
                    )
            elif emit is Emit.detections:
                batch.write_artefact(output, stage.detections_doc(sess, prov))
            else:
                batch.write_artefact(output, stage.poseset_doc(sess, prov))
        log(f"wrote {output} and {gt_path}", quiet)
