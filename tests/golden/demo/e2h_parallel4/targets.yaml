schema: handeye/grasp_targets/1
configuration: eye_to_hand
dof: 4
flange_z: down
approach_mm: 50.0
workspace:
  cylinder:
    centre_xy_m: [0.0, 0.0]
    z_min_m: -0.87
    z_max_m: -0.7699999999999999
    radius_m: 0.14
  yaw_range_deg: [-59.99999999999999, 59.99999999999999]
  given_by:
    cylinder: 'poses.yaml: robot.workspace'
    yaw_range_deg: 'poses.yaml: robot.workspace'
uncertainty:
  method: first order from the 6x6 covariance in the calibration's uncertainty.transforms entry for base_T_cam
  object_sigma_mm: 0.0
targets:
- object_id: obj00
  camera_id: cam0
  stamp_ns: 299127130
  status: flagged
  reason: yaw -82.3 deg (or 97.7 deg) outside the yaw range [-60, 60] deg
  x_m: 0.04865639895934065
  y_m: -0.006816021716638794
  z_m: -0.8607546748545867
  yaw_deg: -82.26895320225715
  sigma_mm: [0.1387148964778388, 0.10970119635207076, 0.5036479290246066]
  orientation_from: principal_axis
  base_T_grasp:
    translation_m: [0.04865639895934065, -0.006816021716638794, -0.8607546748545867]
    quat_xyzw: [0.7531676933595387, -0.6578285686099927, -4.0280382546795627e-17, 4.6118220244697705e-17]
  base_T_approach:
    translation_m: [0.04865639895934065, -0.006816021716638794, -0.8107546748545866]
    quat_xyzw: [0.7531676933595387, -0.6578285686099927, -4.0280382546795627e-17, 4.6118220244697705e-17]
- object_id: obj01
  camera_id: cam0
  stamp_ns: 299127130
  status: ok
  x_m: -0.012593829918557453
  y_m: 0.023257764740347877
  z_m: -0.8585924196082334
  yaw_deg: 58.06613727391739
  sigma_mm: [0.1365735539862438, 0.0943580979014548, 0.5035696040521742]
  orientation_from: principal_axis
  base_T_grasp:
    translation_m: [-0.012593829918557453, 0.023257764740347877, -0.8585924196082334]
    quat_xyzw: [0.8743397504135688, 0.4853143320021964, 2.9716932163341286e-17, 5.353786883556364e-17]
  base_T_approach:
    translation_m: [-0.012593829918557453, 0.023257764740347877, -0.8085924196082334]
    quat_xyzw: [0.8743397504135688, 0.4853143320021964, 2.9716932163341286e-17, 5.353786883556364e-17]
- object_id: obj02
  camera_id: cam0
  stamp_ns: 299127130
  status: ok
  x_m: 0.03350364485988311
  y_m: -0.036988037974333005
  z_m: -0.8598968258064451
  yaw_deg: -15.251866449694312
  sigma_mm: [0.14324305380311433, 0.10487277313847229, 0.5035997691066022]
  orientation_from: principal_axis
  base_T_grasp:
    translation_m: [0.03350364485988311, -0.036988037974333005, -0.8598968258064451]
    quat_xyzw: [0.9911555768124782, -0.1327050208301235, -8.12583894951968e-18, 6.06907752300225e-17]
  base_T_approach:
    translation_m: [0.03350364485988311, -0.036988037974333005, -0.8098968258064451]
    quat_xyzw: [0.9911555768124782, -0.1327050208301235, -8.12583894951968e-18, 6.06907752300225e-17]
- object_id: obj03
  camera_id: cam0
  stamp_ns: 299127130
  status: ok
  x_m: -0.03529059717456662
  y_m: 0.06417889895775722
  z_m: -0.8591314805251264
  yaw_deg: 59.343724192104524
  sigma_mm: [0.13758953889147324, 0.091963534553723, 0.5035734127734798]
  orientation_from: principal_axis
  base_T_grasp:
    translation_m: [-0.03529059717456662, 0.06417889895775722, -0.8591314805251264]
    quat_xyzw: [0.8688747289714253, 0.49503202457500894, 3.031196921856093e-17, 5.3203232784744e-17]
  base_T_approach:
    translation_m: [-0.03529059717456662, 0.06417889895775722, -0.8091314805251264]
    quat_xyzw: [0.8688747289714253, 0.49503202457500894, 3.031196921856093e-17, 5.3203232784744e-17]
provenance:
  tool: handeye 0.1.0
  command: handeye grasp calibration.yaml session.objects.yaml --output targets.yaml --workspace poses.yaml
  parameters:
    approach-mm: 50.0
    current-pose: null
    workspace: poses.yaml
    workspace-cylinder-mm: null
    workspace-box-mm: null
    yaw-range-deg: null
    flange-z: null
    dof: null
    object-sigma-mm: 0.0
    max-distance-m: 20.0
  inputs:
    calibration.yaml: sha256:ef928a4e18fd5f8afcc027697415e7fcd2cb04c6aabfdddafe981a0b2f3f0b90
    poses.yaml: sha256:deb17055f4d0dbe678cdfb567c1f029ced47a8cd081373f7a327c73737cbda6c
    session.objects.yaml: sha256:db847d99557871a14094f081440aca0ffdc20749e98e6154406d10fffafcc4e2
