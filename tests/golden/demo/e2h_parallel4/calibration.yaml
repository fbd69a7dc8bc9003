schema: handeye/calibration/1
configuration: eye_to_hand
solver: kronecker+refine
dof: 4
base_T_cam:
  translation_m: [0.44987906090631985, -0.00028089959670324344, -0.19994397486593776]
  quat_xyzw: [-0.6750660168394367, -0.6748246817350455, 0.21078064069602087, 0.21087684400499468]
  matrix:
  - [0.00036634085793875584, 0.8222049073529801, -0.569191493364977, 0.44987906090631985]
  - [0.9999999325022902, -0.0002852111673745075, 0.00023162470504283064, -0.00028089959670324344]
  - [2.8103198868030145e-05, -0.569191539799449, -0.8222049563405365, -0.19994397486593776]
  - [0.0, 0.0, 0.0, 1.0]
flange_T_target:
  translation_m: [-0.09994212085713572, -0.08740771037425958, -0.04499992884642252]
  quat_xyzw: [1.0432392913845041e-05, 8.096151462428933e-06, 0.00019685942783078325, 0.9999999805359915]
  matrix:
  - [0.999999922361636, -0.0003937186790740631, 1.6196410039538167e-05, -0.09994212085713572]
  - [0.0003937190169223753, 0.9999999222750616, -2.086159781369626e-05, -0.08740771037425958]
  - [-1.6188195179843318e-05, 2.0867973029459152e-05, 0.999999999651235, -0.04499992884642252]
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
  rot_deg: 0.028666142635830245
  trans_mm: 0.35194196916824144
  source:
    topic: /cam0/image/compressed
    stamp_ns: 299127130
- index: 1
  rot_deg: 0.015639999881019412
  trans_mm: 0.15814595229571918
  source:
    topic: /cam0/image/compressed
    stamp_ns: 1897660396
- index: 2
  rot_deg: 0.016062769654348535
  trans_mm: 0.30121266605664426
  source:
    topic: /cam0/image/compressed
    stamp_ns: 3503478736
- index: 3
  rot_deg: 0.004547385303833891
  trans_mm: 0.27275591941792865
  source:
    topic: /cam0/image/compressed
    stamp_ns: 5099008179
- index: 4
  rot_deg: 0.03953317575679234
  trans_mm: 0.3010107733454262
  source:
    topic: /cam0/image/compressed
    stamp_ns: 6700657939
- index: 5
  rot_deg: 0.008439741494259082
  trans_mm: 0.20566356658801024
  source:
    topic: /cam0/image/compressed
    stamp_ns: 8299482855
- index: 6
  rot_deg: 0.014055836438403408
  trans_mm: 0.31326934436395887
  source:
    topic: /cam0/image/compressed
    stamp_ns: 9903166946
- index: 7
  rot_deg: 0.009245799385199168
  trans_mm: 0.10526442790760732
  source:
    topic: /cam0/image/compressed
    stamp_ns: 11502640722
- index: 8
  rot_deg: 0.023863052905115017
  trans_mm: 0.3820386206036004
  source:
    topic: /cam0/image/compressed
    stamp_ns: 13101266705
- index: 9
  rot_deg: 0.025618761324198318
  trans_mm: 0.4189814018546563
  source:
    topic: /cam0/image/compressed
    stamp_ns: 14695592980
- index: 10
  rot_deg: 0.011035079766039116
  trans_mm: 0.2919798359747857
  source:
    topic: /cam0/image/compressed
    stamp_ns: 16300104058
- index: 11
  rot_deg: 0.01485140272493966
  trans_mm: 0.28029494757915957
  source:
    topic: /cam0/image/compressed
    stamp_ns: 17901367372
- index: 12
  rot_deg: 0.024803196663486456
  trans_mm: 0.3468508742115752
  source:
    topic: /cam0/image/compressed
    stamp_ns: 19502007923
- index: 13
  rot_deg: 0.018756315688791256
  trans_mm: 0.2761099824539977
  source:
    topic: /cam0/image/compressed
    stamp_ns: 21098764186
