schema: handeye/report/1
calibration: calibration.yaml
poses: poses.yaml
ground_truth: session.ground_truth.yaml
metrics:
  configuration: eye_to_hand
  dof: 4
  solver: kronecker+refine
  n_poses: 15
  loop_rot_rms_deg: 0.021179561612488344
  loop_rot_max_deg: 0.039533175756827584
  loop_trans_rms_mm: 0.29596797740357655
  loop_trans_max_mm: 0.41898140185471366
  reproj_rms_px: 0.23797941287586355
  reproj_max_px: 0.5366986232134286
  reproj_rms_px_by_camera:
    cam0: 0.3148330762256929
    cam1: 0.11894761880655072
  n_corners: 1260
  repeat_positioning:
    point: board centre (mean of the board points)
    point_in_target_m: [0.09999999999999998, 0.08749999999999998, 0.0]
    frame: flange
    rms_mm: 0.2883302237704959
    max_mm: 0.3752094895697391
  raw_orthogonality: 0.0017735733934075143
  error_vs_truth:
    source: ground truth
    base_T_cam:
      rot_deg: 0.021090653793459414
      trans_mm: 0.31091745440698015
      rot_tilt_deg: 0.0020600544029126524
      rot_yaw_deg: -0.02098980355649532
      trans_horizontal_mm: 0.3058281344288384
      trans_vertical_mm: 0.05602513406224863
    flange_T_target:
      rot_deg: 0.022609125808493828
      trans_mm: 0.10893748326834815
      rot_tilt_deg: 0.0015132269451563368
      rot_yaw_deg: 0.022558428891805562
      trans_horizontal_mm: 0.10893746003101984
      trans_vertical_mm: 7.115357748138651e-05
per_pose:
- index: 0
  source:
    topic: /cam0/image/compressed
    stamp_ns: 299127130
  rot_deg: 0.028666142635798378
  trans_mm: 0.3519419691679581
  reproj_rms_px: 0.3694704865368701
  repeat_mm: 0.3586513664920862
  held_out_rot_deg: 0.030818460178132022
  held_out_trans_mm: 0.4276430590434287
  held_out_reproj_rms_px: 0.4511935219196468
  held_out_z: 1.3557905067477007
- index: 1
  source:
    topic: /cam0/image/compressed
    stamp_ns: 1897660396
  rot_deg: 0.015639999880985744
  trans_mm: 0.1581459522955859
  reproj_rms_px: 0.10601342128450644
  repeat_mm: 0.14962550637139485
  held_out_rot_deg: 0.017008853086630058
  held_out_trans_mm: 0.1725451591592987
  held_out_reproj_rms_px: 0.11336692640058527
  held_out_z: -0.07853469574831896
- index: 2
  source:
    topic: /cam0/image/compressed
    stamp_ns: 3503478736
  rot_deg: 0.016062769654376724
  trans_mm: 0.3012126660570611
  reproj_rms_px: 0.3057827579237334
  repeat_mm: 0.3232778049988535
  held_out_rot_deg: 0.01785282467144057
  held_out_trans_mm: 0.33348024969673024
  held_out_reproj_rms_px: 0.34560402971022514
  held_out_z: 0.0
- index: 3
  source:
    topic: /cam0/image/compressed
    stamp_ns: 5099008179
  rot_deg: 0.004547385303845563
  trans_mm: 0.2727559194177151
  reproj_rms_px: 0.28655326652481194
  repeat_mm: 0.2756167588009638
  held_out_rot_deg: 0.00497499983485879
  held_out_trans_mm: 0.30365355112209275
  held_out_reproj_rms_px: 0.3166184106101066
  held_out_z: -0.5098981746258359
- index: 4
  source:
    topic: /cam0/image/compressed
    stamp_ns: 6700657939
  rot_deg: 0.039533175756827584
  trans_mm: 0.30101077334581555
  reproj_rms_px: 0.2369837776087531
  repeat_mm: 0.27133835237362647
  held_out_rot_deg: 0.042350567966658426
  held_out_trans_mm: 0.3633127024333981
  held_out_reproj_rms_px: 0.30542968270591764
  held_out_z: 1.549290817360188
