"""Adapter to OpenCV's hand-eye solvers: the independent oracle (docs/frames.md#opencv-conventions).

OpenCV names transforms ``X2Y`` for ``Y_T_X`` (a point in X mapped into Y).
The names are translated here, at the call, and nowhere else:

``cv2.calibrateHandEye`` solves eye-in-hand ``A X = X B`` with
``A = inv(Hg_j) Hg_i``, ``B = Hc_j inv(Hc_i)`` over every pair ``i < j``:

* eye-in-hand: ``R_gripper2base, t_gripper2base = base_T_flange``,
  ``R_target2cam, t_target2cam = cam_T_target``; the result
  ``R_cam2gripper, t_cam2gripper`` is ``flange_T_cam`` (our X);
* eye-to-hand: feed ``inv(base_T_flange)`` (``flange_T_base``) as
  "gripper2base" and ``cam_T_target`` as it is; the result is ``base_T_cam``
  (our X). OpenCV's "gripper" then plays our base and its "base" our flange.

``cv2.calibrateRobotWorldHandEye`` solves ``cTw wTb = cTg gTb``:

* eye-in-hand: ``R_world2cam = cam_T_target`` (world = target),
  ``R_base2gripper = inv(base_T_flange)`` (``flange_T_base``); results
  ``base2world = target_T_base = inv(Y)``, ``gripper2cam = cam_T_flange = inv(X)``;
* eye-to-hand: ``R_world2cam = cam_T_target``, ``R_base2gripper =
  base_T_flange`` (OpenCV's "gripper" is our base, its "base" our flange);
  results ``base2world = target_T_flange = inv(Y)``, ``gripper2cam =
  cam_T_base = inv(X)``.

The results are returned as OpenCV gives them, NaN included; a cv2 error
becomes :class:`~handeye_cli.errors.UnsolvableError`.
"""

from __future__ import annotations

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.names import Configuration
from handeye_cli.errors import InputError, UnsolvableError

HAND_EYE_METHODS: dict[str, str] = {
    "tsai": "CALIB_HAND_EYE_TSAI",
    "park": "CALIB_HAND_EYE_PARK",
    "horaud": "CALIB_HAND_EYE_HORAUD",
    "andreff": "CALIB_HAND_EYE_ANDREFF",
    "daniilidis": "CALIB_HAND_EYE_DANIILIDIS",
}
ROBOT_WORLD_METHODS: dict[str, str] = {
    "shah": "CALIB_ROBOT_WORLD_HAND_EYE_SHAH",
    "li": "CALIB_ROBOT_WORLD_HAND_EYE_LI",
}


def _split(T: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    T = np.ascontiguousarray(T, dtype=np.float64)
    return [np.ascontiguousarray(R) for R in T[:, :3, :3]], [t.reshape(3, 1).copy() for t in T[:, :3, 3]]


def _transform(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    return se3.make_T(np.asarray(R, dtype=float), np.asarray(t, dtype=float).reshape(3))


def opencv_hand_eye(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration, method: str
) -> np.ndarray:
    """X from ``cv2.calibrateHandEye`` with the names translated (see the module docstring).

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per pose, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    method : {"tsai", "park", "horaud", "andreff", "daniilidis"}
        OpenCV method.

    Returns
    -------
    ndarray, shape (4, 4)
        ``flange_T_cam`` (eye-in-hand) or ``base_T_cam`` (eye-to-hand), as
        OpenCV returns it (possibly NaN).

    Raises
    ------
    InputError
        On an unknown method.
    UnsolvableError
        When OpenCV raises.
    """
    import cv2

    if method not in HAND_EYE_METHODS:
        raise InputError(
            f"OpenCV hand-eye method: expected one of {', '.join(HAND_EYE_METHODS)}, got {method!r}"
        )
    P = np.asarray(base_T_flange, dtype=float)
    if Configuration(configuration) is Configuration.eye_to_hand:
        P = se3.invert_T(P)  # flange_T_base fed as "gripper2base"
    R_gripper2base, t_gripper2base = _split(P)
    R_target2cam, t_target2cam = _split(cam_T_target)
    try:
        R_cam2gripper, t_cam2gripper = cv2.calibrateHandEye(
            R_gripper2base,
            t_gripper2base,
            R_target2cam,
            t_target2cam,
            method=getattr(cv2, HAND_EYE_METHODS[method]),
        )
    except cv2.error as err:
        raise UnsolvableError(f"OpenCV calibrateHandEye ({method}) failed: {str(err).strip()}") from err
    return _transform(R_cam2gripper, t_cam2gripper)


def opencv_robot_world(
    base_T_flange: np.ndarray, cam_T_target: np.ndarray, configuration: Configuration, method: str
) -> tuple[np.ndarray, np.ndarray]:
    """X and Y from ``cv2.calibrateRobotWorldHandEye`` with the names translated.

    Parameters
    ----------
    base_T_flange : ndarray, shape (N, 4, 4)
        Flange in base per pose, metres.
    cam_T_target : ndarray, shape (N, 4, 4)
        Target in camera per pose, metres.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    method : {"shah", "li"}
        OpenCV method.

    Returns
    -------
    X : ndarray, shape (4, 4)
        ``flange_T_cam`` (eye-in-hand) or ``base_T_cam`` (eye-to-hand).
    Y : ndarray, shape (4, 4)
        ``base_T_target`` (eye-in-hand) or ``flange_T_target`` (eye-to-hand).

    Raises
    ------
    InputError
        On an unknown method.
    UnsolvableError
        When OpenCV raises (Shah does on 4-DOF data).
    """
    import cv2

    if method not in ROBOT_WORLD_METHODS:
        raise InputError(
            f"OpenCV robot-world method: expected one of {', '.join(ROBOT_WORLD_METHODS)}, got {method!r}"
        )
    P = np.asarray(base_T_flange, dtype=float)
    if Configuration(configuration) is Configuration.eye_in_hand:
        P = se3.invert_T(P)  # flange_T_base fed as "base2gripper"
    R_world2cam, t_world2cam = _split(cam_T_target)
    R_base2gripper, t_base2gripper = _split(P)
    try:
        R_base2world, t_base2world, R_gripper2cam, t_gripper2cam = cv2.calibrateRobotWorldHandEye(
            R_world2cam,
            t_world2cam,
            R_base2gripper,
            t_base2gripper,
            method=getattr(cv2, ROBOT_WORLD_METHODS[method]),
        )
    except cv2.error as err:
        raise UnsolvableError(
            f"OpenCV calibrateRobotWorldHandEye ({method}) failed: {str(err).strip()}"
        ) from err
    X = se3.invert_T(_transform(R_gripper2cam, t_gripper2cam))
    Y = se3.invert_T(_transform(R_base2world, t_base2world))
    return X, Y
