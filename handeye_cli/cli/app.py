"""The `handeye` command: one subcommand per pipeline stage (docs/pipeline.md#stages).

Only typer is imported here; OpenCV, SciPy and mcap are imported inside
the stage functions, so `handeye --help` starts fast.
"""

from __future__ import annotations

import os

# Before numpy loads (the command modules import it): one BLAS/OpenMP thread per process. Our
# linear algebra is many small problems, where BLAS threads only fight over the cores (a refined
# solve at 200 poses took 14 s with the default threads and 3.3 s with one, same result to 1e-11);
# parallelism comes from processes (`detect -j`). A variable set by the user wins.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

from typing import Annotated  # noqa: E402

import typer  # noqa: E402

from handeye_cli import __version__  # noqa: E402

app = typer.Typer(
    name="handeye",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_show_locals=False,
    rich_markup_mode=None,  # plain help text: readable in pipes, man-page like
    help=(
        "Hand-eye calibration for robot vision labs: eye-to-hand and eye-in-hand, 6-DOF arms and "
        "4-DOF (SCARA, Delta, parallel) robots. Artefacts are YAML or MCAP, chosen by extension; "
        "'-' is stdin/stdout. Exit codes: 0 ok, 1 the data cannot give an answer, 2 bad input."
    ),
)


def _version(value: bool) -> None:
    if value:
        print(f"handeye {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")
    ] = False,
) -> None:
    """Hand-eye calibration toolchain."""


def _register() -> None:
    # the command modules hold plain functions and never import `app` back; imports stay cheap (typer, pathlib)
    from handeye_cli.cli import batch, detect, evaluate, filter, grasp, intrinsics, plan, simulate, solve

    app.command(short_help="Re-solve an archive of sessions. e.g. handeye batch sessions/ -o results/")(
        batch.batch
    )
    app.command(short_help="Find the board in every image. e.g. handeye detect session.mcap -o det.yaml")(
        detect.detect
    )
    app.command(
        short_help="Evaluate a calibration on a pose set. e.g. handeye evaluate calib.yaml poses.yaml -o report.yaml"
    )(evaluate.evaluate)
    app.command(
        "filter", short_help="Drop bad frames and motions. e.g. handeye filter det.yaml -o poses.yaml"
    )(filter.filter_)
    app.command(
        short_help="Grasp poses from seen objects. e.g. handeye grasp calib.yaml objects.yaml -o targets.yaml"
    )(grasp.grasp)
    app.command(
        short_help="Calibrate the cameras (and a rig). e.g. handeye intrinsics session/ -o cameras.yaml"
    )(intrinsics.intrinsics)
    app.command(short_help="Plan calibration poses. e.g. handeye plan scenario.yaml -o plan.yaml")(plan.plan)
    app.command(short_help="Simulate a session with ground truth. e.g. handeye simulate sc.yaml -o s.mcap")(
        simulate.simulate
    )
    app.command(short_help="Solve for the camera pose. e.g. handeye solve poses.yaml -o calib.yaml")(
        solve.solve
    )


_register()


#: glibc's malloc for a one-shot process of large numpy arrays (``mallopt`` parameter, value): a fixed mmap
#: threshold at its 32 MiB ceiling (the dynamic one moves each freed block back to fresh pages), freed
#: memory kept for reuse (trim at 1 GiB), the heap grown 256 MiB at a time. A 100,000-pair solve: 0.5 s
#: less system time (page faults), the same peak memory. ``MALLOC_*_`` set by the user wins.
_MALLOPT = {"MALLOC_MMAP_THRESHOLD_": (-3, 32 << 20), "MALLOC_TRIM_THRESHOLD_": (-1, 1 << 30),
            "MALLOC_TOP_PAD_": (-2, 256 << 20)}  # fmt: skip


def _tune_malloc() -> None:
    """:data:`_MALLOPT` through ``mallopt`` on Linux; nothing elsewhere or where libc has none."""
    import sys

    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return
    for name, (param, value) in _MALLOPT.items():
        if name not in os.environ:
            mallopt(param, value)


def main() -> None:
    """Console-script entry point."""
    _tune_malloc()
    app()