- index: 5
  source:
    topic: /cam0/image/compressed
    stamp_ns: 8299482855
  rot_deg: 0.008439741494268982
  trans_mm: 0.205663566588405
  reproj_rms_px: 0.2254971256648867
  repeat_mm: 0.21287701427985856
  held_out_rot_deg: 0.009893436033278987
  held_out_trans_mm: 0.2350280069729995
  held_out_reproj_rms_px: 0.25941951451610606
  held_out_z: -0.951889131951749
- index: 6
  source:
    topic: /cam0/image/compressed
    stamp_ns: 9903166946
  rot_deg: 0.014055836438370738
  trans_mm: 0.3132693443635397
  reproj_rms_px: 0.24379736162067497
  repeat_mm: 0.29301958399249717
  held_out_rot_deg: 0.015359659482639308
  held_out_trans_mm: 0.45420488730215486
  held_out_reproj_rms_px: 0.3988332804232334
  held_out_z: 1.6151355181217744
- index: 7
  source:
    topic: /cam0/image/compressed
    stamp_ns: 11502640722
  rot_deg: 0.009245799385171668
  trans_mm: 0.10526442790793769
  reproj_rms_px: 0.10094670580322548
  repeat_mm: 0.09027028060759151
  held_out_rot_deg: 0.009914862509680999
  held_out_trans_mm: 0.12179631045478378
  held_out_reproj_rms_px: 0.1167595704586681
  held_out_z: -0.9478158175955994
- index: 8
  source:
    topic: /cam0/image/compressed
    stamp_ns: 13101266705
  rot_deg: 0.023863052905077176
  trans_mm: 0.38203862060393934
  reproj_rms_px: 0.18245194151398736
  repeat_mm: 0.3597582400227421
  held_out_rot_deg: 0.025566794133283055
  held_out_trans_mm: 0.41671947774034174
  held_out_reproj_rms_px: 0.20101773862688085
  held_out_z: 1.2409513101327716
- index: 9
  source:
    topic: /cam0/image/compressed
    stamp_ns: 14695592980
  rot_deg: 0.02561876132416148
  trans_mm: 0.41898140185471366
  reproj_rms_px: 0.16073463483537317
  repeat_mm: 0.3752094895697391
  held_out_rot_deg: 0.02744092793787546
  held_out_trans_mm: 0.45963592840466133
  held_out_reproj_rms_px: 0.1829583062620083
  held_out_z: 1.8064446344972331
- index: 10
  source:
    topic: /cam0/image/compressed
    stamp_ns: 16300104058
  rot_deg: 0.011035079766070825
  trans_mm: 0.2919798359748491
  reproj_rms_px: 0.3227627406704595
  repeat_mm: 0.3164954969533632
  held_out_rot_deg: 0.011839596381726736
  held_out_trans_mm: 0.35688754626704083
  held_out_reproj_rms_px: 0.38831579113225123
  held_out_z: 0.34556313427244634
- index: 11
  source:
    topic: /cam0/image/compressed
    stamp_ns: 17901367372
  rot_deg: 0.014851402724964555
  trans_mm: 0.28029494757929374
  reproj_rms_px: 0.1065438338246751
  repeat_mm: 0.28747806641819373
  held_out_rot_deg: 0.016366658713312613
  held_out_trans_mm: 0.31366983330341724
  held_out_reproj_rms_px: 0.12347063311400411
  held_out_z: -0.1415959930215673
- index: 12
  source:
    topic: /cam0/image/compressed
    stamp_ns: 19502007923
  rot_deg: 0.024803196663522716
  trans_mm: 0.3468508742115305
  reproj_rms_px: 0.09692664663450418
  repeat_mm: 0.29915496509959777
  held_out_rot_deg: 0.026605828306569913
  held_out_trans_mm: 0.3768584133468713
  held_out_reproj_rms_px: 0.10776989305187776
  held_out_z: 0.6744907594765952
- index: 13
  source:
    topic: /cam0/image/compressed
    stamp_ns: 21098764186
  rot_deg: 0.018756315688755798
  trans_mm: 0.27610998245450463
  reproj_rms_px: 0.29430719350203455
  repeat_mm: 0.2946225613059085
  held_out_rot_deg: 0.020099761777823105
  held_out_trans_mm: 0.321826855562258
  held_out_reproj_rms_px: 0.338415642734862
  held_out_z: 0.19786788198785413
