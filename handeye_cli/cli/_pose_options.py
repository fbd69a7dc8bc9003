"""Robot-pose convention options shared by `detect` and the pose-pair tables of `filter` / `solve`.

Kept tiny on purpose (two options): what the convention diagnosis finds is fixed with one of these
flags, named the same everywhere.
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer


class LengthUnitChoice(StrEnum):
    """Unit of the robot pose translations as the files hold them."""

    m = "m"
    mm = "mm"


class RobotPosesChoice(StrEnum):
    """What the robot pose files hold."""

    base_T_flange = "base_T_flange"  # the flange in the base frame (the usual)
    flange_T_base = "flange_T_base"  # its inverse: the base in the flange frame


LengthUnit = Annotated[
    LengthUnitChoice | None,
    typer.Option(
        "--length-unit",
        help="Unit of the robot pose translations in the input: m or mm "
        "[default: the format's, else found from their magnitudes and said].",
    ),
]
RobotPoses = Annotated[
    RobotPosesChoice | None,
    typer.Option(
        "--robot-poses",
        help="What the robot poses in the input are: base_T_flange (flange in base) or flange_T_base "
        "(base in flange, inverted on reading) [default: base_T_flange].",
    ),
]


# --- pose-pair inputs of `filter` / `solve` (docs/pose-pairs.md) ---------------------------------


class CameraPosesChoice(StrEnum):
    """What the camera (board) poses in a pose-pair input are."""

    cam_T_target = "cam_T_target"  # the board in the camera frame, as PnP gives it (the usual)
    target_T_cam = "target_T_cam"  # its inverse: the camera in the board frame


PairLengthUnit = Annotated[
    LengthUnitChoice | None,
    typer.Option(
        "--length-unit",
        help="Unit of the translations in a pose-pair input, robot and camera: m or mm "
        "[default: found from their magnitudes and said].",
    ),
]
CameraLengthUnit = Annotated[
    LengthUnitChoice | None,
    typer.Option(
        "--camera-length-unit",
        help="Unit of the camera translations when it differs from --length-unit: m or mm.",
    ),
]
CameraPosesAre = Annotated[
    CameraPosesChoice | None,
    typer.Option(
        "--camera-poses-are",
        help="What the camera poses in a pose-pair input are: cam_T_target (board in camera) or "
        "target_T_cam (camera in board, inverted on reading) [default: the format's].",
    ),
]
CameraPoses = Annotated[
    Path | None,
    typer.Option(
        "--camera-poses",
        help="Camera pose stream (t, x, y, z, qx, qy, qz, qw per line) paired by time with the robot "
        "stream given as input.",
    ),
]
Every = Annotated[
    int | None, typer.Option("--every", help="Two streams: take every N-th paired camera pose.")
]
MinMotionDeg = Annotated[
    float | None,
    typer.Option(
        "--min-motion-deg",
        help="Two streams: keep a pair when the robot turned this much since the last kept, deg "
        "[default: 10x the camera stream's noise].",
    ),
]
MinMotionMm = Annotated[
    float | None,
    typer.Option(
        "--min-motion-mm",
        help="Two streams: or moved this much, mm [default: 10x the camera stream's noise].",
    ),
]
MaxDtMs = Annotated[
    float | None,
    typer.Option(
        "--max-dt-ms",
        help="Two streams: a robot sample within this of each camera stamp, ms "
        "[default: the robot stream's median interval].",
    ),
]
TimeOffsetMs = Annotated[
    float | None,
    typer.Option("--time-offset-ms", help="Two streams: camera clock minus robot clock, ms [default: 0]."),
]
