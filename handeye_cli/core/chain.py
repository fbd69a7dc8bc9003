"""The kinematic chain of a hand-eye set-up, once (docs/frames.md#the-two-configurations).

Eye-to-hand (``X = base_T_cam``, ``Y = flange_T_target``): ``P Y = X C``.
Eye-in-hand (``X = flange_T_cam``, ``Y = base_T_target``): ``P X C = Y``.
Here ``P`` is ``base_T_flange`` and ``C`` is ``cam_T_target``. Every function
broadcasts over leading axes of ``P`` or ``C`` (``(..., 4, 4)``).
"""

from __future__ import annotations

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.names import Configuration


def cam_T_target(
    configuration: Configuration | str, X: np.ndarray, Y: np.ndarray, base_T_flange: np.ndarray
) -> np.ndarray:
    """``C`` predicted from the robot pose through X and Y: ``inv(X) P Y`` or ``inv(P X) Y``."""
    if Configuration(configuration) is Configuration.eye_to_hand:
        result: np.ndarray = se3.invert_T(X) @ base_T_flange @ Y
        return result
    result = se3.invert_T(base_T_flange @ X) @ Y
    return result


def base_T_flange(
    configuration: Configuration | str, X: np.ndarray, Y: np.ndarray, cam_T_target: np.ndarray
) -> np.ndarray:
    """``P`` predicted from the camera pose through X and Y: ``X C inv(Y)`` or ``Y inv(C) inv(X)``."""
    if Configuration(configuration) is Configuration.eye_to_hand:
        result: np.ndarray = X @ cam_T_target @ se3.invert_T(Y)
        return result
    result = Y @ se3.invert_T(cam_T_target) @ se3.invert_T(X)
    return result


def perturb(T0: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Left perturbation ``[exp(d_r) R0 | t0 + d_t]`` with ``d = [d_r | d_t]`` (..., 6): the refinements' convention."""
    return se3.make_T(se3.matrix_from_rotvec(d[..., :3]) @ T0[..., :3, :3], T0[..., :3, 3] + d[..., 3:])
