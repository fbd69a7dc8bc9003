schema: handeye/report/1
calibration: calibration.yaml
poses: poses.yaml
ground_truth: session.ground_truth.yaml
metrics:
  configuration: eye_to_hand
  dof: 4
  solver: kronecker+refine
  n_poses: 15
  loop_rot_rms_deg: 0.021179561443877618
  loop_rot_max_deg: 0.0395331585588177
  loop_trans_rms_mm: 0.2959680049853124
  loop_trans_max_mm: 0.41898148881963176
  reproj_rms_px: 0.23797940725771838
  reproj_max_px: 0.5366978476698399
  reproj_rms_px_by_camera:
    cam0: 0.3148330716361751
    cam1: 0.11894760847365127
  n_corners: 1260
  repeat_positioning:
    point: board centre (mean of the board points)
    point_in_target_m: [0.09999999999999998, 0.08749999999999998, 0.0]
    frame: flange
    rms_mm: 0.2883302356582737
    max_mm: 0.37520996156740793
  raw_orthogonality: 0.00177357377953404
  error_vs_truth:
    source: ground truth
    base_T_cam:
      rot_deg: 0.021090244016779152
      trans_mm: 0.31092950668131125
      rot_tilt_deg: 0.0020601311538206903
      rot_yaw_deg: -0.020989384277864325
      trans_horizontal_mm: 0.3058239490916311
      trans_vertical_mm: 0.05611479561651311
    flange_T_target:
      rot_deg: 0.022608738723840394
      trans_mm: 0.10893654289581081
      rot_tilt_deg: 0.001513217960305979
      rot_yaw_deg: 0.022558041539938685
      trans_horizontal_mm: 0.1089365416435183
      trans_vertical_mm: -1.6517894274592493e-05
per_pose:
- index: 0
  source:
    topic: /cam0/image/compressed
    stamp_ns: 299127130
  rot_deg: 0.028666213170275817
  trans_mm: 0.351941665466654
  reproj_rms_px: 0.36946987096055617
  repeat_mm: 0.35865056881950025
  held_out_rot_deg: 0.03081845154961491
  held_out_trans_mm: 0.42764324960941247
  held_out_reproj_rms_px: 0.4511937123074861
  held_out_z: 1.3557931044333122
- index: 1
  source:
    topic: /cam0/image/compressed
    stamp_ns: 1897660396
  rot_deg: 0.01564002953185964
  trans_mm: 0.15814575018396798
  reproj_rms_px: 0.10601382924440546
  repeat_mm: 0.14962569698778422
  held_out_rot_deg: 0.017008858560278502
  held_out_trans_mm: 0.17254499876372525
  held_out_reproj_rms_px: 0.11336690865836252
  held_out_z: -0.07853488398167728
- index: 2
  source:
    topic: /cam0/image/compressed
    stamp_ns: 3503478736
  rot_deg: 0.016062687566239436
  trans_mm: 0.30121324983189646
  reproj_rms_px: 0.30578344697952464
  repeat_mm: 0.32327788148782965
  held_out_rot_deg: 0.017852830756794672
  held_out_trans_mm: 0.3334800365614278
  held_out_reproj_rms_px: 0.3456038555123677
  held_out_z: 0.0
- index: 3
  source:
    topic: /cam0/image/compressed
    stamp_ns: 5099008179
  rot_deg: 0.004547521252605169
  trans_mm: 0.27275576220777026
  reproj_rms_px: 0.2865531920755282
  repeat_mm: 0.27561683021160416
  held_out_rot_deg: 0.004974960613502376
  held_out_trans_mm: 0.3036533172031537
  held_out_reproj_rms_px: 0.3166181600377566
  held_out_z: -0.5098969578634079
- index: 4
  source:
    topic: /cam0/image/compressed
    stamp_ns: 6700657939
  rot_deg: 0.0395331585588177
  trans_mm: 0.3010112583716197
  reproj_rms_px: 0.236985093396964
  repeat_mm: 0.2713390213647624
  held_out_rot_deg: 0.0423505555582394
  held_out_trans_mm: 0.3633121158209798
  held_out_reproj_rms_px: 0.305429049615531
  held_out_z: 1.5492930373698162
