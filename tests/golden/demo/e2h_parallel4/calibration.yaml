schema: handeye/calibration/1
configuration: eye_to_hand
solver: kronecker+refine
dof: 4
base_T_cam:
  translation_m: [0.44987905961716956, -0.0002809293200359293, -0.19994399571494684]
  quat_xyzw: [-0.6750660368586836, -0.6748246621724927, 0.2107806337827881, 0.21087684943069912]
  matrix:
  - [0.0003663994918144776, 0.8222049085883285, -0.5691914915427585, 0.44987905961716956]
  - [0.9999999324808094, -0.0002852593959260705, 0.00023165805090636174, -0.0002809293200359293]
  - [2.8103165525361492e-05, -0.569191537990803, -0.8222049575926171, -0.19994399571494684]
  - [0.0, 0.0, 0.0, 1.0]
flange_T_target:
  translation_m: [-0.09994211507190565, -0.0874077146580661, -0.044999906684855234]
  quat_xyzw: [1.043183912925744e-05, 8.096668059226501e-06, 0.0001968889576633534, 0.9999999805301794]
  matrix:
  - [0.9999999223383649, -0.0003937777387339543, 1.6197443631082334e-05, -0.09994211507190565]
  - [0.0003937780765858885, 0.99999992225183, -2.0860489562842526e-05, -0.0874077146580661]
  - [-1.618922797526097e-05, 2.0866866141763085e-05, 0.9999999996512414, -0.044999906684855234]
  - [0.0, 0.0, 0.0, 1.0]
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
- camera_id: cam1
  width_px: 512
  height_px: 424
  K:
  - [365.0, 0.0, 255.6]
  - [0.0, 365.0, 207.9]
  - [0.0, 0.0, 1.0]
  distortion_model: plumb_bob
  dist: [0.09, -0.27, 0.0, 0.0, 0.09]
  role: ir
  bit_depth: 16
  cam0_T_cam:
    translation_m: [-0.052, 0.0005, 0.001]
    quat_xyzw: [0.0026179890006175, -0.0017453260004116667, 0.00130899400030875, 0.9999941932358668]
vertical_correction:
  applied: true
  source: target_height_m
  value_m: 0.045
  sigma_m: 0.0005
  offset_along_direction_m: -0.19995231226362808
  scatter_m: 4.298144606094196e-05
  offset_sigma_m: 0.0005018440043534342
  given_by: target_height_m of the pose set
  sigma_given_by: sigma_m of the pose set
residuals:
- index: 0
  rot_deg: 0.02866620131176088
  trans_mm: 0.3519452727624098
  source:
    topic: /cam0/image/compressed
    stamp_ns: 299127130
- index: 1
  rot_deg: 0.01564001760323439
  trans_mm: 0.15814484112401536
  source:
    topic: /cam0/image/compressed
    stamp_ns: 1897660396
- index: 2
  rot_deg: 0.01606269877630706
  trans_mm: 0.3012141304430843
  source:
    topic: /cam0/image/compressed
    stamp_ns: 3503478736
- index: 3
  rot_deg: 0.004547518427163377
  trans_mm: 0.27275424003838405
  source:
    topic: /cam0/image/compressed
    stamp_ns: 5099008179
- index: 4
  rot_deg: 0.039533165954045116
  trans_mm: 0.3010026043947602
  source:
    topic: /cam0/image/compressed
    stamp_ns: 6700657939
- index: 5
  rot_deg: 0.008439690655431865
  trans_mm: 0.20566217757434513
  source:
    topic: /cam0/image/compressed
    stamp_ns: 8299482855
- index: 6
  rot_deg: 0.014055866754415895
  trans_mm: 0.3132702750784219
  source:
    topic: /cam0/image/compressed
    stamp_ns: 9903166946
- index: 7
  rot_deg: 0.009245840196010725
  trans_mm: 0.10525868175743641
  source:
    topic: /cam0/image/compressed
    stamp_ns: 11502640722
