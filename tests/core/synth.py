"""Synthetic hand-eye scenes for the solver tests (pure numpy, seeded rng passed in).

Conventions of docs/frames.md#the-two-configurations: eye-in-hand ``P_i X C_i = Y`` with
``X = flange_T_cam``, ``Y = base_T_target``; eye-to-hand ``P_i Y = X C_i``
with ``X = base_T_cam``, ``Y = flange_T_target``. Metres and radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye_cli.core import se3
from handeye_cli.model import Configuration


@dataclass(frozen=True, eq=False)
class Scene:
    """Poses and the ground truth that produced them."""

    configuration: Configuration
    base_T_flange: np.ndarray  # (N, 4, 4), m; as reported (noisy if robot noise was asked for)
    cam_T_target: np.ndarray  # (N, 4, 4), m; as measured
    X: np.ndarray  # (4, 4): flange_T_cam (eye-in-hand) or base_T_cam (eye-to-hand)
    Y: np.ndarray  # (4, 4): base_T_target (eye-in-hand) or flange_T_target (eye-to-hand)
    target_height_m: float  # eye-to-hand: (R_P Y.t)_z, board origin above the TCP along base z (pose 0)
    target_z_in_base_m: float  # eye-in-hand: Y.t_z
    camera_z_on_flange_m: float  # eye-in-hand: X.t_z


def random_unit(rng: np.random.Generator, size: int) -> np.ndarray:
    """``size`` uniform unit vectors, shape (size, 3)."""
    v = rng.normal(size=(size, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def robot_poses_6dof(
    rng: np.random.Generator, n: int, *, max_angle_deg: float = 45.0, reach_m: float = 0.3
) -> np.ndarray:
    """``base_T_flange`` for a 6-DOF arm: rotations within ``max_angle_deg`` of a random mean.

    Pairwise relative rotations stay below ``2 * max_angle_deg`` (so below
    120 deg by default, where OpenCV's quaternion extraction keeps ``w > 0``).
    """
    R_mean = se3.random_rotation(rng)
    angles = np.radians(max_angle_deg) * rng.uniform(0.3, 1.0, size=n)
    R = R_mean @ se3.matrix_from_rotvec(random_unit(rng, n) * angles[:, None])
    t = np.array([0.5, 0.0, 0.4]) + rng.uniform(-reach_m, reach_m, size=(n, 3))
    return se3.make_T(R, t)


def robot_poses_4dof(
    rng: np.random.Generator,
    n: int,
    *,
    flange_down: bool = False,
    yaw_range_deg: float = 90.0,
    reach_m: float = 0.3,
    height_range_m: float = 0.1,
) -> np.ndarray:
    """``base_T_flange`` for a SCARA / Delta robot: ``R_P = Rz(phi)`` or ``Rz(phi) Rx(pi)``.

    x, y, z and yaw vary; the flange z axis points up, or down with ``flange_down``.
    """
    phi = np.radians(rng.uniform(-yaw_range_deg / 2, yaw_range_deg / 2, size=n))
    R = se3.Rz(phi)
    if flange_down:
        R = R @ se3.Rx(np.pi)
    t = np.stack(
        [
            rng.uniform(-reach_m, reach_m, size=n),
            rng.uniform(-reach_m, reach_m, size=n),
            0.2 + rng.uniform(-height_range_m / 2, height_range_m / 2, size=n),
        ],
        axis=-1,
    )
    return se3.make_T(R, t)


def _noise(rng: np.random.Generator, n: int, rot_deg: float, trans_mm: float) -> np.ndarray:
    return se3.exp_se3(
        np.concatenate(
            [rng.normal(size=(n, 3)) * np.radians(rot_deg), rng.normal(size=(n, 3)) * trans_mm / 1e3], -1
        )
    )


def make_scene(
    rng: np.random.Generator,
    configuration: Configuration,
    *,
    n: int = 10,
    dof: int = 6,
    flange_down: bool = False,
    target_flat: bool = False,
    max_angle_deg: float = 45.0,
    cam_rot_noise_deg: float = 0.0,
    cam_trans_noise_mm: float = 0.0,
    robot_rot_noise_deg: float = 0.0,
    robot_trans_noise_mm: float = 0.0,
) -> Scene:
    """Random X, Y and robot poses; camera poses from the chain, then noise.

    Parameters
    ----------
    rng : numpy.random.Generator
        Seeded generator.
    configuration : Configuration
        ``eye_in_hand`` or ``eye_to_hand``.
    n : int
        Number of poses.
    dof : {6, 4}
        6: :func:`robot_poses_6dof`; 4: :func:`robot_poses_4dof`.
    flange_down : bool
        4-DOF only: flange z axis pointing down (``Rz(phi) Rx(pi)``).
    target_flat : bool
        Board normal parallel or antiparallel to flange z (eye-to-hand, ``R_Y =
        Rz(psi) [Rx(pi)]``) or to base z (eye-in-hand, board on a level surface).
    max_angle_deg : float
        6-DOF only: spread of the rotations about their mean.
    cam_rot_noise_deg, cam_trans_noise_mm : float
        1-sigma per axis of the camera pose noise (right-multiplied).
    robot_rot_noise_deg, robot_trans_noise_mm : float
        1-sigma per axis of the reported robot pose noise; on 4-DOF only yaw and x, y, z.

    Returns
    -------
    Scene
        Poses and ground truth.
    """
    configuration = Configuration(configuration)
    if dof == 6:
        P = robot_poses_6dof(rng, n, max_angle_deg=max_angle_deg)
    else:
        P = robot_poses_4dof(rng, n, flange_down=flange_down)
    if configuration is Configuration.eye_to_hand:
        X = se3.make_T(se3.random_rotation(rng), np.array([0.6, 0.1, 1.2]) + rng.uniform(-0.2, 0.2, 3))
        R_Y = se3.Rz(rng.uniform(-np.pi, np.pi)) @ (se3.Rx(np.pi) if rng.uniform() < 0.5 else np.eye(3))
        Y = se3.make_T(
            R_Y if target_flat else se3.random_rotation(rng), rng.uniform(-0.05, 0.05, 3) + [0, 0, 0.04]
        )
        C = se3.invert_T(X) @ P @ Y
    else:
        X = se3.make_T(se3.random_rotation(rng), rng.uniform(-0.1, 0.1, 3) + [0, 0, 0.08])
        R_Y = se3.Rz(rng.uniform(-np.pi, np.pi))
        Y = se3.make_T(
            R_Y if target_flat else se3.random_rotation(rng),
            np.array([0.6, 0.0, 0.0]) + rng.uniform(-0.1, 0.1, 3),
        )
        C = se3.invert_T(X) @ se3.invert_T(P) @ Y
    C = C @ _noise(rng, n, cam_rot_noise_deg, cam_trans_noise_mm)
    if dof == 6:
        P_reported = P @ _noise(rng, n, robot_rot_noise_deg, robot_trans_noise_mm)
    else:
        yaw = rng.normal(size=n) * np.radians(robot_rot_noise_deg)
        dt = rng.normal(size=(n, 3)) * robot_trans_noise_mm / 1e3
        P_reported = se3.make_T(se3.Rz(yaw) @ P[:, :3, :3], P[:, :3, 3] + dt)
    return Scene(
        configuration=configuration,
        base_T_flange=P_reported,
        cam_T_target=C,
        X=X,
        Y=Y,
        target_height_m=float((P[0, :3, :3] @ Y[:3, 3])[2]),
        target_z_in_base_m=float(Y[2, 3]),
        camera_z_on_flange_m=float(X[2, 3]),
    )


def pose_errors(T_est: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    """(rotation error in degrees, translation error in mm) between two transforms."""
    rot = float(np.degrees(se3.rotation_distance(T_est[:3, :3], T_true[:3, :3])))
    return rot, float(1e3 * np.linalg.norm(T_est[:3, 3] - T_true[:3, 3]))