- index: 5
  source:
    topic: /cam0/image/compressed
    stamp_ns: 8299482855
  rot_deg: 0.008439691144984147
  trans_mm: 0.20566373769089683
  reproj_rms_px: 0.2254976727253645
  repeat_mm: 0.21287735040194689
  held_out_rot_deg: 0.009893441316318962
  held_out_trans_mm: 0.23502813794943647
  held_out_reproj_rms_px: 0.25941968356112705
  held_out_z: -0.9518908165175455
- index: 6
  source:
    topic: /cam0/image/compressed
    stamp_ns: 9903166946
  rot_deg: 0.014055872237143227
  trans_mm: 0.3132701602566844
  reproj_rms_px: 0.24379631214002945
  repeat_mm: 0.293020263930237
  held_out_rot_deg: 0.015359685362994618
  held_out_trans_mm: 0.4542045576756899
  held_out_reproj_rms_px: 0.398832777708126
  held_out_z: 1.6151314016324136
- index: 7
  source:
    topic: /cam0/image/compressed
    stamp_ns: 11502640722
  rot_deg: 0.009245845416147569
  trans_mm: 0.10526499848899078
  reproj_rms_px: 0.10094759925387804
  repeat_mm: 0.09027104899705826
  held_out_rot_deg: 0.009914855277806197
  held_out_trans_mm: 0.1217960133990257
  held_out_reproj_rms_px: 0.1167592241178128
  held_out_z: -0.9478194817974084
- index: 8
  source:
    topic: /cam0/image/compressed
    stamp_ns: 13101266705
  rot_deg: 0.023863052482988385
  trans_mm: 0.38203843198057513
  reproj_rms_px: 0.1824523557829992
  repeat_mm: 0.35975861553537225
  held_out_rot_deg: 0.025566797156836168
  held_out_trans_mm: 0.41671941943461327
  held_out_reproj_rms_px: 0.20101754793860038
  held_out_z: 1.2409508981281945
- index: 9
  source:
    topic: /cam0/image/compressed
    stamp_ns: 14695592980
  rot_deg: 0.02561878219932211
  trans_mm: 0.41898148881963176
  reproj_rms_px: 0.1607350077708628
  repeat_mm: 0.37520996156740793
  held_out_rot_deg: 0.02744093332090533
  held_out_trans_mm: 0.4596360086209786
  held_out_reproj_rms_px: 0.18295829454247042
  held_out_z: 1.8064444527510584
- index: 10
  source:
    topic: /cam0/image/compressed
    stamp_ns: 16300104058
  rot_deg: 0.01103504710555058
  trans_mm: 0.2919788637027009
  reproj_rms_px: 0.3227621068694784
  repeat_mm: 0.31649454617795514
  held_out_rot_deg: 0.01183959254191626
  held_out_trans_mm: 0.3568879425511775
  held_out_reproj_rms_px: 0.3883161927257216
  held_out_z: 0.3455714178718743
- index: 11
  source:
    topic: /cam0/image/compressed
    stamp_ns: 17901367372
  rot_deg: 0.014851416149954284
  trans_mm: 0.2802955186157705
  reproj_rms_px: 0.10654365474308788
  repeat_mm: 0.2874781675332401
  held_out_rot_deg: 0.016366681859819324
  held_out_trans_mm: 0.3136702413238136
  held_out_reproj_rms_px: 0.12347084029497805
  held_out_z: -0.14159459449381118
- index: 12
  source:
    topic: /cam0/image/compressed
    stamp_ns: 19502007923
  rot_deg: 0.024803179331099157
  trans_mm: 0.34685090971944216
  reproj_rms_px: 0.09692611009063529
  repeat_mm: 0.29915455588293755
  held_out_rot_deg: 0.02660581348479925
  held_out_trans_mm: 0.37685828165220014
  held_out_reproj_rms_px: 0.10776991212768594
  held_out_z: 0.6744907594765952
- index: 13
  source:
    topic: /cam0/image/compressed
    stamp_ns: 21098764186
  rot_deg: 0.01875629707878728
  trans_mm: 0.2761094666452596
  reproj_rms_px: 0.294306731608259
  repeat_mm: 0.29462237261620583
  held_out_rot_deg: 0.02009976732998559
  held_out_trans_mm: 0.32182675156047214
  held_out_reproj_rms_px: 0.3384155218127502
  held_out_z: 0.1978681723273329
