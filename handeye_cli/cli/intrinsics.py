"""`handeye intrinsics SOURCE -o CAMERA.yaml`: calibrate the cameras themselves (docs/intrinsics.md)."""

from __future__ import annotations

import os
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from handeye_cli.cli._common import (
    ConfigFile,
    Quiet,
    check_command,
    check_output_path,
    log,
    read_board,
    stage_errors,
)


class Model(StrEnum):
    plumb_bob = "plumb_bob"
    rational_polynomial = "rational_polynomial"
    thin_prism = "thin_prism"
    equidistant = "equidistant"


class Loss(StrEnum):
    linear = "linear"
    soft_l1 = "soft_l1"


class Format(StrEnum):
    opencv = "opencv"
    ros = "ros"
    ours = "ours"


def intrinsics(
    ctx: typer.Context,
    source: Annotated[
        Path,
        typer.Argument(
            help="A recording detect reads (bag, MCAP, folder of images) or a detections artefact."
        ),
    ],
    output: Annotated[
        Path,
        typer.Option(
            "-o",
            "--output",
            help="Camera file: cameras*.yaml is ours, *camera_info*.yaml ROS, else OpenCV FileStorage; a rig "
            "in OpenCV/ROS form writes cam<N>_<name> per camera.",
        ),
    ],
    format: Annotated[
        Format | None, typer.Option("--format", help="opencv, ros or ours [default: from the name].")
    ] = None,
    model: Annotated[Model, typer.Option(help="Distortion model.")] = Model.plumb_bob,
    fix_principal_point: Annotated[bool, typer.Option(help="Hold cx, cy at the image centre.")] = False,
    fix_aspect_ratio: Annotated[bool, typer.Option(help="Hold fx = fy.")] = False,
    fix: Annotated[
        list[str] | None,
        typer.Option(help="Hold a coefficient at zero (k1..k6, p1/p2 together, s1..s4 together); repeat."),
    ] = None,
    loss: Annotated[
        Loss, typer.Option(help="linear (OpenCV's) or soft_l1 (robust to bad corners).")
    ] = Loss.linear,
    keep_outliers: Annotated[
        bool, typer.Option(help="Keep views whose RMS exceeds median + 3.5 x 1.4826 x MAD of the views'.")
    ] = False,
    select: Annotated[
        int | None, typer.Option(help="Use the N views that cover the image and the tilts best, per camera.")
    ] = None,
    coverage: Annotated[
        Path | None, typer.Option(help="PNG of where the corners fell and of the board tilts.")
    ] = None,
    board: Annotated[
        Path | None,
        typer.Option(
            help="Board spec YAML (at most 10000 squares, a sanity limit that max_squares: N in the spec "
            "raises) [default: the recording's]."
        ),
    ] = None,
    image_topic: Annotated[
        list[str] | None, typer.Option(help="Image topic, once per camera; cam0 first.")
    ] = None,
    intrinsics_file: Annotated[
        Path | None,
        typer.Option("--intrinsics", help="A folder's intrinsics file, a first guess for the detection."),
    ] = None,
    sync_tol_ms: Annotated[
        float, typer.Option(help="Images of a rig this close in time form one frame, ms.")
    ] = 5.0,
    jobs: Annotated[
        int, typer.Option("--jobs", "-j", help="Worker processes, 0 (all cores) to 1024 (a sanity limit).")
    ] = 0,
    config: ConfigFile = None,
    quiet: Quiet = False,
) -> None:
    """Calibrate each camera's intrinsics from views of the board, and a rig's cam0_T_camK.

    Prints every parameter with its 1-sigma, the outlier views dropped and the threshold, and
    warns of image regions without corners.

    Example: handeye intrinsics sample_data/eih_arm6_stereo/session -o cameras.yaml --coverage cov.png
    """
    with stage_errors("intrinsics"):
        from handeye_cli.core.intrinsics import IntrinsicsOptions
        from handeye_cli.errors import InputError
        from handeye_cli.io import camera_files
        from handeye_cli.io.artefact import atomic_write_bytes
        from handeye_cli.stages import intrinsics as stage

        check_command(ctx, inputs=[source, board, intrinsics_file], outputs=[output, coverage])
        check_output_path(output)
        if coverage is not None:
            check_output_path(coverage)
        fmt = camera_files.format_of(output, format.value if format else None)
        camera_files._check_suffix(output, fmt)
        if select is not None and select < 3:
            raise InputError(f"--select {select}: must be at least 3")
        opts = stage.Options(
            intrinsics=IntrinsicsOptions(
                model=model.value,
                fix_principal_point=fix_principal_point,
                fix_aspect_ratio=fix_aspect_ratio,
                fix=tuple(fix or ()),
                loss=loss.value,
                drop_outliers=not keep_outliers,
            ),
            select=select,
        )
        views = _views(
            source, board, image_topic, intrinsics_file, sync_tol_ms, jobs or os.cpu_count() or 1, quiet
        )
        out = stage.run(views, opts)
        entries = stage.camera_entries(out)
        files = camera_files.encode_cameras(output, entries, fmt)  # everything encoded before writing
        png = camera_files.coverage_png(out.coverage) if coverage is not None else None
        for path, data in files.items():
            atomic_write_bytes(path, data)
        if png is not None and coverage is not None:
            atomic_write_bytes(coverage, png)
        log(stage.summary(out), quiet)
        log(f"wrote {', '.join(str(p) for p in files)} ({fmt})", quiet)