- index: 14
  rot_deg: 0.030517289465230128
  trans_mm: 0.27563667124177776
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
    rot_sigma_deg: [0.0023797245583300837, 0.00285195192181894, 0.035037122063124114]
    trans_sigma_mm: [0.1462062048407148, 0.3212193528237247, 0.5047776318266921]
    covariance:
    - [1.725075551136013e-09, -1.336030462711483e-10, -1.9394789014949094e-09, 2.163540626722182e-09,
      -1.5324349217771337e-09, 4.464982155678297e-10]
    - [-1.336030462711483e-10, 2.477645312321772e-09, 1.091128570584744e-08, 2.5777740071156722e-09, 6.293480093289424e-09,
      -1.9110411215362143e-09]
    - [-1.9394789014949094e-09, 1.091128570584744e-08, 3.739483209120351e-07, 2.0250486716554757e-08,
      1.883084812618572e-07, -1.7611295095722376e-08]
    - [2.163540626722182e-09, 2.5777740071156722e-09, 2.0250486716554757e-08, 2.1376254333925055e-08,
      1.1603865145305434e-08, -5.389152320840371e-10]
    - [-1.5324349217771337e-09, 6.293480093289424e-09, 1.883084812618572e-07, 1.1603865145305434e-08,
      1.0318187262849252e-07, -9.471558584021139e-09]
    - [4.464982155678297e-10, -1.9110411215362143e-09, -1.7611295095722376e-08, -5.389152320840371e-10,
      -9.471558584021139e-09, 2.548004575925635e-07]
  - name: flange_T_target
    rot_sigma_deg: [0.0025593860992134503, 0.002521447288069599, 0.03600849530308185]
    trans_sigma_mm: [0.1342566026485948, 0.11853060677666269, 0.5000000000152591]
    covariance:
    - [1.995383372163761e-09, 3.44332558558527e-11, 7.780004244123206e-09, 2.0133496131457273e-09, -2.083066151106501e-09,
      -4.2007640891316774e-19]
    - [3.44332558558527e-11, 1.9366650812317308e-09, 3.935189991288365e-09, -1.3289500080534789e-09, 2.946030368706801e-10,
      -6.570483847576835e-20]
    - [7.780004244123206e-09, 3.935189991288365e-09, 3.949705208738338e-07, 1.784255985648807e-08, -3.6096403321394384e-08,
      -3.2979620008750907e-18]
    - [2.0133496131457273e-09, -1.3289500080534789e-09, 1.784255985648807e-08, 1.8024835354742667e-08,
      -7.192402910820411e-09, 1.5859298598819406e-22]
    - [-2.083066151106501e-09, 2.946030368706801e-10, -3.6096403321394384e-08, -7.192402910820411e-09,
      1.4049504742843837e-08, 1.3806033826866128e-18]
    - [-4.2007640891316774e-19, -6.570483847576835e-20, -3.2979620008750907e-18, 1.5859298598819406e-22,
      1.3806033826866128e-18, 2.5000000001525913e-07]
  noise:
    method: variance-component estimation from the residuals (Foerstner; docs/solvers.md)
    iterations: 2
    converged: true
    corner_sigma_px.cam0:
      estimate: 0.016278515403344188
      given: 0.025917475754812253
      from_data: true
      redundancy: 1198.4545734920703
    corner_sigma_px.cam1:
      estimate: 0.032906705441286384
      given: 0.025917475754812253
      from_data: true
      redundancy: 1257.8593256728502
    robot_sigma_mm:
      estimate: 0.17472452517783532
      given: 0.2
      from_data: true
      redundancy: 38.77866631885667
    robot_sigma_deg:
      estimate: 0.02077953015659155
      given: 0.02
      from_data: true
      redundancy: 13.90743451631535
  unobservable: ['base_T_cam height along base z: not seen by the motion; fixed by target_height_m with
      1-sigma 0.5 mm']
robot_corrections:
- index: 0
  rot_deg: [0.0, 0.0, 0.02710760671691057]
  trans_mm: [0.011502513997234556, -0.3275676163682311, 0.13352837764576228]
  rot_sigma_deg: [0.0, 0.0, 0.005623003869232204]
  trans_sigma_mm: [0.09156419767119284, 0.0751200564934133, 0.04831143776678475]
  reproj_rms_px: 0.031124138256258843
  weight: 1.0
- index: 1
  rot_deg: [0.0, 0.0, 0.014102190653371665]
  trans_mm: [-0.008999536311893212, -0.003390280082462912, -0.14382122884660734]
  rot_sigma_deg: [0.0, 0.0, 0.0056539652767246375]
  trans_sigma_mm: [0.08141227099011923, 0.08964918910731041, 0.04852527976177003]
  reproj_rms_px: 0.03127737493916188
  weight: 1.0
- index: 2
  rot_deg: [0.0, 0.0, -0.016592267365895034]
  trans_mm: [-0.06090435301059905, 0.1407183949607813, 0.2804949491582433]
  rot_sigma_deg: [0.0, 0.0, 0.005649377137681612]
  trans_sigma_mm: [0.07572732671228893, 0.0780872077411729, 0.048107542326750324]
  reproj_rms_px: 0.032917091650425126
  weight: 1.0
- index: 3
  rot_deg: [0.0, 0.0, 0.0008940656376305482]
  trans_mm: [0.21072839819913858, -0.03463769718276856, -0.16712490513778272]
  rot_sigma_deg: [0.0, 0.0, 0.005647537815164257]
  trans_sigma_mm: [0.05984165517028951, 0.07094995508124854, 0.04826356413963336]
  reproj_rms_px: 0.05547309362623493
  weight: 1.0
- index: 4
  rot_deg: [0.0, 0.0, -0.03737215950333857]
  trans_mm: [-0.07850762695522144, 0.20514341833926103, -0.15471253450705327]
  rot_sigma_deg: [0.0, 0.0, 0.0055462239651797056]
  trans_sigma_mm: [0.05047127848810274, 0.08130264118573355, 0.04773276929375842]
  reproj_rms_px: 0.034473350890857526
  weight: 1.0
- index: 5
  rot_deg: [0.0, 0.0, -0.0014566164644644918]
  trans_mm: [0.06835527768257467, 0.1688100237204039, -0.09423991822487067]
  rot_sigma_deg: [0.0, 0.0, 0.005597330181104894]
  trans_sigma_mm: [0.06920567225554816, 0.06706718003006508, 0.04793187745993704]
  reproj_rms_px: 0.025029207209956265
  weight: 1.0
- index: 6
  rot_deg: [0.0, 0.0, 0.01397383442910711]
  trans_mm: [0.18468273676437078, -0.15764635002079608, 0.15244252770451697]
  rot_sigma_deg: [0.0, 0.0, 0.005578450152420695]
  trans_sigma_mm: [0.11598141292414696, 0.11324143431700871, 0.04769777567304897]
  reproj_rms_px: 0.029378332874935978
  weight: 1.0
- index: 7
  rot_deg: [0.0, 0.0, 0.008797563504596794]
  trans_mm: [-0.08290313767299476, 0.024836772238977824, 0.017466577976710175]
  rot_sigma_deg: [0.0, 0.0, 0.005553468853323608]
  trans_sigma_mm: [0.06230624832752561, 0.061828476512758836, 0.047481493171348366]
  reproj_rms_px: 0.032313146061335826
  weight: 1.0
- index: 8
  rot_deg: [0.0, 0.0, 0.022233782284485193]
  trans_mm: [-0.19730209550909256, 0.18167207233084623, -0.23061528212479732]
  rot_sigma_deg: [0.0, 0.0, 0.0055838629221840455]
  trans_sigma_mm: [0.05273032445983146, 0.0496893759121874, 0.04781951655994971]
  reproj_rms_px: 0.030116881077457355
  weight: 1.0
- index: 9
  rot_deg: [0.0, 0.0, 0.02536096519578423]
  trans_mm: [-0.24979240420071727, -0.10688069704655878, -0.22480443824271207]
  rot_sigma_deg: [0.0, 0.0, 0.005602342592689477]
  trans_sigma_mm: [0.055246192928060205, 0.05317720115320417, 0.04774685343418145]
  reproj_rms_px: 0.043765260426054005
  weight: 1.0
- index: 10
  rot_deg: [0.0, 0.0, -0.011417825107534437]
  trans_mm: [-0.27618479843142585, -0.15469968482208715, 0.03070621535321615]
  rot_sigma_deg: [0.0, 0.0, 0.005568369679771319]
  trans_sigma_mm: [0.06693861769867857, 0.05628697001364898, 0.047667527638735094]
  reproj_rms_px: 0.02478340785709787
  weight: 1.0
- index: 11
  rot_deg: [0.0, 0.0, -0.009189903420384822]
  trans_mm: [0.12473259562082264, 0.0749797441940488, 0.1800756204456618]
  rot_sigma_deg: [0.0, 0.0, 0.005636651907032498]
  trans_sigma_mm: [0.06900620638776332, 0.06965126493892665, 0.048719769787052766]
  reproj_rms_px: 0.04278439662620476
  weight: 1.0
- index: 12
  rot_deg: [0.0, 0.0, -0.02371884561696944]
  trans_mm: [0.23920531010958138, -0.01959687451993739, 0.1652048774212092]
  rot_sigma_deg: [0.0, 0.0, 0.00558913212749561]
  trans_sigma_mm: [0.05351773889191241, 0.05059015241730797, 0.04762589143000021]
  reproj_rms_px: 0.030899091924308324
  weight: 1.0
- index: 13
  rot_deg: [0.0, 0.0, 0.017386861774249005]
  trans_mm: [0.15045710853192124, 0.2685532462380558, -0.014088367979615971]
  rot_sigma_deg: [0.0, 0.0, 0.005665005555447648]
  trans_sigma_mm: [0.0649570142126923, 0.07120526407320933, 0.04880227636878014]
  reproj_rms_px: 0.05487281510457748
  weight: 1.0
- index: 14
  rot_deg: [0.0, 0.0, -0.03010919517789289]
  trans_mm: [-0.035070132275520784, -0.26029874121131646, 0.06948315593985577]
  rot_sigma_deg: [0.0, 0.0, 0.005624770137875841]
  trans_sigma_mm: [0.07746916750003409, 0.06769427816612303, 0.04868512746895259]
  reproj_rms_px: 0.030545890696069115
  weight: 1.0
reproj_rms_px: 0.03651105932353458
diagnostics:
  raw_orthogonality: 0.0017735733934075143
  loop_rot_rms_deg: 0.021179561612488056
  loop_trans_rms_mm: 0.29596797740353076
  n_poses: 15
  pairs: all
  rig: given (fixed in the refinement)
  refinement:
    method: reprojection refinement of every camera's corners with robot priors (docs/solvers.md#corner-bundle)
    corner_sigma_px: 0.016278611708480842
    corner_sigma_estimated: true
    robot_sigma_deg: 0.020779572616086803
    robot_sigma_mm: 0.1747218493990617
    loss: huber
    downweighted_frames: []
    dropped_frames: []
    iterations: 5
    cost_before: 54178.59891180005
    cost_after: 1254.4933799867279
    cameras: 2
    nfev: 6
    status: 2
    message: '`ftol` termination condition is satisfied.'
    chi2_per_dof: 0.9999947229865962
    f_scale: 2.0
    residual_loss: linear
    robust_scale: 1.0313071332087096
    robust_mad_scale: 1.0313071332087096
    n_downweighted: 0
    n_dropped: 0
    reproj_rms_px_start: 0.24034567480117836
    n_corners: 1260
    n_parameters: 72
    covariance: model_or_jackknife
    covariance_from: 'in every direction the larger of the model''s and the frame jackknife''s (10 folds,
      linearised refits): the jackknife''s sigma is up to 2.08 x the model''s, 1.08 x on average'
    jackknife_factor: 1.175482344543738
    jackknife_sigma_ratio: 1.084196635552674
    jackknife_max_sigma_ratio: 2.077757693295261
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
