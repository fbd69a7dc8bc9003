"""Camera models the tests share: a 640x480 pinhole with mild distortion, and a fisheye."""

import numpy as np

from handeye_cli.core.camera import CameraModel

PINHOLE = CameraModel(
    camera_id="cam0",
    width_px=640,
    height_px=480,
    K=np.array([[600.0, 0.0, 321.3], [0.0, 601.0, 238.7], [0.0, 0.0, 1.0]]),
    dist=np.array([-0.1, 0.05, 1e-4, -2e-4, 0.0]),
    distortion_model="plumb_bob",
)
FISHEYE = CameraModel(
    camera_id="cam1",
    width_px=640,
    height_px=480,
    K=np.array([[430.0, 0.0, 318.9], [0.0, 430.0, 241.2], [0.0, 0.0, 1.0]]),
    dist=np.array([-0.02, 0.01, -0.003, 5e-4]),
    distortion_model="equidistant",
)
