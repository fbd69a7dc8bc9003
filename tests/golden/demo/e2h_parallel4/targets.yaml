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
  x_m: 0.04865639917805881
  y_m: -0.006816015496006428
  z_m: -0.8607546531232155
  yaw_deg: -82.26894984278287
  sigma_mm: [0.13870017023961204, 0.10967725691513062, 0.5036474366619936]
  orientation_from: principal_axis
  base_T_grasp:
    translation_m: [0.04865639917805881, -0.006816015496006428, -0.8607546531232155]
    quat_xyzw: [0.7531677126450613, -0.6578285465294178, -4.028038119475036e-17, 4.6118221425595394e-17]
  base_T_approach:
    translation_m: [0.04865639917805881, -0.006816015496006428, -0.8107546531232155]
    quat_xyzw: [0.7531677126450613, -0.6578285465294178, -4.028038119475036e-17, 4.6118221425595394e-17]
- object_id: obj01
  camera_id: cam0
  stamp_ns: 299127130
  status: ok
  x_m: -0.012593831458427407
  y_m: 0.02325776736956401
  z_m: -0.8585923977411009
  yaw_deg: 58.06614063339091
  sigma_mm: [0.13655618691203683, 0.09433184995927239, 0.5035690983452088]
  orientation_from: principal_axis
  base_T_grasp:
    translation_m: [-0.012593831458427407, 0.02325776736956401, -0.8585923977411009]
    quat_xyzw: [0.8743397361856388, 0.48531435763515957, 2.97169337329076e-17, 5.353786796435419e-17]
  base_T_approach:
    translation_m: [-0.012593831458427407, 0.02325776736956401, -0.8085923977411008]
    quat_xyzw: [0.8743397361856388, 0.48531435763515957, 2.97169337329076e-17, 5.353786796435419e-17]
- object_id: obj02
  camera_id: cam0
  stamp_ns: 299127130
  status: ok
  x_m: 0.03350364684959256
  y_m: -0.03698803264219558
  z_m: -0.8598968040427722
  yaw_deg: -15.251863090216478
  sigma_mm: [0.1432299908263367, 0.1048486551679747, 0.5035992564993587]
  orientation_from: principal_axis
  base_T_grasp:
    translation_m: [0.03350364684959256, -0.03698803264219558, -0.8598968040427722]
    quat_xyzw: [0.9911555807029876, -0.1327049917724405, -8.125837170249755e-18, 6.069077546824749e-17]
  base_T_approach:
    translation_m: [0.03350364684959256, -0.03698803264219558, -0.8098968040427722]
    quat_xyzw: [0.9911555807029876, -0.1327049917724405, -8.125837170249755e-18, 6.069077546824749e-17]
- object_id: obj03
  camera_id: cam0
  stamp_ns: 299127130
  status: ok
  x_m: -0.03529060111498972
  y_m: 0.06417890025619075
  z_m: -0.8591314586066695
  yaw_deg: 59.343727551578006
  sigma_mm: [0.13756725035789505, 0.09193543332616268, 0.5035729190200229]
  orientation_from: principal_axis
  base_T_grasp:
    translation_m: [-0.03529060111498972, 0.06417890025619075, -0.8591314586066695]
    quat_xyzw: [0.8688747144586024, 0.4950320500477541, 3.031197077831672e-17, 5.32032318960899e-17]
  base_T_approach:
    translation_m: [-0.03529060111498972, 0.06417890025619075, -0.8091314586066695]
    quat_xyzw: [0.8688747144586024, 0.4950320500477541, 3.031197077831672e-17, 5.32032318960899e-17]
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
    calibration.yaml: sha256:4364a968713017d8276c6f305dc9069b9b267c1df055fa5c5ccc302f929ec208
    poses.yaml: sha256:deb17055f4d0dbe678cdfb567c1f029ced47a8cd081373f7a327c73737cbda6c
    session.objects.yaml: sha256:db847d99557871a14094f081440aca0ffdc20749e98e6154406d10fffafcc4e2