- index: 8
  rot_deg: 0.023863050096072997
  trans_mm: 0.38203564144076035
  source:
    topic: /cam0/image/compressed
    stamp_ns: 13101266705
- index: 9
  rot_deg: 0.02561877543364695
  trans_mm: 0.4189779427488159
  source:
    topic: /cam0/image/compressed
    stamp_ns: 14695592980
- index: 10
  rot_deg: 0.011035054900989792
  trans_mm: 0.29198694300342903
  source:
    topic: /cam0/image/compressed
    stamp_ns: 16300104058
- index: 11
  rot_deg: 0.014851421412508009
  trans_mm: 0.2802969316884501
  source:
    topic: /cam0/image/compressed
    stamp_ns: 17901367372
- index: 12
  rot_deg: 0.024803185747740184
  trans_mm: 0.34685290716930095
  source:
    topic: /cam0/image/compressed
    stamp_ns: 19502007923
- index: 13
  rot_deg: 0.01875629411233341
  trans_mm: 0.2761144563489515
  source:
    topic: /cam0/image/compressed
    stamp_ns: 21098764186
- index: 14
  rot_deg: 0.030517256748854322
  trans_mm: 0.2756377805518224
  source:
    topic: /cam0/image/compressed
    stamp_ns: 22703644023
observability:
  dof: 4
  robot: 4-DOF (all rotations about one vertical axis)
  singular_values: [24.035158859398205, 24.035158859398198, 22.530972367569984, 18.357921134042368, 18.357921134042368,
    17.681340646226452, 8.344538673173233, 8.34453867317323, 2.6949037369492, 2.6949037369491995, 2.5797776275889768,
    3.762780922344425e-15]
  condition_number: 9.316756065467985
  rank: 11
  degenerate_directions:
  - description: 't_X along the rotation axis (base frame): unobservable from motion, fixed by target_height_m'
    vector: [0.0, 0.0, 1.0]
  axis_spread_deg: 8.754521212179263e-16
  common_axis_in_base: [1.5433659610017483e-18, 0.0, 1.0]
  flange_z: down
  height_change_rms_mm: 39.944198532624355
  unobservable_direction:
    frame: base
    vector: [0.0, 0.0, 1.0]
