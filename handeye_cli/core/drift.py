"""Drift of a calibration over sessions: where did it jump by more than its uncertainty allows?

A camera mount that moved shows as a step between two consecutive sessions (in date order)
larger than both sessions' uncertainty explains. Translation is judged per axis of X's left
frame, rotation by the angle of the relative rotation; both against ``k`` combined 1-sigma
(the two sessions' sigmas added in quadrature, as for independent estimates).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3

AXES = ("x", "y", "z")


@dataclass(frozen=True)
class Jump:
    """One step between session ``before`` and session ``after`` (indices in the order given)."""

    before: int
    after: int
    what: str  # "t_x", "t_y", "t_z" (mm) or "rotation" (deg)
    step: float  # the change: mm for a translation axis, deg for the rotation
    allowed: float  # k times the combined 1-sigma, same unit

    @property
    def ratio(self) -> float:
        """How many times the allowed step it is."""
        return self.step / self.allowed if self.allowed > 0 else float("inf")


def find_jumps(
    X: np.ndarray, rot_sigma_deg: np.ndarray, trans_sigma_mm: np.ndarray, *, k: float = 3.0
) -> list[Jump]:
    """Steps between consecutive calibrations larger than ``k`` combined sigmas.

    Parameters
    ----------
    X : ndarray, shape (N, 4, 4)
        The calibrated transform of each session, in order (date, else index); metres.
    rot_sigma_deg, trans_sigma_mm : ndarray, shape (N, 3)
        Each session's 1-sigma per axis; NaN where unknown (that step is not judged).
    k : float
        How many combined sigmas a step may take before it counts as a jump.

    Returns
    -------
    list of Jump
        In session order; translation axes before the rotation at the same step.
    """
    X = np.asarray(X, float)
    rot_sigma_deg = np.asarray(rot_sigma_deg, float).reshape(-1, 3)
    trans_sigma_mm = np.asarray(trans_sigma_mm, float).reshape(-1, 3)
    if not (len(X) == len(rot_sigma_deg) == len(trans_sigma_mm)):
        raise ValueError("X, rot_sigma_deg and trans_sigma_mm need one row per session")
    if not k > 0:
        raise ValueError(f"k must be positive, got {k}")
    jumps: list[Jump] = []
    for i in range(1, len(X)):
        dt_mm = 1e3 * np.abs(X[i, :3, 3] - X[i - 1, :3, 3])
        allowed_t = k * np.hypot(trans_sigma_mm[i], trans_sigma_mm[i - 1])
        for axis, step, allowed in zip(AXES, dt_mm, allowed_t, strict=True):
            if np.isfinite(allowed) and step > allowed:
                jumps.append(Jump(i - 1, i, f"t_{axis}", float(step), float(allowed)))
        angle_deg = float(np.degrees(se3.rotation_distance(X[i - 1, :3, :3], X[i, :3, :3])))
        allowed_r = k * float(np.sqrt(np.sum(rot_sigma_deg[i] ** 2) + np.sum(rot_sigma_deg[i - 1] ** 2)))
        if np.isfinite(allowed_r) and angle_deg > allowed_r:
            jumps.append(Jump(i - 1, i, "rotation", angle_deg, allowed_r))
    return jumps
