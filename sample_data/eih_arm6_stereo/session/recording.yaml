schema: handeye/recording/1
name: eih_arm6_stereo
configuration: eye_in_hand
robot:
  type: arm6
  dof: 6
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
board:
  type: charuco
  squares_x: 7
  squares_y: 5
  square_mm: 40.0
  marker_mm: 30.0
  dictionary: DICT_5X5_100
  margin_mm: 20.0
constraints:
  target_z_in_base_m: 0.0
  sigma_m: 0.0005
base_frame: base
flange_frame: flange
frames:
- index: 0
  stamp_ns: 299127130
  images:
    cam0: images/cam0_0000.jpg
    cam1: images/cam1_0000.jpg
- index: 1
  stamp_ns: 2097660396
  images:
    cam0: images/cam0_0001.jpg
    cam1: images/cam1_0001.jpg
- index: 2
  stamp_ns: 3903478736
  images:
    cam0: images/cam0_0002.jpg
    cam1: images/cam1_0002.jpg
- index: 3
  stamp_ns: 5699008179
  images:
    cam0: images/cam0_0003.jpg
    cam1: images/cam1_0003.jpg
- index: 4
  stamp_ns: 7500657939
  images:
    cam0: images/cam0_0004.jpg
    cam1: images/cam1_0004.jpg
- index: 5
  stamp_ns: 9299482855
  images:
    cam0: images/cam0_0005.jpg
    cam1: images/cam1_0005.jpg
- index: 6
  stamp_ns: 11103166946
  images:
    cam0: images/cam0_0006.jpg
    cam1: images/cam1_0006.jpg
- index: 7
  stamp_ns: 12902640722
  images:
    cam0: images/cam0_0007.jpg
    cam1: images/cam1_0007.jpg
- index: 8
  stamp_ns: 14701266705
  images:
    cam0: images/cam0_0008.jpg
    cam1: images/cam1_0008.jpg
- index: 9
  stamp_ns: 16495592980
  images:
    cam0: images/cam0_0009.jpg
    cam1: images/cam1_0009.jpg
- index: 10
  stamp_ns: 18300104058
  images:
    cam0: images/cam0_0010.jpg
    cam1: images/cam1_0010.jpg
- index: 11
  stamp_ns: 20101367372
  images:
    cam0: images/cam0_0011.jpg
    cam1: images/cam1_0011.jpg
- index: 12
  stamp_ns: 21902007923
  images:
    cam0: images/cam0_0012.jpg
    cam1: images/cam1_0012.jpg
- index: 13
  stamp_ns: 23698764186
  images:
    cam0: images/cam0_0013.jpg
    cam1: images/cam1_0013.jpg
- index: 14
  stamp_ns: 25503644023
  images:
    cam0: images/cam0_0014.jpg
    cam1: images/cam1_0014.jpg
robot_poses: poses.yaml
provenance:
  tool: handeye 0.1.0
  command: handeye simulate scenario.yaml --output session
  parameters:
    emit: recording
    ground-truth: null
    objects: null
    seed: 0
  inputs:
    scenario.yaml: sha256:6318b88fd27778e108f61b5acc1d49734613aa76c9a2be5d476b8650de2106e7