- index: 14
  source:
    topic: /cam0/image/compressed
    stamp_ns: 22703644023
  rot_deg: 0.030517289465267997
  trans_mm: 0.27563667124112884
  reproj_rms_px: 0.2808006325400967
  repeat_mm: 0.2706573019635898
  held_out_rot_deg: 0.03271460188362003
  held_out_trans_mm: 0.32088555337224917
  held_out_reproj_rms_px: 0.3287129260262355
  held_out_z: 1.0446205118779655
cross_validation:
  method: leave-one-out
  requested: auto
  resolved_with:
    solver: kronecker
    refine: true
  refit:
    method: linearised
    reason: one Gauss-Newton step of the refinement from the full solution, robot corrections eliminated
      (--refit exact re-solves)
  held_out_rot_rms_deg: 0.022810891569459583
  held_out_trans_rms_mm: 0.34483578705358947
  fold_deviation:
    transform: base_T_cam
    rot_rms_deg: 0.007911907028866415
    rot_max_deg: 0.018341795446319923
    trans_rms_mm: 0.0778767221930549
    trans_max_mm: 0.15653550043454637
  outlier_z: 3.0
  flagged: []
  folds:
  - fold: 0
    held_out: [0]
    train_rot_rms_deg: 0.020428113176969943
    train_trans_rms_mm: 0.28798336625962084
  - fold: 1
    held_out: [1]
    train_rot_rms_deg: 0.021487965124090756
    train_trans_rms_mm: 0.303364741500834
  - fold: 2
    held_out: [2]
    train_rot_rms_deg: 0.021455289009856923
    train_trans_rms_mm: 0.29437234392260486
  - fold: 3
    held_out: [3]
    train_rot_rms_deg: 0.021885576960084925
    train_trans_rms_mm: 0.29676393453122035
  - fold: 4
    held_out: [4]
    train_rot_rms_deg: 0.01899949272626899
    train_trans_rms_mm: 0.2928798805136289
  - fold: 5
    held_out: [5]
    train_rot_rms_deg: 0.02178236996941814
    train_trans_rms_mm: 0.3003252633801489
  - fold: 6
    held_out: [6]
    train_rot_rms_deg: 0.021571967630333123
    train_trans_rms_mm: 0.290438201384383
  - fold: 7
    held_out: [7]
    train_rot_rms_deg: 0.021773063863892165
    train_trans_rms_mm: 0.3047843615854275
  - fold: 8
    held_out: [8]
    train_rot_rms_deg: 0.02090483669990066
    train_trans_rms_mm: 0.2871347900659926
  - fold: 9
    held_out: [9]
    train_rot_rms_deg: 0.020745331294599823
    train_trans_rms_mm: 0.282898254897216
  - fold: 10
    held_out: [10]
    train_rot_rms_deg: 0.021709403530110902
    train_trans_rms_mm: 0.2940353315392385
  - fold: 11
    held_out: [11]
    train_rot_rms_deg: 0.02152281439651786
    train_trans_rms_mm: 0.2956673344000585
  - fold: 12
    held_out: [12]
    train_rot_rms_deg: 0.020820759563273783
    train_trans_rms_mm: 0.290756747266294
  - fold: 13
    held_out: [13]
    train_rot_rms_deg: 0.02129920184911699
    train_trans_rms_mm: 0.29613200981933085
  - fold: 14
    held_out: [14]
    train_rot_rms_deg: 0.020231323351694284
    train_trans_rms_mm: 0.29539795135103003
