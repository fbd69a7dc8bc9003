schema: handeye/objects/1
configuration: eye_to_hand
cameras:
- camera_id: cam0
  width_px: 1920
  height_px: 1080
  K:
  - [1060.0, 0.0, 958.5]
  - [0.0, 1060.0, 541.2]
  - [0.0, 0.0, 1.0]
  distortion_model: plumb_bob
  dist: [0.05, -0.08, 0.0005, -0.0003, 0.02]
  role: colour
  bit_depth: 8
objects:
- object_id: obj00
  camera_id: cam0
  stamp_ns: 299127130
  position_in_cam_m: [-0.006700670606225239, 0.04624246994701151, 0.7716928271725726]
  axis_in_cam: [-0.9908610955655431, 0.11090238751483439, -0.07677857603629785]
- object_id: obj01
  camera_id: cam0
  stamp_ns: 299127130
  position_in_cam_m: [0.02335073253368643, -0.005357085107913345, 0.8047850861565405]
  axis_in_cam: [0.8488529703379825, 0.43463464770665583, -0.3009009102035013]
- object_id: obj02
  camera_id: cam0
  stamp_ns: 299127130
  position_in_cam_m: [-0.036878212679857185, 0.03330412757986152, 0.7796053285486972]
  axis_in_cam: [-0.2627091302989037, 0.7933127534265362, -0.5492165220642968]
- object_id: obj03
  camera_id: cam0
  stamp_ns: 299127130
  position_in_cam_m: [0.06426353275482731, -0.02372332278056133, 0.8181565912326948]
  axis_in_cam: [0.860428396929166, 0.4189655954428778, -0.290053104781005]
provenance:
  tool: handeye 0.1.0
  command: handeye simulate scenario.yaml --output session.mcap
  parameters:
    emit: recording
    ground-truth: null
    objects: null
    seed: 0
  inputs:
    scenario.yaml: sha256:bf516244f2b847e3755b58aceabc3d61c8a88d5f8f80db11fac759d44ffa3545
