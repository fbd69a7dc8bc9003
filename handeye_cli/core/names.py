"""The numpy-free vocabulary every layer shares: the configurations and the artefact kinds.

This module imports nothing of ours (and nothing outside the standard library), so
``core`` can name a configuration without importing ``handeye_cli.model`` (which
imports ``core.se3``). ``handeye_cli.model`` re-exports these names.
"""

from __future__ import annotations

from enum import StrEnum


class Configuration(StrEnum):
    """Where the camera sits (docs/frames.md#the-two-configurations)."""

    eye_in_hand = "eye_in_hand"  # camera on the flange: X = flange_T_cam, Y = base_T_target
    eye_to_hand = "eye_to_hand"  # camera fixed: X = base_T_cam, Y = flange_T_target


#: artefact kind -> current schema version; ``schema: handeye/<kind>/<version>``
KINDS: dict[str, int] = {
    "recording": 1,
    "ground_truth": 1,
    "scenario": 1,
    "detections": 1,
    "poseset": 1,
    "calibration": 1,
    "report": 1,
    "objects": 1,
    "grasp_targets": 1,
    "plan": 1,
}


def schema_id(kind: str) -> str:
    """``handeye/<kind>/<version>`` for the current version of ``kind``."""
    return f"handeye/{kind}/{KINDS[kind]}"
