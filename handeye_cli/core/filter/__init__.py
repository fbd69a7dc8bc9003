"""The maths of ``handeye filter``: which frames to keep, and whether they suffice (docs/invariants-and-conventions.md).

A package of one module per question; this ``__init__`` re-exports the public names.

Numpy in, numpy out; nothing here reads a file or prints. Poses come in as
stacks ``base_T_flange`` (robot, ``(N, 4, 4)``) and ``cam_T_target``
(camera, ``(N, 4, 4)``), metres, with the letters of section 2:

* eye-in-hand: ``X = flange_T_cam``, ``Y = base_T_target``, ``P_i X C_i = Y``;
* eye-to-hand: ``X = base_T_cam``, ``Y = flange_T_target``, ``P_i Y = X C_i``.

Five functions, each returning a plain dataclass with reasons in words:

* :func:`pair_consistency`: the screw invariants of every motion pair, no solve (section 5);
* :func:`ransac_frames`: seeded RANSAC over frames; the invariants pre-screen each sample,
  loop residuals of the chain solved from it score every frame (sections 3, 5 and 8);
* :func:`nontrivial_check`: does the set determine X (sections 4 and 6);
* :func:`best_subset`: the N frames that determine X best (section 6);
* :func:`diagnose_conventions`: inverted poses, a swapped configuration, millimetres for metres
  (section 5).

On a 4-DOF robot ``t_X`` along the rotation axis is unobservable from motion
(section 4). The solves here leave it at 0, which moves ``Y`` with it and
leaves every loop residual unchanged; the height is fixed later by ``solve``.
"""

from handeye_cli.core.filter._common import (
    CONVENTION_RATIO,
    DEFAULT_ANGLE_TOL_DEG,
    DEFAULT_MAX_ANGLE_DEG,
    DEFAULT_MIN_ANGLE_DEG,
    DEFAULT_MIN_RELATIVE_SV,
    DEFAULT_PITCH_TOL_MM,
    MIN_AXIS_SEPARATION_DEG,
    MM_PER_M,
    PITCH_SIGNAL_RTOL,
    RANSAC_CONFIDENCE,
    RANSAC_REFITS,
    RANSAC_SAMPLE_SIZE,
    REASON_MAJORITY,
    RESIDUAL_FLOOR,
    UNIT_RATIO_TOL,
)
from handeye_cli.core.filter.conventions import ConventionDiagnosis, ConventionReading, diagnose_conventions
from handeye_cli.core.filter.invariants import PairConsistency, pair_consistency
from handeye_cli.core.filter.observability import NontrivialCheck, nontrivial_check
from handeye_cli.core.filter.ransac import LOOP_MEDIANS, FrameFilter, ransac_frames
from handeye_cli.core.filter.subset import BestSubset, best_subset, subset_conditioning

__all__ = [
    "CONVENTION_RATIO",
    "DEFAULT_ANGLE_TOL_DEG",
    "DEFAULT_MAX_ANGLE_DEG",
    "DEFAULT_MIN_ANGLE_DEG",
    "DEFAULT_MIN_RELATIVE_SV",
    "DEFAULT_PITCH_TOL_MM",
    "LOOP_MEDIANS",
    "MIN_AXIS_SEPARATION_DEG",
    "MM_PER_M",
    "PITCH_SIGNAL_RTOL",
    "RANSAC_CONFIDENCE",
    "RANSAC_REFITS",
    "RANSAC_SAMPLE_SIZE",
    "REASON_MAJORITY",
    "RESIDUAL_FLOOR",
    "UNIT_RATIO_TOL",
    "BestSubset",
    "ConventionDiagnosis",
    "ConventionReading",
    "FrameFilter",
    "NontrivialCheck",
    "PairConsistency",
    "best_subset",
    "diagnose_conventions",
    "nontrivial_check",
    "pair_consistency",
    "ransac_frames",
    "subset_conditioning",
]
