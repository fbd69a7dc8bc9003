schema: handeye/scenario/1
name: eih_arm6_stereo
description: >-
  Eye-in-hand, 6-DOF arm carrying a binocular camera (60 mm baseline), as on
  a fruit picker; a ChArUco board lies on the table in front of the robot.
configuration: eye_in_hand
robot:
  type: arm6
  n_poses: 15
  distance_range_m: [0.5, 0.7]
  tilt_max_deg: 30.0
  dwell_s: 0.6
  move_s: 1.2
  pose_rate_hz: 50.0
truth:
  flange_T_cam: {translation_m: [0.04, -0.06, 0.09], quat_xyzw: [0.030847872, 0.006169574, 0.712899444, 0.700560296]}
  # board on the table, printed face up (target z points down into the table)
  base_T_target: {translation_m: [0.45, -0.14, 0.0], quat_xyzw: [0.999048222, -0.043619387, 0.0, 0.0]}
cameras:
  - camera_id: cam0
    role: left
    width_px: 1280
    height_px: 960
    K: [[1000.0, 0.0, 641.3], [0.0, 1000.0, 478.6], [0.0, 0.0, 1.0]]
    distortion_model: plumb_bob
    dist: [-0.12, 0.09, 0.0002, 0.0004, -0.02]
  - camera_id: cam1
    role: right
    width_px: 1280
    height_px: 960
    K: [[1002.0, 0.0, 638.9], [0.0, 1002.0, 481.1], [0.0, 0.0, 1.0]]
    distortion_model: plumb_bob
    dist: [-0.11, 0.08, -0.0003, 0.0002, -0.018]
    cam0_T_cam: {translation_m: [0.06, 0.0, 0.0], quat_xyzw: [0.0, 0.0, 0.0, 1.0]}
board: {type: charuco, squares_x: 7, squares_y: 5, square_mm: 40.0, marker_mm: 30.0, dictionary: DICT_5X5_100, margin_mm: 20.0}
constraints:
  target_z_in_base_m: 0.0
  sigma_m: 0.0005
errors:
  robot_noise_mm: 0.2
  robot_noise_deg: 0.02
  corner_noise_px: 0.3
  time_jitter_ms: 2.0
render: {blur_sigma_px: 0.7, noise_sigma: 1.5, lighting: 0.3, background: 0.35, jpeg_quality: 95}
objects: {count: 3, z_m: 0.03, position_noise_mm: 1.0}
