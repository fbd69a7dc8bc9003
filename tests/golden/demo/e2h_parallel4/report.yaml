schema: handeye/report/1
calibration: calibration.yaml
poses: poses.yaml
ground_truth: session.ground_truth.yaml
metrics:
  configuration: eye_to_hand
  dof: 4
  solver: kronecker+refine
  n_poses: 15
  loop_rot_rms_deg: 0.021179561727830504
  loop_rot_max_deg: 0.039533165954074904
  loop_trans_rms_mm: 0.2959680229377598
  loop_trans_max_mm: 0.41897794274864936
  reproj_rms_px: 0.23797981656978548
  reproj_max_px: 0.5367025462269606
  reproj_rms_px_by_camera:
    cam0: 0.31483359580751585
    cam1: 0.11894785891342155
  n_corners: 1260
  repeat_positioning:
    point: board centre (mean of the board points)
    point_in_target_m: [0.09999999999999998, 0.08749999999999998, 0.0]
    frame: flange
    rms_mm: 0.2883302160205938
    max_mm: 0.3752063678550434
  raw_orthogonality: 0.0017735733934075143
  error_vs_truth:
    source: ground truth
    base_T_cam:
      rot_deg: 0.02109400473954123
      trans_mm: 0.31094105389823007
      rot_tilt_deg: 0.002060131526834992
      rot_yaw_deg: -0.0209931630320845
      trans_horizontal_mm: 0.3058559449398113
      trans_vertical_mm: 0.0560042850531739
    flange_T_target:
      rot_deg: 0.022612501165549317
      trans_mm: 0.1089369448078171
      rot_tilt_deg: 0.0015132131080398251
      rot_yaw_deg: 0.022561812761409485
      trans_horizontal_mm: 0.10893690484103698
      trans_vertical_mm: 9.331514476407232e-05
per_pose:
- index: 0
  source:
    topic: /cam0/image/compressed
    stamp_ns: 299127130
  rot_deg: 0.028666201311734828
  trans_mm: 0.35194527276208776
  reproj_rms_px: 0.36947379309511674
  repeat_mm: 0.35865351017999497
  held_out_rot_deg: 0.030818451410926973
  held_out_trans_mm: 0.4276432447297296
  held_out_reproj_rms_px: 0.45119370639555867
  held_out_z: 1.3557932152102832
- index: 1
  source:
    topic: /cam0/image/compressed
    stamp_ns: 1897660396
  rot_deg: 0.01564001760320517
  trans_mm: 0.15814484112371852
  reproj_rms_px: 0.10601462215624402
  repeat_mm: 0.14962542290630118
  held_out_rot_deg: 0.01700885840086129
  held_out_trans_mm: 0.1725450013131911
  held_out_reproj_rms_px: 0.11336690790485654
  held_out_z: -0.07853490093581326
- index: 2
  source:
    topic: /cam0/image/compressed
    stamp_ns: 3503478736
  rot_deg: 0.01606269877632923
  trans_mm: 0.30121413044349
  reproj_rms_px: 0.30578256873134796
  repeat_mm: 0.32327865000949224
  held_out_rot_deg: 0.017852830738654575
  held_out_trans_mm: 0.3334800412426513
  held_out_reproj_rms_px: 0.3456038558843685
  held_out_z: 0.0
- index: 3
  source:
    topic: /cam0/image/compressed
    stamp_ns: 5099008179
  rot_deg: 0.004547518427176804
  trans_mm: 0.2727542400379015
  reproj_rms_px: 0.2865518852200916
  repeat_mm: 0.2756152305088006
  held_out_rot_deg: 0.00497496675504829
  held_out_trans_mm: 0.303653325393758
  held_out_reproj_rms_px: 0.3166181637182202
  held_out_z: -0.5098969888852711
- index: 4
  source:
    topic: /cam0/image/compressed
    stamp_ns: 6700657939
  rot_deg: 0.039533165954074904
  trans_mm: 0.3010026043951635
  reproj_rms_px: 0.23697356178206005
  repeat_mm: 0.2713309055293018
  held_out_rot_deg: 0.04235055505083129
  held_out_trans_mm: 0.36331211854161816
  held_out_reproj_rms_px: 0.30542905319134017
  held_out_z: 1.5492930671671825
