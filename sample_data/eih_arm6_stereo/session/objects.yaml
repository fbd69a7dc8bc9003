schema: handeye/objects/1
configuration: eye_in_hand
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
objects:
- object_id: obj00
  camera_id: cam0
  stamp_ns: 299127130
  position_in_cam_m: [0.1414332214528988, 0.1283580954027155, 0.6500720337896426]
  axis_in_cam: [0.7106018754553506, -0.7035419238102852, 0.00858696923622719]
  base_T_flange:
    translation_m: [0.4626044797549964, -0.19346759334861138, 0.7123913856703968]
    quat_xyzw: [0.5323618481226612, 0.8300169993268643, 0.0306356797132721, 0.1634750703329368]
- object_id: obj01
  camera_id: cam0
  stamp_ns: 299127130
  position_in_cam_m: [0.06564996321536223, -0.11773434137806772, 0.585506384429576]
  axis_in_cam: [0.8374051044840506, -0.5426898793481668, 0.06511824504031659]
  base_T_flange:
    translation_m: [0.4626044797549964, -0.19346759334861138, 0.7123913856703968]
    quat_xyzw: [0.5323618481226612, 0.8300169993268643, 0.0306356797132721, 0.1634750703329368]
- object_id: obj02
  camera_id: cam0
  stamp_ns: 299127130
  position_in_cam_m: [-0.08040344685797479, 0.17910136511677802, 0.6133695573642678]
  axis_in_cam: [0.9765304573164687, -0.12859953455821577, 0.17277275724112354]
  base_T_flange:
    translation_m: [0.4626044797549964, -0.19346759334861138, 0.7123913856703968]
    quat_xyzw: [0.5323618481226612, 0.8300169993268643, 0.0306356797132721, 0.1634750703329368]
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