def _views(
    source: Path, board: Path | None, image_topic, intrinsics_file, sync_tol_ms: float, jobs: int, quiet: bool
):
    from handeye_cli.convert import board_from_dict
    from handeye_cli.errors import InputError
    from handeye_cli.stages import intrinsics as stage

    if (
        source.is_file()
        and source.suffix.lower() in (".yaml", ".yml")
        or (source.suffix.lower() == ".mcap" and _is_detections(source))
    ):
        from handeye_cli.io.artefact import read_artefact

        doc = read_artefact(source, "detections")
        if board is not None:
            doc = {**doc, "board": read_board(board).to_dict()}
        return stage.views_from_detections(doc)
    from handeye_cli.io.readers import open_recording
    from handeye_cli.io.recording import read_manifest

    manifest = read_manifest(source) or {}
    if board is not None:
        spec = read_board(board)
    elif "board" in manifest:
        spec = board_from_dict(manifest["board"])
    else:
        raise InputError(f"{source}: the recording does not describe its board; pass --board board.yaml")
    import tempfile

    with tempfile.TemporaryDirectory(prefix="handeye-intrinsics-") as tmp:
        try:
            rec = open_recording(source, image_topics=image_topic or None, intrinsics=intrinsics_file)
        except InputError as err:
            # a folder that came without intrinsics (what this command makes): detect with a nominal camera
            if not (source.is_dir() and intrinsics_file is None and "no intrinsics files for" in str(err)):
                raise
            seed, note = _nominal_camera(source, Path(tmp))
            log(f"note: {source}: no intrinsics file; {note}", quiet)
            rec = open_recording(source, image_topics=image_topic or None, intrinsics=seed)
            first = stage.views_from_recording(rec, spec, jobs=jobs, sync_tol_ms=sync_tol_ms)
            if len(first.views.get("cam0", [])) < 3:
                return first
            # the nominal camera loses views (ChArUco interpolation and the pose check use it): detect
            # again with a first plumb_bob estimate
            import numpy as np

            from handeye_cli.core.intrinsics import calibrate

            w, h = first.sizes["cam0"]
            est = calibrate(first.views["cam0"], w, h)
            seed = Path(tmp) / "first.npz"
            np.savez(seed, cameraMatrix=est.K, distCoeffs=est.dist, image_size=np.array([w, h]))
            log(
                f"note: detecting again with a first estimate from {len(est.views)} views "
                f"(fx {est.K[0, 0]:.1f} px, RMS {est.rms_px:.3f} px)",
                quiet,
            )
            rec = open_recording(source, image_topics=image_topic or None, intrinsics=seed)
        for warning in rec.warnings:
            log(f"warning: {warning}", quiet)
        return stage.views_from_recording(rec, spec, jobs=jobs, sync_tol_ms=sync_tol_ms)


_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")


def _nominal_camera(folder: Path, tmp: Path) -> tuple[Path, str]:
    """An .npz seed for the detection: f = the image width (about 53 deg across), centre, no distortion."""
    import cv2
    import numpy as np

    from handeye_cli.errors import InputError

    candidates = [*folder.glob("*"), *folder.glob("*/*")]  # the folder and its image folder
    images = sorted(p for p in candidates if p.suffix.lower() in _IMAGE_SUFFIXES and p.is_file())
    first = next((img for p in images if (img := cv2.imread(str(p), cv2.IMREAD_UNCHANGED)) is not None), None)
    if first is None:
        raise InputError(f"{folder}: no readable image to size a nominal camera; pass --intrinsics FILE")
    h, w = first.shape[:2]
    K = np.array([[float(w), 0.0, (w - 1) / 2], [0.0, float(w), (h - 1) / 2], [0.0, 0.0, 1.0]])
    path = tmp / "nominal.npz"
    np.savez(path, cameraMatrix=K, distCoeffs=np.zeros(5), image_size=np.array([w, h]))
    return path, f"detecting with a nominal camera (f = {w} px, centre, no distortion)"


def _is_detections(path: Path) -> bool:
    """An .mcap that is one of our artefacts (detections) rather than a recording."""
    try:
        from handeye_cli.io.artefact import read_artefact

        read_artefact(path, "detections")
        return True
    except Exception:  # noqa: BLE001  (a recording is not an artefact: any failure says so)
        return False
