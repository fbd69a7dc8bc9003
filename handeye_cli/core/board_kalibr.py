"""Kalibr's AprilGrid: its target YAML read as our board keys, and its frame next to ours (docs/boards.md)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from handeye_cli.errors import InputError

if TYPE_CHECKING:
    from handeye_cli.core.board import BoardSpec

#: Kalibr's AprilGrid keys (target YAML of ``kalibr_calibrate_cameras``), read by ``BoardSpec.from_dict``.
KALIBR_KEYS = ("target_type", "tagRows", "tagCols", "tagSize", "tagSpacing")


def aprilgrid_kalibr_T_target(board: BoardSpec) -> np.ndarray:
    """Our target frame in Kalibr's AprilGrid frame (origin bottom-left of tag 0, y up, z out), (4, 4)."""
    if board.type != "aprilgrid":
        raise InputError(f"board ({board.type}): not an aprilgrid")
    top = (board.squares_y - 1) * board.square_m + board.marker_m
    return np.array([[1.0, 0, 0, 0], [0, -1.0, 0, top], [0, 0, -1.0, 0], [0, 0, 0, 1.0]])


def from_kalibr(d: dict[str, Any]) -> dict[str, Any]:
    """Our keys from Kalibr's AprilGrid target YAML (``target_type: aprilgrid``, metres, spacing ratio)."""
    if d.get("target_type", "aprilgrid") != "aprilgrid":
        raise InputError(
            f"board: Kalibr target_type {d.get('target_type')!r} is not supported (aprilgrid is)"
        )
    missing = [k for k in ("tagRows", "tagCols", "tagSize", "tagSpacing") if d.get(k) is None]
    if missing:
        raise InputError(f"board: Kalibr aprilgrid is missing {missing[0]!r}")
    try:
        size_mm, ratio = float(d["tagSize"]) * 1000.0, float(d["tagSpacing"])
    except (TypeError, ValueError) as err:
        raise InputError("board: Kalibr tagSize and tagSpacing must be numbers") from err
    out = {k: v for k, v in d.items() if k not in KALIBR_KEYS}
    out.update(
        type="aprilgrid",
        squares_x=d["tagCols"],
        squares_y=d["tagRows"],
        marker_mm=size_mm,
        square_mm=size_mm * (1.0 + ratio),
    )
    return out