- index: 14
  source:
    topic: /cam0/image/compressed
    stamp_ns: 22703644023
  rot_deg: 0.03051724858310831
  trans_mm: 0.27563638479968405
  reproj_rms_px: 0.2808005659964609
  repeat_mm: 0.2706568606758635
  held_out_rot_deg: 0.03271459035739203
  held_out_trans_mm: 0.3208857550737825
  held_out_reproj_rms_px: 0.3287131920454567
  held_out_z: 1.0446215962680658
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
  held_out_rot_rms_deg: 0.022810890084309792
  held_out_trans_rms_mm: 0.34483574975694414
  fold_deviation:
    transform: base_T_cam
    rot_rms_deg: 0.007911907743692645
    rot_max_deg: 0.01834234942653175
    trans_rms_mm: 0.07787663889905821
    trans_max_mm: 0.15653924216310336
  outlier_z: 3.0
  flagged: []
  folds:
  - fold: 0
    held_out: [0]
    train_rot_rms_deg: 0.020428113151461105
    train_trans_rms_mm: 0.2879833497519058
  - fold: 1
    held_out: [1]
    train_rot_rms_deg: 0.02148796462310769
    train_trans_rms_mm: 0.30336474466814534
  - fold: 2
    held_out: [2]
    train_rot_rms_deg: 0.02145528858628827
    train_trans_rms_mm: 0.2943723728376362
  - fold: 3
    held_out: [3]
    train_rot_rms_deg: 0.02188557685543791
    train_trans_rms_mm: 0.29676393320817046
  - fold: 4
    held_out: [4]
    train_rot_rms_deg: 0.01899949255274209
    train_trans_rms_mm: 0.29287990485880944
  - fold: 5
    held_out: [5]
    train_rot_rms_deg: 0.02178236956268305
    train_trans_rms_mm: 0.30032527085737337
  - fold: 6
    held_out: [6]
    train_rot_rms_deg: 0.021571967435978577
    train_trans_rms_mm: 0.29043819371433005
  - fold: 7
    held_out: [7]
    train_rot_rms_deg: 0.021773063481260176
    train_trans_rms_mm: 0.30478436273016496
  - fold: 8
    held_out: [8]
    train_rot_rms_deg: 0.020904836746543008
    train_trans_rms_mm: 0.2871347955453182
  - fold: 9
    held_out: [9]
    train_rot_rms_deg: 0.02074533094682881
    train_trans_rms_mm: 0.2828982510851585
  - fold: 10
    held_out: [10]
    train_rot_rms_deg: 0.021709403323175336
    train_trans_rms_mm: 0.29403533453181335
  - fold: 11
    held_out: [11]
    train_rot_rms_deg: 0.021522813884446088
    train_trans_rms_mm: 0.29566733305279763
  - fold: 12
    held_out: [12]
    train_rot_rms_deg: 0.020820759096566412
    train_trans_rms_mm: 0.29075675565275894
  - fold: 13
    held_out: [13]
    train_rot_rms_deg: 0.02129920171284895
    train_trans_rms_mm: 0.296132012832239
  - fold: 14
    held_out: [14]
    train_rot_rms_deg: 0.020231323026784685
    train_trans_rms_mm: 0.29539795412179903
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
    loop_rot_rms_deg: 0.023609511724219986
    loop_trans_rms_mm: 0.593111622313052
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.21380428260752507
        trans_mm: 2.33081193862161
        rot_tilt_deg: 0.0041998141089527605
        rot_yaw_deg: -0.21376302964552393
        trans_horizontal_mm: 2.33012294220142
        trans_vertical_mm: -0.0566689284142996
      flange_T_target:
        rot_deg: 0.2234650890426107
        trans_mm: 0.3175072498535255
        rot_tilt_deg: 0.008414590816079218
        rot_yaw_deg: 0.22330660709402875
        trans_horizontal_mm: 0.31750724985352535
        trans_vertical_mm: -1.1336313832099876e-08
  - n_poses: 4
    loop_rot_rms_deg: 0.02359783718426825
    loop_trans_rms_mm: 0.3485276357942396
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.062198205439123876
        trans_mm: 0.45046051877047055
        rot_tilt_deg: 0.003659391487236293
        rot_yaw_deg: 0.0620904631574014
        trans_horizontal_mm: 0.44926002963708406
        trans_vertical_mm: -0.03286494700205367
      flange_T_target:
        rot_deg: 0.052472767671085906
        trans_mm: 0.27934612761861227
        rot_tilt_deg: 0.00777286012626081
        rot_yaw_deg: -0.051893872438389055
        trans_horizontal_mm: 0.27934612761861194
        trans_vertical_mm: -1.3160410261559008e-08
  - n_poses: 5
    loop_rot_rms_deg: 0.021933567562778287
    loop_trans_rms_mm: 0.3643142709958999
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.06869444890776669
        trans_mm: 0.599427195066939
        rot_tilt_deg: 0.0030953677001770534
        rot_yaw_deg: 0.06862467494049644
        trans_horizontal_mm: 0.5951859741075165
        trans_vertical_mm: -0.07118018271615179
      flange_T_target:
        rot_deg: 0.06586332412591601
        trans_mm: 0.18057598431230176
        rot_tilt_deg: 0.004927733857359442
        rot_yaw_deg: -0.06567872491609922
        trans_horizontal_mm: 0.18057598431230146
        trans_vertical_mm: -1.0345536927136578e-08
  - n_poses: 6
    loop_rot_rms_deg: 0.0229672869671512
    loop_trans_rms_mm: 0.3220973784028484
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.00957267168291954
        trans_mm: 0.045825811737890944
        rot_tilt_deg: 0.0018952885547545374
        rot_yaw_deg: 0.009383172408686264
        trans_horizontal_mm: 0.0455535952635032
        trans_vertical_mm: -0.004987482331353377
      flange_T_target:
        rot_deg: 0.005116688035120692
        trans_mm: 0.16955887605101838
        rot_tilt_deg: 0.005114574385184235
        rot_yaw_deg: -0.000147055456121998
        trans_horizontal_mm: 0.16955887605101813
        trans_vertical_mm: -9.541652190581118e-09
  - n_poses: 7
    loop_rot_rms_deg: 0.022170284330002666
    loop_trans_rms_mm: 0.3173178670359907
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.002475820796552751
        trans_mm: 0.06497234531764604
        rot_tilt_deg: 0.0021606635866359847
        rot_yaw_deg: -0.0012088099446032898
        trans_horizontal_mm: 0.06331701705256154
        trans_vertical_mm: 0.014572611558710813
      flange_T_target:
        rot_deg: 0.009701904403270865
        trans_mm: 0.16143640550304986
        rot_tilt_deg: 0.0050094870654809965
        rot_yaw_deg: 0.008308549117321736
        trans_horizontal_mm: 0.16143640550304955
        trans_vertical_mm: -1.0134872108213955e-08
  - n_poses: 8
    loop_rot_rms_deg: 0.021899003942627223
    loop_trans_rms_mm: 0.31547653272533094
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.007918603475732481
        trans_mm: 0.20453365772894735
        rot_tilt_deg: 0.004641843739876548
        rot_yaw_deg: -0.006415416410708944
        trans_horizontal_mm: 0.20080306183711102
        trans_vertical_mm: 0.038886340800126096
      flange_T_target:
        rot_deg: 0.014182941472847937
        trans_mm: 0.20859664460279373
        rot_tilt_deg: 0.005755718177329207
        rot_yaw_deg: 0.012962543624865626
        trans_horizontal_mm: 0.20859664460279345
        trans_vertical_mm: -1.0553183327211002e-08
  - n_poses: 10
    loop_rot_rms_deg: 0.0233315278370031
    loop_trans_rms_mm: 0.330634510899441
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.005058457361126206
        trans_mm: 0.14740509979758154
        rot_tilt_deg: 0.003993744654484945
        rot_yaw_deg: -0.003104511960512309
        trans_horizontal_mm: 0.14537122570339286
        trans_vertical_mm: 0.0244022577608749
      flange_T_target:
        rot_deg: 0.01504319022928138
        trans_mm: 0.254992087135435
        rot_tilt_deg: 0.004949765281026886
        rot_yaw_deg: 0.014205541033786278
        trans_horizontal_mm: 0.2549920871354347
        trans_vertical_mm: -1.1564804669461637e-08
  - n_poses: 11
    loop_rot_rms_deg: 0.022486425842380576
    loop_trans_rms_mm: 0.3095331558416699
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.011133477987485466
        trans_mm: 0.21894284452115098
        rot_tilt_deg: 0.0019676421682298
        rot_yaw_deg: -0.010958225969907767
        trans_horizontal_mm: 0.2189412198151733
        trans_vertical_mm: -0.0008434647928989847
      flange_T_target:
        rot_deg: 0.020159517309147577
        trans_mm: 0.16067259675990136
        rot_tilt_deg: 0.0029095454187174907
        rot_yaw_deg: 0.019948450658616296
        trans_horizontal_mm: 0.16067259675990098
        trans_vertical_mm: -1.1284861933802404e-08
  - n_poses: 13
    loop_rot_rms_deg: 0.02140564706218072
    loop_trans_rms_mm: 0.2993125848363945
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.013585176198791573
        trans_mm: 0.24929967795645575
        rot_tilt_deg: 0.002411984814322159
        rot_yaw_deg: -0.013369343350890503
        trans_horizontal_mm: 0.24703392685208095
        trans_vertical_mm: 0.03353458532967535
      flange_T_target:
        rot_deg: 0.01809860927408312
        trans_mm: 0.12437064933998383
        rot_tilt_deg: 0.002653192691608887
        rot_yaw_deg: 0.017903078680894587
        trans_horizontal_mm: 0.1243706493399829
        trans_vertical_mm: -1.514700170845984e-08
  - n_poses: 15
    loop_rot_rms_deg: 0.021179561324994347
    loop_trans_rms_mm: 0.2959679782875706
    error_vs_truth:
      base_T_cam:
        rot_deg: 0.021089175674967552
        trans_mm: 0.31091774865799227
        rot_tilt_deg: 0.0020600296556438228
        rot_yaw_deg: -0.020988320764524268
        trans_horizontal_mm: 0.30581531182893346
        trans_vertical_mm: 0.05609671542547434
      flange_T_target:
        rot_deg: 0.022607650225376284
        trans_mm: 0.10893736765546212
        rot_tilt_deg: 0.0015132150280354254
        rot_yaw_deg: 0.022556950791763335
        trans_horizontal_mm: 0.10893736765546111
        trans_vertical_mm: -1.4921577862203605e-08
