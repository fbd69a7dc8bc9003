cameras:
- camera_id: cam0
  width_px: 1280
  height_px: 960
  K:
  - [1000.0, 0.0, 641.3]
  - [0.0, 1000.0, 478.6]
  - [0.0, 0.0, 1.0]
  distortion_model: plumb_bob
  dist: [-0.12, 0.09, 0.0002, 0.0004, -0.02]
  role: left
  bit_depth: 8
- camera_id: cam1
  width_px: 1280
  height_px: 960
  K:
  - [1002.0, 0.0, 638.9]
  - [0.0, 1002.0, 481.1]
  - [0.0, 0.0, 1.0]
  distortion_model: plumb_bob
  dist: [-0.11, 0.08, -0.0003, 0.0002, -0.018]
  role: right
  bit_depth: 8
  cam0_T_cam:
    translation_m: [0.06, 0.0, 0.0]
    quat_xyzw: [0.0, 0.0, 0.0, 1.0]
