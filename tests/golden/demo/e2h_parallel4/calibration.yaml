schema: handeye/calibration/1
configuration: eye_to_hand
solver: kronecker+refine
dof: 4
base_T_cam:
  translation_m: [0.4498790599655224, -0.00028089463486965566, -0.1999438852043835]
  quat_xyzw: [-0.6750660146784561, -0.6748246844405416, 0.21078064071367236, 0.2108768422473266]
  matrix:
  - [0.00036633354011470474, 0.8222049088227114, -0.5691914912466405, 0.4498790599655224]
  - [0.9999999325049812, -0.00028520534703930074, 0.00023162025620212707, -0.00028089463486965566]
  - [2.810285483920655e-05, -0.5691915376793188, -0.82220495780826, -0.1999438852043835]
  - [0.0, 0.0, 0.0, 1.0]
flange_T_target:
  translation_m: [-0.0999421216657984, -0.08740771095116268, -0.04500001651789427]
  quat_xyzw: [1.0431744102576016e-05, 8.096859551011895e-06, 0.00019685604754808637, 0.999999980536658]
  matrix:
  - [0.9999999223642753, -0.0003937119185045254, 1.6197825890654268e-05, -0.0999421216657984]
  - [0.00039371225636191374, 0.9999999222777504, -2.086029996756216e-05, -0.08740771095116268]
  - [-1.6189611683025527e-05, 2.086667563059549e-05, 0.9999999996512394, -0.04500001651789427]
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
  offset_along_direction_m: -0.19995231225458845
  scatter_m: 4.298144579739421e-05
  offset_sigma_m: 0.0005018440043308622
  given_by: target_height_m of the pose set
  sigma_given_by: sigma_m of the pose set
residuals:
- index: 0
  rot_deg: 0.02866621317027153
  trans_mm: 0.3519416654666867
  source:
    topic: /cam0/image/compressed
    stamp_ns: 299127130
- index: 1
  rot_deg: 0.01564002953185718
  trans_mm: 0.15814575018399857
  source:
    topic: /cam0/image/compressed
    stamp_ns: 1897660396
- index: 2
  rot_deg: 0.016062687566248394
  trans_mm: 0.3012132498319098
  source:
    topic: /cam0/image/compressed
    stamp_ns: 3503478736
- index: 3
  rot_deg: 0.004547521252601923
  trans_mm: 0.2727557622080142
  source:
    topic: /cam0/image/compressed
    stamp_ns: 5099008179
- index: 4
  rot_deg: 0.039533158558819066
  trans_mm: 0.30101125837156373
  source:
    topic: /cam0/image/compressed
    stamp_ns: 6700657939
- index: 5
  rot_deg: 0.008439691144975893
  trans_mm: 0.20566373769082857
  source:
    topic: /cam0/image/compressed
    stamp_ns: 8299482855
- index: 6
  rot_deg: 0.014055872237139251
  trans_mm: 0.31327016025689974
  source:
    topic: /cam0/image/compressed
    stamp_ns: 9903166946
- index: 7
  rot_deg: 0.009245845416139414
  trans_mm: 0.10526499848878298
  source:
    topic: /cam0/image/compressed
    stamp_ns: 11502640722
- index: 8
  rot_deg: 0.023863052482985554
  trans_mm: 0.38203843198039983
  source:
    topic: /cam0/image/compressed
    stamp_ns: 13101266705
- index: 9
  rot_deg: 0.02561878219931601
  trans_mm: 0.41898148881958175
  source:
    topic: /cam0/image/compressed
    stamp_ns: 14695592980
- index: 10
  rot_deg: 0.011035047105554493
  trans_mm: 0.29197886370258624
  source:
    topic: /cam0/image/compressed
    stamp_ns: 16300104058
- index: 11
  rot_deg: 0.014851416149963572
  trans_mm: 0.2802955186158201
  source:
    topic: /cam0/image/compressed
    stamp_ns: 17901367372
- index: 12
  rot_deg: 0.024803179331106432
  trans_mm: 0.3468509097195687
  source:
    topic: /cam0/image/compressed
    stamp_ns: 19502007923