comparison:
- solver: kronecker
  refine: false
  vertical_correction: true
  status: ok
  loop_rot_rms_deg: 0.02118955468218083
  loop_trans_rms_mm: 0.3023489299577235
  reproj_rms_px: 0.2403456743995806
  repeat_positioning_mm: 0.29446969494930125
  error_vs_truth:
    base_T_cam:
      rot_deg: 0.008016618384068124
      trans_mm: 0.11747933553359194
      rot_tilt_deg: 0.0008644662675722103
      rot_yaw_deg: 0.007969872545365554
      trans_horizontal_mm: 0.10736513966356515
      trans_vertical_mm: 0.047687745411556515
    flange_T_target:
      rot_deg: 0.006420138980616826
      trans_mm: 0.18395947897444104
      rot_tilt_deg: 0.0004124751780485019
      rot_yaw_deg: -0.006406875116477961
      trans_horizontal_mm: 0.183959478974441
      trans_vertical_mm: -2.7755575615628914e-14
  raw_orthogonality: 0.00177357377953404
- solver: kronecker
  refine: true
  vertical_correction: true
  status: ok
  loop_rot_rms_deg: 0.021179561443877618
  loop_trans_rms_mm: 0.2959680049853124
  reproj_rms_px: 0.23797940725771838
  repeat_positioning_mm: 0.2883302356582737
  error_vs_truth:
    base_T_cam:
      rot_deg: 0.021090244016779152
      trans_mm: 0.31092950668131125
      rot_tilt_deg: 0.0020601311538206903
      rot_yaw_deg: -0.020989384277864325
      trans_horizontal_mm: 0.3058239490916311
      trans_vertical_mm: 0.05611479561651311
    flange_T_target:
      rot_deg: 0.022608738723840394
      trans_mm: 0.10893654289581081
      rot_tilt_deg: 0.001513217960305979
      rot_yaw_deg: 0.022558041539938685
      trans_horizontal_mm: 0.1089365416435183
      trans_vertical_mm: -1.6517894274592493e-05
  raw_orthogonality: 0.00177357377953404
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
    calibration.yaml: sha256:4eeb67a4f33ef96a6eab7eec2d945c1e1f0d49aade4899409dc1bdd6bc0e28d1
    poses.yaml: sha256:ae4e366c6e6ea65771c5099d66c820df012ffd14587c8071c624f4c71a5ca3c5
    session.ground_truth.yaml: sha256:c5a162417ee0b018f36c6e7e2b7d43faef0e8c5eb21a41540135f8d004124d18