- index: 5
  source:
    topic: /cam0/image/compressed
    stamp_ns: 8299482855
  rot_deg: 0.008439690655437843
  trans_mm: 0.2056621775747446
  reproj_rms_px: 0.2254951995439755
  repeat_mm: 0.21287574904847473
  held_out_rot_deg: 0.009893440731237622
  held_out_trans_mm: 0.23502813824668983
  held_out_reproj_rms_px: 0.2594196832476467
  held_out_z: -0.951890944745449
- index: 6
  source:
    topic: /cam0/image/compressed
    stamp_ns: 9903166946
  rot_deg: 0.014055866754393864
  trans_mm: 0.3132702750779169
  reproj_rms_px: 0.24380373185850882
  repeat_mm: 0.2930198501341089
  held_out_rot_deg: 0.015359685058933419
  held_out_trans_mm: 0.45420456273465554
  held_out_reproj_rms_px: 0.39883277963074476
  held_out_z: 1.6151316671915201
- index: 7
  source:
    topic: /cam0/image/compressed
    stamp_ns: 11502640722
  rot_deg: 0.00924584019598745
  trans_mm: 0.10525868175789473
  reproj_rms_px: 0.10094079806800393
  repeat_mm: 0.09026380017446958
  held_out_rot_deg: 0.009914855247852716
  held_out_trans_mm: 0.12179601444337
  held_out_reproj_rms_px: 0.116759224068264
  held_out_z: -0.9478195210699383
- index: 8
  source:
    topic: /cam0/image/compressed
    stamp_ns: 13101266705
  rot_deg: 0.023863050096038316
  trans_mm: 0.38203564144126473
  reproj_rms_px: 0.18244951815167965
  repeat_mm: 0.3597554824057085
  held_out_rot_deg: 0.02556680108537936
  held_out_trans_mm: 0.41671943480131673
  held_out_reproj_rms_px: 0.20101754839898797
  held_out_z: 1.2409512640010674
- index: 9
  source:
    topic: /cam0/image/compressed
    stamp_ns: 14695592980
  rot_deg: 0.02561877543362014
  trans_mm: 0.41897794274864936
  reproj_rms_px: 0.16073130840050148
  repeat_mm: 0.3752063678550434
  held_out_rot_deg: 0.027440933353336985
  held_out_trans_mm: 0.4596360057151382
  held_out_reproj_rms_px: 0.18295829756642012
  held_out_z: 1.8064446711523277
- index: 10
  source:
    topic: /cam0/image/compressed
    stamp_ns: 16300104058
  rot_deg: 0.011035054901019116
  trans_mm: 0.2919869430034351
  reproj_rms_px: 0.3227696928719452
  repeat_mm: 0.316502538707888
  held_out_rot_deg: 0.011839593506797563
  held_out_trans_mm: 0.35688792350776927
  held_out_reproj_rms_px: 0.3883161952333079
  held_out_z: 0.3455711148791042
- index: 11
  source:
    topic: /cam0/image/compressed
    stamp_ns: 17901367372
  rot_deg: 0.014851421412524726
  trans_mm: 0.2802969316885136
  reproj_rms_px: 0.10654532392298874
  repeat_mm: 0.2874797617513009
  held_out_rot_deg: 0.016366681669162685
  held_out_trans_mm: 0.31367023655847537
  held_out_reproj_rms_px: 0.12347083830803447
  held_out_z: -0.14159461830897346
- index: 12
  source:
    topic: /cam0/image/compressed
    stamp_ns: 19502007923
  rot_deg: 0.024803185747773633
  trans_mm: 0.3468529071691052
  reproj_rms_px: 0.09692832178290788
  repeat_mm: 0.2991568500448203
  held_out_rot_deg: 0.02660581308969616
  held_out_trans_mm: 0.3768582788376801
  held_out_reproj_rms_px: 0.10776991060859496
  held_out_z: 0.6744907594765952