convergence:
  order: the first n poses of a random order (seed 0); loop residuals over all 15 poses
  resolved_with:
    solver: kronecker
    refine: true
  refit:
    method: linearised
    reason: one Gauss-Newton step of the refinement from the full solution, robot corrections eliminated
      (--refit exact re-solves)
  rows:
  - n_poses: 3
    loop_rot_rms_deg: 0.02360953798438302
    loop_trans_rms_mm: 0.5931154102524546
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.21380638709093977
        trans_mm: 2.3308311577423995
        rot_tilt_deg: 0.004199953509311338
        rot_yaw_deg: -0.2137651317962462
        trans_horizontal_mm: 2.33014215363866
        trans_vertical_mm: -0.05666947801913347
      flange_T_target:
        rot_deg: 0.22346721248998222
        trans_mm: 0.3175096423008369
        rot_tilt_deg: 0.008414670070405859
        rot_yaw_deg: 0.22330872906199847
        trans_horizontal_mm: 0.3175096423008369
        trans_vertical_mm: -1.4320628016761816e-09
  - n_poses: 4
    loop_rot_rms_deg: 0.023597860403185553
    loop_trans_rms_mm: 0.3485273467329255
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.062197882239741376
        trans_mm: 0.45045926252431207
        rot_tilt_deg: 0.0036595976810428164
        rot_yaw_deg: 0.06209012724444184
        trans_horizontal_mm: 0.44925883399424166
        trans_vertical_mm: -0.03286407266425706
      flange_T_target:
        rot_deg: 0.052472436254407284
        trans_mm: 0.27934596764434816
        rot_tilt_deg: 0.007773023398081659
        rot_yaw_deg: -0.051893512868718204
        trans_horizontal_mm: 0.27934596764434816
        trans_vertical_mm: -1.0166104069675441e-09
  - n_poses: 5
    loop_rot_rms_deg: 0.02193357605256015
    loop_trans_rms_mm: 0.36431422078173326
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.0686943765416694
        trans_mm: 0.5994271706950549
        rot_tilt_deg: 0.0030954048474593865
        rot_yaw_deg: 0.06862460082525204
        trans_horizontal_mm: 0.5951859357803488
        trans_vertical_mm: -0.07118029795349923
      flange_T_target:
        rot_deg: 0.06586324660142141
        trans_mm: 0.18057540435562436
        rot_tilt_deg: 0.004927762022848038
        rot_yaw_deg: -0.06567864506051338
        trans_horizontal_mm: 0.18057540435562433
        trans_vertical_mm: -3.771566392529735e-10
  - n_poses: 6
    loop_rot_rms_deg: 0.022967281707457612
    loop_trans_rms_mm: 0.32209744968992665
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.009572571309472758
        trans_mm: 0.04582310015238289
        rot_tilt_deg: 0.0018952816666388762
        rot_yaw_deg: 0.009383071399434801
        trans_horizontal_mm: 0.04555121139267035
        trans_vertical_mm: -0.004984340300939749
      flange_T_target:
        rot_deg: 0.005116884100894637
        trans_mm: 0.16955920696597507
        rot_tilt_deg: 0.005114773314696581
        rot_yaw_deg: -0.00014695863795105037
        trans_horizontal_mm: 0.16955920696597507
        trans_vertical_mm: -2.3360480216894075e-10
  - n_poses: 7
    loop_rot_rms_deg: 0.022170286599668704
    loop_trans_rms_mm: 0.31731800398665316
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.0024760246595055676
        trans_mm: 0.06497263621245515
        rot_tilt_deg: 0.002160877417149558
        rot_yaw_deg: -0.0012088452765710242
        trans_horizontal_mm: 0.06331668608255829
        trans_vertical_mm: 0.014575346305278902
      flange_T_target:
        rot_deg: 0.0097020517561414
        trans_mm: 0.16143682740251447
        rot_tilt_deg: 0.005009724706051812
        rot_yaw_deg: 0.008308577898313716
        trans_horizontal_mm: 0.1614368274025144
        trans_vertical_mm: 5.079402176644265e-09
  - n_poses: 8
    loop_rot_rms_deg: 0.02189900863878452
    loop_trans_rms_mm: 0.3154766086286482
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.007918741757442529
        trans_mm: 0.20453478293532001
        rot_tilt_deg: 0.0046419500358377535
        rot_yaw_deg: -0.0064155101830026175
        trans_horizontal_mm: 0.20080378448076933
        trans_vertical_mm: 0.038888527467612066
      flange_T_target:
        rot_deg: 0.014183072495238976
        trans_mm: 0.20859738193119845
        rot_tilt_deg: 0.005755831688705294
        rot_yaw_deg: 0.012962636580494636
        trans_horizontal_mm: 0.20859738193119842
        trans_vertical_mm: 3.3424374379364963e-09
  - n_poses: 10
    loop_rot_rms_deg: 0.023331533872712504
    loop_trans_rms_mm: 0.3306345369607617
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.00505859467707435
        trans_mm: 0.14740526035195475
        rot_tilt_deg: 0.0039938620043114504
        rot_yaw_deg: -0.0031045847389568632
        trans_horizontal_mm: 0.14537104474232493
        trans_vertical_mm: 0.024404305561775974
      flange_T_target:
        rot_deg: 0.015043294785754903
        trans_mm: 0.25499258318806073
        rot_tilt_deg: 0.004949868358974071
        rot_yaw_deg: 0.014205615839007497
        trans_horizontal_mm: 0.2549925831880605
        trans_vertical_mm: 1.0003171901917796e-08
  - n_poses: 11
    loop_rot_rms_deg: 0.022486426068959904
    loop_trans_rms_mm: 0.3095331423530865
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.011133521824759613
        trans_mm: 0.21894355834590282
        rot_tilt_deg: 0.0019677348264299844
        rot_yaw_deg: -0.0109582538703441
        trans_horizontal_mm: 0.2189419372412808
        trans_vertical_mm: -0.0008425308307691282
      flange_T_target:
        rot_deg: 0.020159556088513737
        trans_mm: 0.1606726419886202
        rot_tilt_deg: 0.0029096336563463315
        rot_yaw_deg: 0.019948476978393286
        trans_horizontal_mm: 0.16067264198861972
        trans_vertical_mm: 1.233301655245711e-08
  - n_poses: 13
    loop_rot_rms_deg: 0.021405646454681505
    loop_trans_rms_mm: 0.29931258686968304
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.01358510049344096
        trans_mm: 0.24929936980620276
        rot_tilt_deg: 0.0024120118871633193
        rot_yaw_deg: -0.013369261539034541
        trans_horizontal_mm: 0.24703359299246452
        trans_vertical_mm: 0.033534753898056824
      flange_T_target:
        rot_deg: 0.01809852682562552
        trans_mm: 0.12437098337923021
        rot_tilt_deg: 0.002653221398585738
        rot_yaw_deg: 0.017902991077604773
        trans_horizontal_mm: 0.12437098337922844
        trans_vertical_mm: 2.0943004275242316e-08
  - n_poses: 15
    loop_rot_rms_deg: 0.021179561600303817
    loop_trans_rms_mm: 0.2959679774119409
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.021089069772072422
        trans_mm: 0.3109173909546868
        rot_tilt_deg: 0.002060056783135359
        rot_yaw_deg: -0.020988211690124024
        trans_horizontal_mm: 0.30581495597907704
        trans_vertical_mm: 0.056096672785332924
      flange_T_target:
        rot_deg: 0.02260753443250532
        trans_mm: 0.10893789393828465
        rot_tilt_deg: 0.0015132286146268038
        rot_yaw_deg: 0.022556833827170258
        trans_horizontal_mm: 0.10893789393828252
        trans_vertical_mm: 2.1525975446579082e-08