- index: 13
  rot_deg: 0.01875629707878183
  trans_mm: 0.27610946664521685
  source:
    topic: /cam0/image/compressed
    stamp_ns: 21098764186
- index: 14
  rot_deg: 0.03051724858311278
  trans_mm: 0.2756363847998397
  source:
    topic: /cam0/image/compressed
    stamp_ns: 22703644023
observability:
  dof: 4
  robot: 4-DOF (all rotations about one vertical axis)
  singular_values: [24.03515885907101, 24.035158859071007, 22.530972367172744, 18.357921134024163, 18.35792113402416,
    17.681340646243925, 8.344538673013401, 8.344538673013393, 2.6949037368003577, 2.694903736800356, 2.57977762711187,
    3.7627809224667915e-15]
  condition_number: 9.316756067064205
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
    rot_sigma_deg: [0.0019527890960385644, 0.0020245384956959845, 0.02612452393194841]
    trans_sigma_mm: [0.08843134963302374, 0.23169858562976312, 0.502473817438688]
    covariance:
    - [1.1616235766064822e-09, 7.604016317867638e-12, 7.968263857215875e-12, 4.2588918930341934e-12, -5.343376882554897e-10,
      -1.2867428210638893e-10]
    - [7.604016317867638e-12, 1.2485525137784312e-09, -1.4986649742067588e-11, 6.579559958130949e-10,
      -4.30707290504156e-11, -7.109423919584385e-10]
    - [7.968263857215875e-12, -1.4986649742067588e-11, 2.0789857149767718e-07, 6.077077202914933e-09,
      9.7928148013379e-08, 8.014835119199556e-12]
    - [4.2588918930341934e-12, 6.579559958130949e-10, 6.077077202914933e-09, 7.820103597918087e-09, 2.844661279283741e-09,
      -3.56021802272787e-10]
    - [-5.343376882554897e-10, -4.30707290504156e-11, 9.7928148013379e-08, 2.844661279283741e-09, 5.368423458283268e-08,
      7.594079674624339e-11]
    - [-1.2867428210638893e-10, -7.109423919584385e-10, 8.014835119199556e-12, -3.56021802272787e-10,
      7.594079674624339e-11, 2.52479937211408e-07]
  - name: flange_T_target
    rot_sigma_deg: [0.0019833249171883577, 0.0019963513764945395, 0.02667599208702085]
    trans_sigma_mm: [0.09095674421681246, 0.0960642223392568, 0.5000000005933198]
    covariance:
    - [1.198236297771915e-09, 1.4495441693753666e-11, -2.5503481164137352e-12, -4.0463647702777095e-11,
      -1.5942670909110802e-10, 2.3360798639667996e-15]
    - [1.4495441693753666e-11, 1.21402799724004e-09, -5.5597634771130575e-11, 9.871636798542093e-12, 1.2947416829673359e-11,
      5.901292124692505e-16]
    - [-2.5503481164137352e-12, -5.5597634771130575e-11, 2.1676836156487061e-07, 1.4646566981790848e-08,
      -2.024854770430422e-08, 3.8309023888460653e-16]
    - [-4.0463647702777095e-11, 9.871636798542093e-12, 1.4646566981790848e-08, 8.273129318522646e-09,
      -1.356513595959843e-09, 6.068286883404228e-17]
    - [-1.5942670909110802e-10, 1.2947416829673359e-11, -2.024854770430422e-08, -1.356513595959843e-09,
      9.228334813646165e-09, -8.405248068863298e-16]
    - [2.3360798639667996e-15, 5.901292124692505e-16, 3.8309023888460653e-16, 6.068286883404228e-17, -8.405248068863298e-16,
      2.500000005933199e-07]
  noise:
    method: variance-component estimation from the residuals (Foerstner; docs/solvers.md)
    iterations: 3
    converged: true
    corner_sigma_px.cam0:
      estimate: 0.016278611996620222
      given: 0.025917475754812253
      from_data: true
      redundancy: 1198.4533770085582
    corner_sigma_px.cam1:
      estimate: 0.03290671505327901
      given: 0.025917475754812253
      from_data: true
      redundancy: 1257.8601987888997
    robot_sigma_mm:
      estimate: 0.17472179441304625
      given: 0.2
      from_data: true
      redundancy: 38.77896199175308
    robot_sigma_deg:
      estimate: 0.02077957354583026
      given: 0.02
      from_data: true
      redundancy: 13.907462210664356
  unobservable: ['base_T_cam height along base z: not seen by the motion; fixed by target_height_m with
      1-sigma 0.5 mm']
robot_corrections:
- index: 0
  rot_deg: [0.0, 0.0, 0.02710769236625023]
  trans_mm: [0.011502756177165327, -0.32756705351357324, 0.13352884420198782]
  rot_sigma_deg: [0.0, 0.0, 0.005622356026907034]
  trans_sigma_mm: [0.09160286636006608, 0.0751522927980004, 0.04832813560218086]
  reproj_rms_px: 0.03112415084493853
  weight: 1.0
- index: 1
  rot_deg: [0.0, 0.0, 0.014102165854619502]
  trans_mm: [-0.009002891459818805, -0.0033900576491564874, -0.1438249690232466]
  rot_sigma_deg: [0.0, 0.0, 0.005653305701134444]
  trans_sigma_mm: [0.08144563264999125, 0.0896877474698217, 0.048541832173125306]
  reproj_rms_px: 0.031277399964860834
  weight: 1.0
- index: 2
  rot_deg: [0.0, 0.0, -0.016592321303558925]
  trans_mm: [-0.060903165780234386, 0.1407181501796056, 0.28049761696669384]
  rot_sigma_deg: [0.0, 0.0, 0.005648719233206553]
  trans_sigma_mm: [0.07575818623864904, 0.07812083182961894, 0.04812442650850542]
  reproj_rms_px: 0.032917102782064014
  weight: 1.0
- index: 3
  rot_deg: [0.0, 0.0, 0.0008937695235954237]
  trans_mm: [0.21073202981987882, -0.03463801942635505, -0.16712097775388665]
  rot_sigma_deg: [0.0, 0.0, 0.005646880509752195]
  trans_sigma_mm: [0.059864361257722654, 0.07098049741952411, 0.04828032924418]
  reproj_rms_px: 0.055473132599699326
  weight: 1.0
- index: 4
  rot_deg: [0.0, 0.0, -0.037372133267484]
  trans_mm: [-0.07850874373383923, 0.20514476375266924, -0.15471475458120787]
  rot_sigma_deg: [0.0, 0.0, 0.005545605855025054]
  trans_sigma_mm: [0.05049209111081877, 0.08133756818478005, 0.04774993777999633]
  reproj_rms_px: 0.03447336525295175
  weight: 1.0
- index: 5
  rot_deg: [0.0, 0.0, -0.0014566565919121876]
  trans_mm: [0.06835656972559002, 0.16881024120801996, -0.09423924532162226]
  rot_sigma_deg: [0.0, 0.0, 0.005596692158797362]
  trans_sigma_mm: [0.06923409791321482, 0.06709607659680554, 0.04794889724204642]
  reproj_rms_px: 0.02502920710484501
  weight: 1.0
- index: 6
  rot_deg: [0.0, 0.0, 0.013973869245578174]
  trans_mm: [0.18468574893279696, -0.1576445808717852, 0.15244466057439254]
  rot_sigma_deg: [0.0, 0.0, 0.005577819673281113]
  trans_sigma_mm: [0.11603105957628353, 0.11329020840481903, 0.04771497839385366]
  reproj_rms_px: 0.02937832948435977
  weight: 1.0
- index: 7
  rot_deg: [0.0, 0.0, 0.008797683364720253]
  trans_mm: [-0.08290310678992056, 0.024837491137639937, 0.017467881040757822]
  rot_sigma_deg: [0.0, 0.0, 0.005552848026951371]
  trans_sigma_mm: [0.062332171489875104, 0.06185500861411235, 0.04749887255294113]
  reproj_rms_px: 0.03231315674104002
  weight: 1.0
- index: 8
  rot_deg: [0.0, 0.0, 0.02223385157981849]
  trans_mm: [-0.19730398363657595, 0.18167276600342677, -0.23061697681256538]
  rot_sigma_deg: [0.0, 0.0, 0.005583230123099757]
  trans_sigma_mm: [0.05275127895497835, 0.04971071430165117, 0.04783662394757256]
  reproj_rms_px: 0.03011686593053312
  weight: 1.0
- index: 9
  rot_deg: [0.0, 0.0, 0.025361056245931893]
  trans_mm: [-0.24979825086971846, -0.10688035004832827, -0.2248098034556115]
  rot_sigma_deg: [0.0, 0.0, 0.005601702662048193]
  trans_sigma_mm: [0.055267401219859784, 0.05319998902525402, 0.047764030998835624]
  reproj_rms_px: 0.04376525706548986
  weight: 1.0
- index: 10
  rot_deg: [0.0, 0.0, -0.01141775389190276]
  trans_mm: [-0.27618553519266636, -0.15469956965679219, 0.03070444474855818]
  rot_sigma_deg: [0.0, 0.0, 0.005567742932209929]
  trans_sigma_mm: [0.06696652595662757, 0.05631111346895771, 0.04768475270862433]
  reproj_rms_px: 0.024783409382607997
  weight: 1.0
- index: 11
  rot_deg: [0.0, 0.0, -0.009189958453341468]
  trans_mm: [0.12473691894642423, 0.07497913322055595, 0.1800800118076029]
  rot_sigma_deg: [0.0, 0.0, 0.005635998693815996]
  trans_sigma_mm: [0.06903395515787591, 0.06968120965222979, 0.04873616169946963]
  reproj_rms_px: 0.0427843989324764
  weight: 1.0
- index: 12
  rot_deg: [0.0, 0.0, -0.02371874850805329]
  trans_mm: [0.2392092903132821, -0.01959702667712693, 0.16521033877952596]
  rot_sigma_deg: [0.0, 0.0, 0.005588497234721326]
  trans_sigma_mm: [0.05353879352001449, 0.05061189006012401, 0.04764315924760907]
  reproj_rms_px: 0.030899106538946144
  weight: 1.0
- index: 13
  rot_deg: [0.0, 0.0, 0.01738695963227067]
  trans_mm: [0.15045277956854494, 0.26855172860014104, -0.01409330532416096]
  rot_sigma_deg: [0.0, 0.0, 0.005664341514452998]
  trans_sigma_mm: [0.0649822133924453, 0.07123589900609917, 0.048818612725081416]
  reproj_rms_px: 0.05487291125989962
  weight: 1.0
- index: 14
  rot_deg: [0.0, 0.0, -0.0301092119998319]
  trans_mm: [-0.03506987712046275, -0.26029851168874024, 0.06948543612389925]
  rot_sigma_deg: [0.0, 0.0, 0.005624121612825761]
  trans_sigma_mm: [0.07750125476896844, 0.06772337676256418, 0.04870153946441807]
  reproj_rms_px: 0.03054590518785039
  weight: 1.0
reproj_rms_px: 0.036511077847054284
diagnostics:
  raw_orthogonality: 0.00177357377953404
  loop_rot_rms_deg: 0.021179561443877594
  loop_trans_rms_mm: 0.29596800498532794
  n_poses: 15
  pairs: all
  rig: given (fixed in the refinement)
  refinement:
    method: reprojection refinement of every camera's corners with robot priors (docs/solvers.md#corner-bundle)
    corner_sigma_px: 0.016274399284676003
    corner_sigma_estimated: true
    robot_sigma_deg: 0.020777456809856536
    robot_sigma_mm: 0.17479722762025487
    loss: huber
    downweighted_frames: []
    dropped_frames: []
    iterations: 2
    cost_before: 54178.598730740916
    cost_after: 1254.840368814878
    cameras: 2
    nfev: 3
    status: 2
    message: '`ftol` termination condition is satisfied.'
    chi2_per_dof: 1.0002713183060008
    f_scale: 2.0
    residual_loss: linear
    robust_scale: 1.031101763154633
    robust_mad_scale: 1.031101763154633
    n_downweighted: 0
    n_dropped: 0
    reproj_rms_px_start: 0.24034567439957344
    n_corners: 1260
    n_parameters: 72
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
    poses.yaml: sha256:ae4e366c6e6ea65771c5099d66c820df012ffd14587c8071c624f4c71a5ca3c5