- index: 13
  source:
    topic: /cam0/image/compressed
    stamp_ns: 21098764186
  rot_deg: 0.01875629411229728
  trans_mm: 0.27611445634959747
  reproj_rms_px: 0.29431147707447786
  repeat_mm: 0.2946266686669568
  held_out_rot_deg: 0.020099767393648982
  held_out_trans_mm: 0.32182675211980044
  held_out_reproj_rms_px: 0.33841552192667773
  held_out_z: 0.19786818697481331
- index: 14
  source:
    topic: /cam0/image/compressed
    stamp_ns: 22703644023
  rot_deg: 0.030517256748878712
  trans_mm: 0.27563778055124677
  reproj_rms_px: 0.2807991914430115
  repeat_mm: 0.27065666776581077
  held_out_rot_deg: 0.032714590064231115
  held_out_trans_mm: 0.32088575422483534
  held_out_reproj_rms_px: 0.32871319206629307
  held_out_z: 1.0446216190489024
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
  held_out_rot_rms_deg: 0.0228108903234069
  held_out_trans_rms_mm: 0.34483575004856576
  fold_deviation:
    transform: base_T_cam
    rot_rms_deg: 0.00791191420569735
    rot_max_deg: 0.01833856878811917
    trans_rms_mm: 0.07787710496180135
    trans_max_mm: 0.1565068089797706
  outlier_z: 3.0
  flagged: []
  folds:
  - fold: 0
    held_out: [0]
    train_rot_rms_deg: 0.020428113451526782
    train_trans_rms_mm: 0.2879833501933262
  - fold: 1
    held_out: [1]
    train_rot_rms_deg: 0.021487964884888154
    train_trans_rms_mm: 0.3033647449040869
  - fold: 2
    held_out: [2]
    train_rot_rms_deg: 0.021455288836740367
    train_trans_rms_mm: 0.29437237295760005
  - fold: 3
    held_out: [3]
    train_rot_rms_deg: 0.021885577011968717
    train_trans_rms_mm: 0.2967639335718973
  - fold: 4
    held_out: [4]
    train_rot_rms_deg: 0.018999492924707165
    train_trans_rms_mm: 0.29287990552984167
  - fold: 5
    held_out: [5]
    train_rot_rms_deg: 0.021782369821214193
    train_trans_rms_mm: 0.30032527127096903
  - fold: 6
    held_out: [6]
    train_rot_rms_deg: 0.021571967704082193
    train_trans_rms_mm: 0.29043819443932567
  - fold: 7
    held_out: [7]
    train_rot_rms_deg: 0.021773063731829457
    train_trans_rms_mm: 0.3047843631757219
  - fold: 8
    held_out: [8]
    train_rot_rms_deg: 0.02090483664973497
    train_trans_rms_mm: 0.2871347940440333
  - fold: 9
    held_out: [9]
    train_rot_rms_deg: 0.02074533119691686
    train_trans_rms_mm: 0.2828982514586061
  - fold: 10
    held_out: [10]
    train_rot_rms_deg: 0.02170940353863595
    train_trans_rms_mm: 0.29403533626801265
  - fold: 11
    held_out: [11]
    train_rot_rms_deg: 0.02152281415844258
    train_trans_rms_mm: 0.29566733370915416
  - fold: 12
    held_out: [12]
    train_rot_rms_deg: 0.020820759394399597
    train_trans_rms_mm: 0.2907567565607738
  - fold: 13
    held_out: [13]
    train_rot_rms_deg: 0.02129920195504091
    train_trans_rms_mm: 0.29613201317333626
  - fold: 14
    held_out: [14]
    train_rot_rms_deg: 0.020231323324999967
    train_trans_rms_mm: 0.2953979546926318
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
    loop_rot_rms_deg: 0.023609511923289448
    loop_trans_rms_mm: 0.5931116671225253
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.21380429281368707
        trans_mm: 2.3308120496821534
        rot_tilt_deg: 0.00419981407983924
        rot_yaw_deg: -0.2137630398542139
        trans_horizontal_mm: 2.330123053271085
        trans_vertical_mm: -0.05666892938957502
      flange_T_target:
        rot_deg: 0.2234650993412836
        trans_mm: 0.31750727401107726
        rot_tilt_deg: 0.008414590796610708
        rot_yaw_deg: 0.22330661740075614
        trans_horizontal_mm: 0.31750727401107703
        trans_vertical_mm: -1.1061027094250164e-08
  - n_poses: 4
    loop_rot_rms_deg: 0.023597837414007748
    loop_trans_rms_mm: 0.34852762704520174
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.0621982064838777
        trans_mm: 0.45046050924664965
        rot_tilt_deg: 0.0036593914860266045
        rot_yaw_deg: 0.0620904642040329
        trans_horizontal_mm: 0.4492600198201421
        trans_vertical_mm: -0.03286495066109896
      flange_T_target:
        rot_deg: 0.052472768604877006
        trans_mm: 0.2793461277959549
        rot_tilt_deg: 0.007772860097205046
        rot_yaw_deg: -0.05189387338695768
        trans_horizontal_mm: 0.2793461277959547
        trans_vertical_mm: -9.364689579349772e-09
  - n_poses: 5
    loop_rot_rms_deg: 0.021933567712117144
    loop_trans_rms_mm: 0.364314259782667
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.06869444938526131
        trans_mm: 0.5994271941800676
        rot_tilt_deg: 0.0030953677886125554
        rot_yaw_deg: 0.06862467541447542
        trans_horizontal_mm: 0.5951859730080461
        trans_vertical_mm: -0.07118018444099428
      flange_T_target:
        rot_deg: 0.06586332447570369
        trans_mm: 0.18057597540301215
        rot_tilt_deg: 0.004927733772236356
        rot_yaw_deg: -0.06567872527326278
        trans_horizontal_mm: 0.18057597540301187
        trans_vertical_mm: -9.495917940860465e-09
  - n_poses: 6
    loop_rot_rms_deg: 0.022967287152157793
    loop_trans_rms_mm: 0.32209737843851066
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.009572672555345284
        trans_mm: 0.045825832627110666
        rot_tilt_deg: 0.0018952885106476452
        rot_yaw_deg: 0.00938317330763824
        trans_horizontal_mm: 0.04555361615336896
        trans_vertical_mm: -0.004987483465584974
      flange_T_target:
        rot_deg: 0.005116688031909718
        trans_mm: 0.16955887576176434
        rot_tilt_deg: 0.005114574357856162
        rot_yaw_deg: -0.00014705629487243415
        trans_horizontal_mm: 0.16955887576176415
        trans_vertical_mm: -8.120511207909686e-09
  - n_poses: 7
    loop_rot_rms_deg: 0.022170284516549257
    loop_trans_rms_mm: 0.31731786892363034
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.002475819852635222
        trans_mm: 0.06497233895640914
        rot_tilt_deg: 0.0021606635650716437
        rot_yaw_deg: -0.0012088080498832549
        trans_horizontal_mm: 0.06331701079189893
        trans_vertical_mm: 0.014572610399138375
      flange_T_target:
        rot_deg: 0.009701902806322283
        trans_mm: 0.161436405844195
        rot_tilt_deg: 0.005009487074356273
        rot_yaw_deg: 0.008308547247206472
        trans_horizontal_mm: 0.16143640584419477
        trans_vertical_mm: -8.433968801124792e-09
  - n_poses: 8
    loop_rot_rms_deg: 0.021899004148245412
    loop_trans_rms_mm: 0.31547653375671336
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.007918602016967305
        trans_mm: 0.20453364187381975
        rot_tilt_deg: 0.0046418437480655
        rot_yaw_deg: -0.0064154146042302174
        trans_horizontal_mm: 0.20080304609677943
        trans_vertical_mm: 0.03888633868626146
      flange_T_target:
        rot_deg: 0.014182939834087
        trans_mm: 0.2085966443194244
        rot_tilt_deg: 0.005755718212483904
        rot_yaw_deg: 0.012962541816224124
        trans_horizontal_mm: 0.20859664431942426
        trans_vertical_mm: -8.095128734009194e-09
  - n_poses: 10
    loop_rot_rms_deg: 0.023331528055418365
    loop_trans_rms_mm: 0.33063451133584615
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.005058455005314409
        trans_mm: 0.1474050735283883
        rot_tilt_deg: 0.003993744658952636
        rot_yaw_deg: -0.003104508116239476
        trans_horizontal_mm: 0.14537119920584188
        trans_vertical_mm: 0.024402256931788102
      flange_T_target:
        rot_deg: 0.015043186582657657
        trans_mm: 0.25499208451020755
        rot_tilt_deg: 0.004949765316916057
        rot_yaw_deg: 0.014205537159641676
        trans_horizontal_mm: 0.25499208451020733
        trans_vertical_mm: -1.0286382856605769e-08
  - n_poses: 11
    loop_rot_rms_deg: 0.022486426049778904
    loop_trans_rms_mm: 0.3095331547706805
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.011133475884697375
        trans_mm: 0.218942827601177
        rot_tilt_deg: 0.001967642179724991
        rot_yaw_deg: -0.010958223831430022
        trans_horizontal_mm: 0.21894120290427174
        trans_vertical_mm: -0.0008434624053366147
      flange_T_target:
        rot_deg: 0.020159515142884284
        trans_mm: 0.16067259816073537
        rot_tilt_deg: 0.0029095454463581344
        rot_yaw_deg: 0.019948448465407564
        trans_horizontal_mm: 0.16067259816073481
        trans_vertical_mm: -1.3509422747137734e-08
  - n_poses: 13
    loop_rot_rms_deg: 0.0214056472880082
    loop_trans_rms_mm: 0.2993125847587625
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.0135851737621363
        trans_mm: 0.24929965803738563
        rot_tilt_deg: 0.0024119848011473787
        rot_yaw_deg: -0.01336934087728407
        trans_horizontal_mm: 0.2470339074401536
        trans_vertical_mm: 0.03353458024796252
      flange_T_target:
        rot_deg: 0.018098606737013516
        trans_mm: 0.12437065241048662
        rot_tilt_deg: 0.0026531927094766285
        rot_yaw_deg: 0.01790307611347451
        trans_horizontal_mm: 0.1243706524104862
        trans_vertical_mm: -1.0313333520528545e-08
  - n_poses: 15
    loop_rot_rms_deg: 0.021179561564272854
    loop_trans_rms_mm: 0.29596797871703995
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.021089173864351017
        trans_mm: 0.3109177331034401
        rot_tilt_deg: 0.0020600296623738564
        rot_yaw_deg: -0.02098831894455999
        trans_horizontal_mm: 0.30581529789513023
        trans_vertical_mm: 0.056096705175034955
      flange_T_target:
        rot_deg: 0.02260764830145434
        trans_mm: 0.1089373696661242
        rot_tilt_deg: 0.0015132150412185503
        rot_yaw_deg: 0.022556948862616978
        trans_horizontal_mm: 0.10893736966612408
        trans_vertical_mm: -4.9842560634338895e-09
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
  loop_rot_rms_deg: 0.021179561727830504
  loop_trans_rms_mm: 0.2959680229377598
  reproj_rms_px: 0.23797981656978548
  repeat_positioning_mm: 0.2883302160205938
  error_vs_truth:
    base_T_cam:
      rot_deg: 0.02109400473954123
      trans_mm: 0.31094105389823007
      rot_tilt_deg: 0.002060131526834992
      rot_yaw_deg: -0.0209931630320845
      trans_horizontal_mm: 0.3058559449398113
      trans_vertical_mm: 0.0560042850531739
    flange_T_target:
      rot_deg: 0.022612501165549317
      trans_mm: 0.1089369448078171
      rot_tilt_deg: 0.0015132131080398251
      rot_yaw_deg: 0.022561812761409485
      trans_horizontal_mm: 0.10893690484103698
      trans_vertical_mm: 9.331514476407232e-05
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
    calibration.yaml: sha256:ef928a4e18fd5f8afcc027697415e7fcd2cb04c6aabfdddafe981a0b2f3f0b90
    poses.yaml: sha256:deb17055f4d0dbe678cdfb567c1f029ced47a8cd081373f7a327c73737cbda6c
    session.ground_truth.yaml: sha256:c5a162417ee0b018f36c6e7e2b7d43faef0e8c5eb21a41540135f8d004124d18