comparison:
- solver: kronecker
  refine: false
  vertical_correction: true
  status: ok
  loop_rot_rms_deg: 0.021189554926461105
  loop_trans_rms_mm: 0.30234893142598884
  reproj_rms_px: 0.24034567480124208
  repeat_positioning_mm: 0.2944696959278953
  error_vs_truth:
    base_T_cam:
      rot_deg: 0.008016620329774491
      trans_mm: 0.11747931852646516
      rot_tilt_deg: 0.0008644660288024841
      rot_yaw_deg: 0.007969874528377788
      trans_horizontal_mm: 0.10736512506938328
      trans_vertical_mm: 0.04768773637192636
    flange_T_target:
      rot_deg: 0.006420141070771873
      trans_mm: 0.18395948154988354
      rot_tilt_deg: 0.0004124752890458279
      rot_yaw_deg: -0.006406877203812387
      trans_horizontal_mm: 0.18395948154988354
      trans_vertical_mm: -6.245004513516506e-14
  raw_orthogonality: 0.0017735733934075143
- solver: kronecker
  refine: true
  vertical_correction: true
  status: ok
  loop_rot_rms_deg: 0.021179561612488344
  loop_trans_rms_mm: 0.29596797740357655
  reproj_rms_px: 0.23797941287586355
  repeat_positioning_mm: 0.2883302237704959
  error_vs_truth:
    base_T_cam:
      rot_deg: 0.021090653793459414
      trans_mm: 0.31091745440698015
      rot_tilt_deg: 0.0020600544029126524
      rot_yaw_deg: -0.02098980355649532
      trans_horizontal_mm: 0.3058281344288384
      trans_vertical_mm: 0.05602513406224863
    flange_T_target:
      rot_deg: 0.022609125808493828
      trans_mm: 0.10893748326834815
      rot_tilt_deg: 0.0015132269451563368
      rot_yaw_deg: 0.022558428891805562
      trans_horizontal_mm: 0.10893746003101984
      trans_vertical_mm: 7.115357748138651e-05
  raw_orthogonality: 0.0017735733934075143
