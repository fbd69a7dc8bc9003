schema: handeye/scenario/1
name: e2h_parallel4_kinect
description: >-
  Eye-to-hand, 4-R(2-SS) parallel fruit-sorting robot (x, y, z, yaw only; the
  controller reports the flange z axis pointing down). A Kinect-like colour +
  IR camera looks down on the workspace; a chessboard is mounted flat on top
  of the end effector, its origin 45 mm above the TCP along base z.
configuration: eye_to_hand
robot:
  type: parallel4
  flange_z: down
  n_poses: 15
  cylinder: {center_m: [0.0, 0.0, -0.82], radius_m: 0.14, height_m: 0.10}
  yaw_range_deg: [-60.0, 60.0]
  dwell_s: 0.6
  move_s: 1.0
  pose_rate_hz: 50.0
truth:
  base_T_cam: {translation_m: [0.45, 0.0, -0.2], quat_xyzw: [-0.674942996, -0.674942996, 0.210836316, 0.210836316]}
  # board centred on the flange; flange z points down, so its origin sits at -45 mm along flange z
  flange_T_target: {translation_m: [-0.1, -0.0875, -0.045], quat_xyzw: [0.0, 0.0, 0.0, 1.0]}
cameras:
  - camera_id: cam0
    role: colour
    width_px: 1920
    height_px: 1080
    K: [[1060.0, 0.0, 958.5], [0.0, 1060.0, 541.2], [0.0, 0.0, 1.0]]
    distortion_model: plumb_bob
    dist: [0.05, -0.08, 0.0005, -0.0003, 0.02]
    bit_depth: 8
  - camera_id: cam1
    role: ir
    width_px: 512
    height_px: 424
    K: [[365.0, 0.0, 255.6], [0.0, 365.0, 207.9], [0.0, 0.0, 1.0]]
    distortion_model: plumb_bob
    dist: [0.09, -0.27, 0.0, 0.0, 0.09]
    bit_depth: 16
    # the IR camera 52 mm beside the colour camera, slightly turned
    cam0_T_cam: {translation_m: [-0.052, 0.0005, 0.001], quat_xyzw: [0.002617989, -0.001745326, 0.001308994, 0.999994193]}
board: {type: chessboard, squares_x: 8, squares_y: 7, square_mm: 25.0, margin_mm: 20.0}
constraints:
  target_height_m: 0.045
  sigma_m: 0.0005
  target_flat: true
errors:
  robot_noise_mm: 0.2
  robot_noise_deg: 0.02
  robot_scale: [0.0, 0.0, 0.0]
  corner_noise_px: 0.3
  time_offset_ms: 0.0
  time_jitter_ms: 2.0
render: {blur_sigma_px: 0.7, noise_sigma: 1.5, lighting: 0.3, background: 0.3, jpeg_quality: 95}
objects: {count: 4, z_m: -0.86, position_noise_mm: 1.0}
