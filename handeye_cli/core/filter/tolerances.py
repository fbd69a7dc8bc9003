"""Default tolerances of ``handeye filter`` from the set's own noise (docs/invariants-and-conventions.md#tolerances).

An absolute tolerance suits one camera and one robot: 1 px of reprojection
error is generous for a 640x480 camera and tight for a 12-megapixel one, and
0.5 deg / 2 mm on the screw invariants drops good frames of a noisy arm.
Here each tolerance is ``TOL_SIGMAS`` robust standard deviations (``1.4826``
times the median absolute deviation, which outliers fewer than half the
values do not move) beyond the median of the statistic it bounds, never
below a floor:

* reprojection: the per-frame RMS of each camera (``reproj_rms_px``), floor
  :data:`MIN_REPROJ_PX`;
* rotation angle: the per-pair difference of robot and camera rotation angles,
  floor :data:`MIN_ANGLE_TOL_DEG`;
* pitch: the per-pair difference of the translations along the screw axis,
  over pairs rotating at least ``DEFAULT_MIN_ANGLE_DEG`` (their axis is well
  defined), floor :data:`MIN_PITCH_TOL_MM`; the per-pair pitch tolerance
  still grows for smaller rotations (:func:`pair_consistency`).

Outliers sit far outside: a wrong pairing differs by degrees, a bad
detection by several times the typical RMS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core.filter._common import DEFAULT_MIN_ANGLE_DEG
from handeye_cli.core.filter.invariants import pair_consistency
from handeye_cli.core.filter.pairs import motion_pairs
from handeye_cli.core.names import Configuration

#: Median absolute deviation to standard deviation, for a Gaussian.
MAD_TO_SIGMA = 1.4826
#: A tolerance lies this many robust standard deviations beyond the median: a Gaussian value
#: exceeds it once in 1.7 million, so a clean set loses nothing.
TOL_SIGMAS = 5.0
#: Floors: below these a frame is fine whatever its set's spread (sub-pixel corners, encoder and
#: board-pose resolution); they also keep noise-free data from a zero tolerance.
MIN_REPROJ_PX = 0.5
MIN_ANGLE_TOL_DEG = 0.02
MIN_PITCH_TOL_MM = 0.1
#: Fewest values a robust spread is computed from; with fewer the floor applies.
MIN_SAMPLES = 3


@dataclass(frozen=True)
class Tolerance:
    """One tolerance and where it came from.

    Attributes
    ----------
    name : str
        The option it stands for (``max_reproj_px``, ``angle_tol_deg``, ``pitch_tol_mm``).
    value : float
        The tolerance, in the unit its name ends with.
    auto : bool
        Derived from the data (else given on the command line).
    median, sigma : float or None
        Median and robust standard deviation (1.4826 MAD) of the statistic; None when given or
        when too few values.
    n : int
        Number of values the spread came from (0 when given).
    floor : float or None
        The floor that applied.
    """

    name: str
    value: float
    auto: bool
    median: float | None = None
    sigma: float | None = None
    n: int = 0
    floor: float | None = None

    def describe(self) -> str:
        """The tolerance with its numbers, for stderr."""
        unit = self.name.rsplit("_", 1)[-1]
        if not self.auto:
            return f"{self.value:.3g} {unit} (given)"
        if self.median is None or self.sigma is None:
            return f"{self.value:.3g} {unit} (auto: the floor; only {self.n} values to measure the noise)"
        at_floor = " = the floor" if self.floor is not None and self.value == self.floor else ""
        return (
            f"{self.value:.3g} {unit} (auto: median {self.median:.3g} + {TOL_SIGMAS:g} x robust sigma "
            f"{self.sigma:.3g} over {self.n} values, floor {self.floor:g}{at_floor})"
        )

    def to_dict(self) -> dict[str, object]:
        """For the artefact's ``checks``."""
        out: dict[str, object] = {
            "value": float(self.value),
            "source": "auto" if self.auto else "given",
            "words": self.describe(),
        }
        if self.auto:
            out.update(n=int(self.n), floor=float(self.floor) if self.floor is not None else None)
            if self.median is not None and self.sigma is not None:
                out.update(median=float(self.median), robust_sigma=float(self.sigma))
        return out


def robust_tolerance(name: str, values: np.ndarray, floor: float, *, absolute: bool = False) -> Tolerance:
    """``max(|median| + TOL_SIGMAS * 1.4826 * MAD, floor)`` of the finite ``values``.

    ``absolute``: the tolerance bounds ``|value|`` (a difference that is 0 for a consistent pair), so
    the median's magnitude is used; else it bounds the value itself (a non-negative RMS).
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < MIN_SAMPLES:
        return Tolerance(name, float(floor), True, n=int(v.size), floor=float(floor))
    median = float(np.median(v))
    sigma = MAD_TO_SIGMA * float(np.median(np.abs(v - median)))
    centre = abs(median) if absolute else median
    return Tolerance(
        name, max(centre + TOL_SIGMAS * sigma, float(floor)), True, median, sigma, int(v.size), floor
    )


def given(name: str, value: float) -> Tolerance:
    """A tolerance from the command line."""
    return Tolerance(name, float(value), False)


def reprojection_tolerance(reproj_rms_px: np.ndarray) -> Tolerance:
    """The reprojection tolerance of one camera from its frames' RMS reprojection errors, px."""
    return robust_tolerance("max_reproj_px", reproj_rms_px, MIN_REPROJ_PX)


def invariant_tolerances(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration
) -> tuple[Tolerance, Tolerance]:
    """``(angle_tol_deg, pitch_tol_mm)`` from the screw-invariant differences of the set's motion pairs.

    The pairs are :func:`handeye_cli.core.filter.pairs.motion_pairs` (every pair up to 100 frames).
    Each outlier frame spoils only its own pairs, a fraction ``2 / N`` of all pairs, far too few to
    move a median.
    """
    pc = pair_consistency(
        base_T_flange, cam_T_target, configuration, pairs=motion_pairs(base_T_flange, configuration)
    )
    angle = robust_tolerance("angle_tol_deg", pc.angle_diff_deg, MIN_ANGLE_TOL_DEG, absolute=True)
    clear = np.minimum(pc.angle_robot_deg, pc.angle_camera_deg) >= DEFAULT_MIN_ANGLE_DEG
    pitch_values = pc.pitch_diff_mm[clear] if np.sum(clear) >= MIN_SAMPLES else pc.pitch_diff_mm
    pitch = robust_tolerance("pitch_tol_mm", pitch_values, MIN_PITCH_TOL_MM, absolute=True)
    return angle, pitch
