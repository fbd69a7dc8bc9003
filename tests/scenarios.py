"""Small scenario documents for tests: both configurations, both robots, a two-camera rig.

Cameras are small (640x480 and 320x240) so that rendering stays fast.
"""

from __future__ import annotations

import copy

import numpy as np

from handeye_cli.core import se3
from handeye_cli.core.board import BoardSpec
from handeye_cli.model import pose_to_dict, schema_id


def _look_at(camera_m, point_m, up) -> np.ndarray:
    z = np.asarray(point_m, float) - camera_m
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    return se3.make_T(np.stack([x, np.cross(z, x), z], axis=1), camera_m)


BOARDS = {
    "chessboard": {
        "type": "chessboard",
        "squares_x": 8,
        "squares_y": 7,
        "square_mm": 25.0,
        "margin_mm": 15.0,
    },
    "charuco": {
        "type": "charuco",
        "squares_x": 7,
        "squares_y": 5,
        "square_mm": 40.0,
        "marker_mm": 30.0,
        "dictionary": "DICT_5X5_100",
        "margin_mm": 15.0,
    },
}


def _centred(R: np.ndarray, centre_m) -> np.ndarray:
    """a_T_target with rotation R whose chessboard plate centre lands on ``centre_m``."""
    x0, y0, x1, y1 = BoardSpec.from_dict(BOARDS["chessboard"]).plate_extent_m()
    middle = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
    return se3.make_T(R, np.asarray(centre_m, float) - R @ middle)


CAMERAS = [
    {
        "camera_id": "cam0",
        "width_px": 640,
        "height_px": 480,
        "K": [[560.0, 0.0, 319.5], [0.0, 560.0, 241.0], [0.0, 0.0, 1.0]],
        "distortion_model": "plumb_bob",
        "dist": [-0.08, 0.05, 0.0004, -0.0002, 0.0],
    },
    {
        "camera_id": "cam1",
        "width_px": 320,
        "height_px": 240,
        "K": [[285.0, 0.0, 160.2], [0.0, 285.0, 119.7], [0.0, 0.0, 1.0]],
        "distortion_model": "plumb_bob",
        "dist": [0.06, -0.1, 0.0, 0.0, 0.0],
        "bit_depth": 16,
        "cam0_T_cam": pose_to_dict(
            se3.make_T(se3.matrix_from_rotvec(np.deg2rad([0.5, -0.3, 0.2])), [0.05, 0.0, 0.001])
        ),
    },
]


def scenario_doc(configuration: str, robot_type: str, **overrides) -> dict:
    """A valid scenario; ``overrides`` update top-level sections (dicts are merged one level)."""
    flange_up = overrides.get("robot", {}).get("flange_z") == "up"
    if robot_type == "parallel4":
        robot_doc = {
            "type": "parallel4",
            "flange_z": "down",
            "n_poses": 6,
            "cylinder": {"center_m": [0.0, 0.0, -0.8], "radius_m": 0.1, "height_m": 0.08},
            "yaw_range_deg": [-50.0, 50.0],
        }
        if configuration == "eye_to_hand":
            truth = {
                "base_T_cam": pose_to_dict(
                    _look_at(np.array([0.35, 0.05, -0.15]), [0.0, 0.0, -0.8], [0, 0, 1.0])
                ),
                # printed face up: target z along the flange z when it points down
                "flange_T_target": pose_to_dict(
                    _centred(
                        se3.Rx(np.pi) if flange_up else np.eye(3), [0.0, 0.0, 0.04 if flange_up else -0.04]
                    )
                ),
            }
        else:  # camera on the flange looking down at a board on the conveyor
            truth = {
                "flange_T_cam": pose_to_dict(
                    se3.make_T(se3.Rz(0.3) @ (se3.Rx(np.pi) if flange_up else np.eye(3)), [0.03, 0.02, 0.05])
                ),
                "base_T_target": pose_to_dict(_centred(se3.Rz(0.1) @ se3.Rx(np.pi), [0.0, 0.0, -1.3])),
            }
        board = BOARDS["chessboard"]
    else:
        robot_doc = {"type": "arm6", "n_poses": 6, "distance_range_m": [0.55, 0.7], "tilt_max_deg": 25.0}
        if configuration == "eye_in_hand":
            truth = {
                "flange_T_cam": pose_to_dict(se3.make_T(se3.Rz(np.pi / 2), [0.04, -0.06, 0.09])),
                "base_T_target": pose_to_dict(se3.make_T(se3.Rx(np.pi), [0.45, -0.14, 0.0])),
            }
        else:
            truth = {
                "base_T_cam": pose_to_dict(_look_at(np.array([0.6, 0.6, 0.8]), [0.5, 0.0, 0.3], [0, 0, 1.0])),
                "flange_T_target": pose_to_dict(se3.make_T(se3.Rx(np.pi), [-0.14, -0.1, 0.02])),
            }
        board = BOARDS["charuco"]
    doc = {
        "schema": schema_id("scenario"),
        "name": f"test_{configuration}_{robot_type}",
        "configuration": configuration,
        "robot": robot_doc,
        "truth": truth,
        "cameras": copy.deepcopy(CAMERAS),
        "board": dict(board),
        "errors": {"corner_noise_px": 0.3},
        "render": {"noise_sigma": 1.0, "blur_sigma_px": 0.5},
    }
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(doc.get(key), dict):
            doc[key] = {**doc[key], **value}
        else:
            doc[key] = value
    return doc
