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
    # each module adds its command to `app`; imports stay cheap (typer, pathlib)
    from handeye_cli.cli import batch, detect, evaluate, filter, grasp, intrinsics, plan, simulate, solve  # noqa: F401


_register()


def main() -> None:
    """Console-script entry point."""
    app()
