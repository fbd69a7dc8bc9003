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
  x_m: 0.04865639998896487
  y_m: -0.00681601369818303
  z_m: -0.860754564493948
  yaw_deg: -82.26894942350297
  sigma_mm: [0.08708718872553838, 0.09146864932309687, 0.5021076855285858]
  orientation_from: principal_axis
  base_T_grasp:
    translation_m: [0.04865639998896487, -0.00681601369818303, -0.860754564493948]
    quat_xyzw: [0.7531677150519951, -0.6578285437736467, -4.028038102600805e-17, 4.6118221572977574e-17]
  base_T_approach:
    translation_m: [0.04865639998896487, -0.00681601369818303, -0.810754564493948]
    quat_xyzw: [0.7531677150519951, -0.6578285437736467, -4.028038102600805e-17, 4.6118221572977574e-17]
- object_id: obj01
  camera_id: cam0
  stamp_ns: 299127130
  status: ok
  x_m: -0.012593830873169176
  y_m: 0.023257768719919306
  z_m: -0.8585923092801397
  yaw_deg: 58.066141052672094
  sigma_mm: [0.08557836943897103, 0.0858300359114879, 0.5020798217972021]
  orientation_from: principal_axis
  base_T_grasp:
    translation_m: [-0.012593830873169176, 0.023257768719919306, -0.8585923092801397]
    quat_xyzw: [0.874339734409913, 0.4853143608342975, 2.9716933928798303e-17, 5.353786785562235e-17]
  base_T_approach:
    translation_m: [-0.012593830873169176, 0.023257768719919306, -0.8085923092801397]
    quat_xyzw: [0.874339734409913, 0.4853143608342975, 2.9716933928798303e-17, 5.353786785562235e-17]
- object_id: obj02
  camera_id: cam0
  stamp_ns: 299127130
  status: ok
  x_m: 0.033503647879078
  y_m: -0.036988030954960324
  z_m: -0.8598967154421671
  yaw_deg: -15.251862670940438
  sigma_mm: [0.09067773273364603, 0.08929627727275584, 0.502110683298561]
  orientation_from: principal_axis
  base_T_grasp:
    translation_m: [0.033503647879078, -0.036988030954960324, -0.8598967154421671]
    quat_xyzw: [0.9911555811885384, -0.13270498814592746, -8.125836948189877e-18, 6.069077549797891e-17]
  base_T_approach:
    translation_m: [0.033503647879078, -0.036988030954960324, -0.809896715442167]
    quat_xyzw: [0.9911555811885384, -0.13270498814592746, -8.125836948189877e-18, 6.069077549797891e-17]
- object_id: obj03
  camera_id: cam0
  stamp_ns: 299127130
  status: ok
  x_m: -0.03529060082779223
  y_m: 0.06417890144027075
  z_m: -0.8591313702183481
  yaw_deg: 59.34372797085923
  sigma_mm: [0.087030490711258, 0.08598294786607968, 0.5020684133965371]
  orientation_from: principal_axis
  base_T_grasp:
    translation_m: [-0.03529060082779223, 0.06417890144027075, -0.8591313702183481]
    quat_xyzw: [0.8688747126473203, 0.4950320532268962, 3.031197097298303e-17, 5.3203231785180856e-17]
  base_T_approach:
    translation_m: [-0.03529060082779223, 0.06417890144027075, -0.809131370218348]
    quat_xyzw: [0.8688747126473203, 0.4950320532268962, 3.031197097298303e-17, 5.3203231785180856e-17]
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
    calibration.yaml: sha256:4eeb67a4f33ef96a6eab7eec2d945c1e1f0d49aade4899409dc1bdd6bc0e28d1
    poses.yaml: sha256:ae4e366c6e6ea65771c5099d66c820df012ffd14587c8071c624f4c71a5ca3c5
    session.objects.yaml: sha256:db847d99557871a14094f081440aca0ffdc20749e98e6154406d10fffafcc4e2