- solver: kronecker
  refine: false
  vertical_correction: false
  status: refused
  message: 'poses.yaml: 4-DOF robot (all rotations about base z, spread 0.00 deg): the camera height is
    unobservable from motion; give --target-height-mm (height of the board origin above the TCP along
    base z)'
- solver: tsai
  refine: false
  status: refused
  message: 'poses.yaml: solver ''tsai'' is not defined for a 4-DOF robot (all rotations about base z,
    spread 0.00 deg): the camera height is unobservable from motion; use --solver kronecker with --target-height-mm'
- solver: park
  refine: false
  status: refused
  message: 'poses.yaml: solver ''park'' is not defined for a 4-DOF robot (all rotations about base z,
    spread 0.00 deg): the camera height is unobservable from motion; use --solver kronecker with --target-height-mm'
- solver: horaud
  refine: false
  status: refused
  message: 'poses.yaml: solver ''horaud'' is not defined for a 4-DOF robot (all rotations about base z,
    spread 0.00 deg): the camera height is unobservable from motion; use --solver kronecker with --target-height-mm'
- solver: andreff
  refine: false
  status: refused
  message: 'poses.yaml: solver ''andreff'' is not defined for a 4-DOF robot (all rotations about base
    z, spread 0.00 deg): the camera height is unobservable from motion; use --solver kronecker with --target-height-mm'
- solver: daniilidis
  refine: false
  status: refused
  message: 'poses.yaml: solver ''daniilidis'' is not defined for a 4-DOF robot (all rotations about base
    z, spread 0.00 deg): the camera height is unobservable from motion; use --solver kronecker with --target-height-mm'
- solver: shah
  refine: false
  status: refused
  message: 'poses.yaml: solver ''shah'' is not defined for a 4-DOF robot (all rotations about base z,
    spread 0.00 deg): the camera height is unobservable from motion; use --solver kronecker with --target-height-mm'
- solver: li
  refine: false
  status: refused
  message: 'poses.yaml: solver ''li'' is not defined for a 4-DOF robot (all rotations about base z, spread
    0.00 deg): the camera height is unobservable from motion; use --solver kronecker with --target-height-mm'
- solver: sylvester
  refine: false
  status: refused
  message: 'poses.yaml: solver ''sylvester'' is not defined for a 4-DOF robot (all rotations about base
    z, spread 0.00 deg): the camera height is unobservable from motion; use --solver kronecker with --target-height-mm'
plots: [report_summary.png]
provenance:
  tool: handeye 0.1.0
  command: handeye evaluate calibration.yaml poses.yaml --output report.yaml --ground-truth session.ground_truth.yaml
    --solvers all
  parameters:
    ground-truth: session.ground_truth.yaml
    configuration: null
    cv: auto
    refit: linearised
    solvers: all
    markdown: null
    plots: null
    no-markdown: false
    no-plots: false
    all-plots: false
    poses-curve: true
    length-unit: null
    camera-length-unit: null
    robot-poses: null
    camera-poses-are: null
    crlb: false
    timing: false
    seed: 0
  inputs:
    calibration.yaml: sha256:4364a968713017d8276c6f305dc9069b9b267c1df055fa5c5ccc302f929ec208
    poses.yaml: sha256:deb17055f4d0dbe678cdfb567c1f029ced47a8cd081373f7a327c73737cbda6c
    session.ground_truth.yaml: sha256:c5a162417ee0b018f36c6e7e2b7d43faef0e8c5eb21a41540135f8d004124d18