uncertainty:
  method: reprojection refinement of every camera's corners with robot priors (docs/solvers.md#corner-bundle)
  transforms:
  - name: base_T_cam
    rot_sigma_deg: [0.0023794816344260747, 0.002851925988537725, 0.035045171797704895]
    trans_sigma_mm: [0.14622409857488425, 0.3212817460877801, 0.5047779304241513]
    covariance:
    - [1.724723375337302e-09, -1.3395464457882253e-10, -1.9401388403207567e-09, 2.1627225853894813e-09,
      -1.5330556882189301e-09, 4.4641614190237046e-10]
    - [-1.3395464457882253e-10, 2.477600253230832e-09, 1.0907788107836101e-08, 2.5785392239228663e-09,
      6.291792233707068e-09, -1.9107933338487203e-09]
    - [-1.9401388403207567e-09, 1.0907788107836101e-08, 3.741201689603947e-07, 2.0238765005653847e-08,
      1.8838559031270815e-07, -1.760569814674058e-08]
    - [2.1627225853894813e-09, 2.5785392239228663e-09, 2.0238765005653847e-08, 2.138148700403747e-08,
      1.1596352447844133e-08, -5.407936624614051e-10]
    - [-1.5330556882189301e-09, 6.291792233707068e-09, 1.8838559031270815e-07, 1.1596352447844133e-08,
      1.0322196036921279e-07, -9.468988718051458e-09]
    - [4.4641614190237046e-10, -1.9107933338487203e-09, -1.760569814674058e-08, -5.407936624614051e-10,
      -9.468988718051458e-09, 2.5480075904328934e-07]
  - name: flange_T_target
    rot_sigma_deg: [0.0025591007884672406, 0.002521435515585233, 0.03601742185420074]
    trans_sigma_mm: [0.13428248574082033, 0.11855939713416654, 0.5000000006786858]
    covariance:
    - [1.994938521277755e-09, 3.4212204895898096e-11, 7.78033433470069e-09, 2.0130968813304304e-09, -2.08311248096017e-09,
      5.457611937886854e-13]
    - [3.4212204895898096e-11, 1.9366469969304856e-09, 3.93024895235413e-09, -1.3306087689927913e-09,
      2.9451758673638035e-10, -2.0956757781683188e-13]
    - [7.78033433470069e-09, 3.93024895235413e-09, 3.9516637252112546e-07, 1.7864886684541963e-08, -3.6116693090870015e-08,
      1.4882333743563504e-12]
    - [2.0130968813304304e-09, -1.3306087689927913e-09, 1.7864886684541963e-08, 1.803178597673362e-08,
      -7.1910929961689704e-09, 1.843014066330874e-12]
    - [-2.08311248096017e-09, 2.9451758673638035e-10, -3.6116693090870015e-08, -7.1910929961689704e-09,
      1.4056330648817015e-08, -1.4121951587612705e-12]
    - [5.457611937886854e-13, -2.0956757781683188e-13, 1.4882333743563504e-12, 1.843014066330874e-12,
      -1.4121951587612705e-12, 2.5000000067868577e-07]
  noise:
    method: variance-component estimation from the residuals (Foerstner; docs/solvers.md)
    iterations: 3
    converged: true
    corner_sigma_px.cam0:
      estimate: 0.01627861216826495
      given: 0.025917475754812253
      from_data: true
      redundancy: 1198.4533768900055
    corner_sigma_px.cam1:
      estimate: 0.03290671468298404
      given: 0.025917475754812253
      from_data: true
      redundancy: 1257.8601989390418
    robot_sigma_mm:
      estimate: 0.17472180839064208
      given: 0.2
      from_data: true
      redundancy: 38.77896195397159
    robot_sigma_deg:
      estimate: 0.020779573160668374
      given: 0.02
      from_data: true
      redundancy: 13.907462216961576
  unobservable: ['base_T_cam height along base z: not seen by the motion; fixed by target_height_m with
      1-sigma 0.5 mm']
robot_corrections:
- index: 0
  rot_deg: [0.0, 0.0, 0.027107683237112604]
  trans_mm: [0.0114968983204673, -0.32757054438652405, 0.1335283945475965]
  rot_sigma_deg: [0.0, 0.0, 0.005622356080134823]
  trans_sigma_mm: [0.09160286092383547, 0.07515228421705446, 0.0483281326465292]
  reproj_rms_px: 0.03112414988517279
  weight: 1.0
- index: 1
  rot_deg: [0.0, 0.0, 0.014102163700230519]
  trans_mm: [-0.009001264727456215, -0.0033856108623163323, -0.14382546072999453]
  rot_sigma_deg: [0.0, 0.0, 0.005653305627125185]
  trans_sigma_mm: [0.08144562414835008, 0.0896877387779924, 0.04854182746002115]
  reproj_rms_px: 0.03127739987855719
  weight: 1.0
- index: 2
  rot_deg: [0.0, 0.0, -0.016592326769110315]
  trans_mm: [-0.060898889762905466, 0.1407217257372058, 0.2804972695375174]
  rot_sigma_deg: [0.0, 0.0, 0.005648719277370136]
  trans_sigma_mm: [0.07575817935576305, 0.07812082418459082, 0.048124422306565245]
  reproj_rms_px: 0.03291710290161577
  weight: 1.0
- index: 3
  rot_deg: [0.0, 0.0, 0.0008937622021353617]
  trans_mm: [0.21073103944097496, -0.03463172851279842, -0.1671212120980744]
  rot_sigma_deg: [0.0, 0.0, 0.005646880560430845]
  trans_sigma_mm: [0.0598643561754523, 0.07098049099310538, 0.048280324424987774]
  reproj_rms_px: 0.05547313324270643
  weight: 1.0
- index: 4
  rot_deg: [0.0, 0.0, -0.03737213671124156]
  trans_mm: [-0.078507452407607, 0.20513462177914998, -0.15471523529040943]
  rot_sigma_deg: [0.0, 0.0, 0.0055456059635787345]
  trans_sigma_mm: [0.050492085860979266, 0.08133756217855667, 0.047749932599748884]
  reproj_rms_px: 0.034473365452516225
  weight: 1.0
- index: 5
  rot_deg: [0.0, 0.0, -0.0014566613519659277]
  trans_mm: [0.06835321154371186, 0.16880899535907773, -0.09423976056161966]
  rot_sigma_deg: [0.0, 0.0, 0.005596692281476773]
  trans_sigma_mm: [0.06923409172939826, 0.06709607017605568, 0.04794889202009382]
  reproj_rms_px: 0.025029207012370762
  weight: 1.0
- index: 6
  rot_deg: [0.0, 0.0, 0.01397386926356587]
  trans_mm: [0.18467753741615728, -0.15765397599645045, 0.1524442021749649]
  rot_sigma_deg: [0.0, 0.0, 0.00557781974961372]
  trans_sigma_mm: [0.11603105010696625, 0.1132901971607237, 0.047714974949597734]
  reproj_rms_px: 0.029378329134354148
  weight: 1.0
- index: 7
  rot_deg: [0.0, 0.0, 0.008797675719910353]
  trans_mm: [-0.08289761203199471, 0.024831167525961827, 0.01746742257452326]
  rot_sigma_deg: [0.0, 0.0, 0.005552848035086529]
  trans_sigma_mm: [0.06233216346789349, 0.0618550038428558, 0.0474988692714634]
  reproj_rms_px: 0.032313156831131375
  weight: 1.0
- index: 8
  rot_deg: [0.0, 0.0, 0.022233839806844853]
  trans_mm: [-0.19730089467389883, 0.18167030649720994, -0.2306174717683192]
  rot_sigma_deg: [0.0, 0.0, 0.005583230261379821]
  trans_sigma_mm: [0.05275127213855454, 0.04971071003089793, 0.04783661909425246]
  reproj_rms_px: 0.030116865586453465
  weight: 1.0
- index: 9
  rot_deg: [0.0, 0.0, 0.02536104403251174]
  trans_mm: [-0.2497946495882994, -0.10687725221929344, -0.22481023705195077]
  rot_sigma_deg: [0.0, 0.0, 0.005601702773705349]
  trans_sigma_mm: [0.055267396903633, 0.053199983332621, 0.047764026669157]
  reproj_rms_px: 0.04376525717622991
  weight: 1.0
- index: 10
  rot_deg: [0.0, 0.0, -0.01141775855404161]
  trans_mm: [-0.27619215191116764, -0.154704448928478, 0.030704006463932162]
  rot_sigma_deg: [0.0, 0.0, 0.005567743013205205]
  trans_sigma_mm: [0.06696651558446293, 0.056311107316192516, 0.04768474940390954]
  reproj_rms_px: 0.024783409337210637
  weight: 1.0
- index: 11
  rot_deg: [0.0, 0.0, -0.009189962118610126]
  trans_mm: [0.12473852172024989, 0.07498133306514336, 0.18007963496077398]
  rot_sigma_deg: [0.0, 0.0, 0.005635998837088759]
  trans_sigma_mm: [0.06903394823974508, 0.06968120290060441, 0.04873615808511619]
  reproj_rms_px: 0.042784398995042154
  weight: 1.0
- index: 12
  rot_deg: [0.0, 0.0, -0.023718761955289793]
  trans_mm: [0.23921175335851444, -0.01959764230700982, 0.16520979040470446]
  rot_sigma_deg: [0.0, 0.0, 0.005588497415208695]
  trans_sigma_mm: [0.053538790700610024, 0.05061188547411767, 0.04764315668080266]
  reproj_rms_px: 0.030899106034450688
  weight: 1.0
- index: 13
  rot_deg: [0.0, 0.0, 0.01738695885628625]
  trans_mm: [0.15045073503440792, 0.26855768868991287, -0.014093393457446191]
  rot_sigma_deg: [0.0, 0.0, 0.005664341605409183]
  trans_sigma_mm: [0.0649822094887977, 0.07123589331635859, 0.04881860789200607]
  reproj_rms_px: 0.0548729088512862
  weight: 1.0
- index: 14
  rot_deg: [0.0, 0.0, -0.03010921872336692]
  trans_mm: [-0.03506270008397529, -0.2602991845953668, 0.06948499828270954]
  rot_sigma_deg: [0.0, 0.0, 0.005624121708931524]
  trans_sigma_mm: [0.07750124671238963, 0.06772337013478096, 0.0487015358321614]
  reproj_rms_px: 0.030545905298512532
  weight: 1.0
reproj_rms_px: 0.03651107758391446
diagnostics:
  raw_orthogonality: 0.0017735733934075143
  loop_rot_rms_deg: 0.021179561727830913
  loop_trans_rms_mm: 0.2959680229377557
  n_poses: 15
  pairs: all
  rig: given (fixed in the refinement)
  refinement:
    method: reprojection refinement of every camera's corners with robot priors (docs/solvers.md#corner-bundle)
    corner_sigma_px: 0.016274398989665734
    corner_sigma_estimated: true
    robot_sigma_deg: 0.02077745717353944
    robot_sigma_mm: 0.17479721106612395
    loss: huber
    downweighted_frames: []
    dropped_frames: []
    iterations: 2
    cost_before: 54178.59891180005
    cost_after: 1254.840369525681
    cameras: 2
    nfev: 3
    status: 2
    message: '`ftol` termination condition is satisfied.'
    chi2_per_dof: 1.000271318872614
    f_scale: 2.0
    residual_loss: linear
    robust_scale: 1.0311348138214482
    robust_mad_scale: 1.0311348138214482
    n_downweighted: 0
    n_dropped: 0
    reproj_rms_px_start: 0.24034567480117836
    n_corners: 1260
    n_parameters: 72
    covariance: model_or_jackknife
    covariance_from: 'in every direction the larger of the model''s and the frame jackknife''s (10 folds,
      exact refits): the jackknife''s sigma is up to 2.08 x the model''s, 1.08 x on average'
    jackknife_factor: 1.1753427903593563
    jackknife_sigma_ratio: 1.0841322753056273
    jackknife_max_sigma_ratio: 2.0776848992599404
    jackknife_folds: 10
provenance:
  tool: handeye 0.1.0
  command: handeye solve poses.yaml --output calibration.yaml --export ros
  parameters:
    solver: kronecker
    configuration: null
    dof: null
    target-height-mm: null
    target-z-in-base-mm: null
    camera-z-on-flange-mm: null
    constraint-sigma-mm: null
    target-flat: null
    refine: null
    robot-sigma-mm: 0.2
    robot-sigma-deg: 0.02
    estimate-noise: true
    cam-sigma-mm: null
    cam-sigma-deg: null
    loss: null
    corner-sigma-px: null
    estimate-rig: false
    systematic: none
    pairs: all
    convention-check: true
    export: ros
    ros-parent-frame: null
    ros-child-frame: camera_optical_frame
    length-unit: null
    camera-length-unit: null
    robot-poses: null
    camera-poses-are: null
    camera-poses: null
    every: null
    min-motion-deg: null
    min-motion-mm: null
    max-dt-ms: null
    time-offset-ms: null
    max-distance-m: 20.0
  inputs:
    poses.yaml: sha256:deb17055f4d0dbe678cdfb567c1f029ced47a8cd081373f7a327c73737cbda6c
