schema: handeye/report/1
calibration: calibration.yaml
poses: poses.yaml
ground_truth: ground_truth.yaml
metrics:
  configuration: eye_in_hand
  dof: 6
  solver: kronecker+refine
  n_poses: 15
  loop_rot_rms_deg: 0.029520552658890614
  loop_rot_max_deg: 0.05239526520206692
  loop_trans_rms_mm: 0.44159472366023117
  loop_trans_max_mm: 0.7010984942699201
  reproj_rms_px: 0.6680319756516234
  reproj_max_px: 1.418036482556072
  reproj_rms_px_by_camera:
    cam0: 0.6631710834915913
    cam1: 0.672857752431085
  n_corners: 720
  repeat_positioning:
    point: board centre (mean of the board points)
    point_in_target_m: [0.14000000000000004, 0.10000000000000002, 0.0]
    frame: base
    rms_mm: 0.4360304993924167
    max_mm: 0.720764850802321
  raw_orthogonality: 0.0016575723830894833
  error_vs_truth:
    source: ground truth
    flange_T_cam:
      rot_deg: 0.012566366366280961
      trans_mm: 0.25404986155868603
    base_T_target:
      rot_deg: 0.02238176587121165
      trans_mm: 0.24903469162996708
per_pose:
- index: 0
  source:
    file: images/cam0_0000.jpg
  rot_deg: 0.01897786070512114
  trans_mm: 0.5054803784841965
  reproj_rms_px: 0.7882074700083808
  repeat_mm: 0.491551174483952
  held_out_rot_deg: 0.021343991834041995
  held_out_trans_mm: 0.5672329760394166
  held_out_reproj_rms_px: 0.8856555285836627
  held_out_z: 0.3423962526554772
- index: 1
  source:
    file: images/cam0_0001.jpg
  rot_deg: 0.019308287196833203
  trans_mm: 0.4390803055931467
  reproj_rms_px: 0.5980094524065406
  repeat_mm: 0.4339112023073031
  held_out_rot_deg: 0.023126570802532446
  held_out_trans_mm: 0.482839398396531
  held_out_reproj_rms_px: 0.6492909345371757
  held_out_z: 0.04338703252909387
- index: 2
  source:
    file: images/cam0_0002.jpg
  rot_deg: 0.01822601255607141
  trans_mm: 0.2661205172033278
  reproj_rms_px: 0.35386198462331636
  repeat_mm: 0.21522151890374566
  held_out_rot_deg: 0.0207184528535361
  held_out_trans_mm: 0.32272009407966806
  held_out_reproj_rms_px: 0.4343120339273609
  held_out_z: -0.6870067126142987
- index: 3
  source:
    file: images/cam0_0003.jpg
  rot_deg: 0.02141924114702236
  trans_mm: 0.14469813144347238
  reproj_rms_px: 0.0842580576911385
  repeat_mm: 0.11948771400196062
  held_out_rot_deg: 0.02201697762313215
  held_out_trans_mm: 0.15561738248625723
  held_out_reproj_rms_px: 0.09245776727184717
  held_out_z: -0.5730593196224729
- index: 4
  source:
    file: images/cam0_0004.jpg
  rot_deg: 0.04167805629736764
  trans_mm: 0.2926607136714501
  reproj_rms_px: 0.3922800819729605
  repeat_mm: 0.2816484620928253
  held_out_rot_deg: 0.04568512580868923
  held_out_trans_mm: 0.31078554834300814
  held_out_reproj_rms_px: 0.41530681847748846
  held_out_z: 1.0299162682671248
- index: 5
  source:
    file: images/cam0_0005.jpg
  rot_deg: 0.026167805323742892
  trans_mm: 0.7010984942699201
  reproj_rms_px: 1.2814856709728202
  repeat_mm: 0.720764850802321
  held_out_rot_deg: 0.029524101246907353
  held_out_trans_mm: 0.7943666024257069
  held_out_reproj_rms_px: 1.4576103236151052
  held_out_z: 0.9937375910296635
- index: 6
  source:
    file: images/cam0_0006.jpg
  rot_deg: 0.013651805272350145
  trans_mm: 0.2647451407882491
  reproj_rms_px: 0.3181509738227972
  repeat_mm: 0.2827006263332301
  held_out_rot_deg: 0.01451151281493144
  held_out_trans_mm: 0.32336510253846584
  held_out_reproj_rms_px: 0.41852000538729495
  held_out_z: -0.6744907594765952
- index: 7
  source:
    file: images/cam0_0007.jpg
  rot_deg: 0.034275054431802426
  trans_mm: 0.2379484757848685
  reproj_rms_px: 0.21433141031065714
  repeat_mm: 0.1501065786854835
  held_out_rot_deg: 0.039088254463027716
  held_out_trans_mm: 0.261580846308302
  held_out_reproj_rms_px: 0.22375299306831065
  held_out_z: 0.6744907594765952
- index: 8
  source:
    file: images/cam0_0008.jpg
  rot_deg: 0.016931394045281368
  trans_mm: 0.5425396536419759
  reproj_rms_px: 0.8413745432768567
  repeat_mm: 0.519771236329063
  held_out_rot_deg: 0.020032958893277154
  held_out_trans_mm: 0.623226058968906
  held_out_reproj_rms_px: 0.954085356574692
  held_out_z: 0.5361337492492664
- index: 9
  source:
    file: images/cam0_0009.jpg
  rot_deg: 0.027901296286229577
  trans_mm: 0.4224628113150638
  reproj_rms_px: 0.7467520381812724
  repeat_mm: 0.4651286857414973
  held_out_rot_deg: 0.031151306243177284
  held_out_trans_mm: 0.4632607643746127
  held_out_reproj_rms_px: 0.8024261455489501
  held_out_z: 0.18516895548587553
- index: 10
  source:
    file: images/cam0_0010.jpg
  rot_deg: 0.02745972688699022
  trans_mm: 0.43458682216009603
  reproj_rms_px: 0.5576514914480716
  repeat_mm: 0.36449379376462776
  held_out_rot_deg: 0.029806536939481845
  held_out_trans_mm: 0.4702124307704035
  held_out_reproj_rms_px: 0.5973244136826824
  held_out_z: 0.08554123687415757
- index: 11
  source:
    file: images/cam0_0011.jpg
  rot_deg: 0.05239526520206692
  trans_mm: 0.6241157373408256
  reproj_rms_px: 0.7470285093623905
  repeat_mm: 0.5879988840876291
  held_out_rot_deg: 0.06474170160427045
  held_out_trans_mm: 0.7631950776306576
  held_out_reproj_rms_px: 0.8534075924292345
  held_out_z: 1.9989030307697826
- index: 12
  source:
    file: images/cam0_0012.jpg
  rot_deg: 0.009937649917752549
  trans_mm: 0.16483204109272198
  reproj_rms_px: 0.3134801532869454
  repeat_mm: 0.18321598583407134
  held_out_rot_deg: 0.011233652432286247
  held_out_trans_mm: 0.19508794541519012
  held_out_reproj_rms_px: 0.36582779830657025
  held_out_z: -1.558315806493142
- index: 13
  source:
    file: images/cam0_0013.jpg
  rot_deg: 0.04891041288006394
  trans_mm: 0.5929741607964593
  reproj_rms_px: 0.9496325977091586
  repeat_mm: 0.6503161205069148
  held_out_rot_deg: 0.05260104873658221
  held_out_trans_mm: 0.6478196125378964
  held_out_reproj_rms_px: 1.0366677217076414
  held_out_z: 1.3897017764454673
- index: 14
  source:
    file: images/cam0_0014.jpg
  rot_deg: 0.02663830096168887
  trans_mm: 0.5011305364969741
  reproj_rms_px: 0.7105639966521661
  repeat_mm: 0.4883400312155735
  held_out_rot_deg: 0.02877534664758634
  held_out_trans_mm: 0.5682892573284257
  held_out_reproj_rms_px: 0.77028938784401
  held_out_z: 0.33050487459630595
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
  held_out_rot_rms_deg: 0.03344090460897564
  held_out_trans_rms_mm: 0.5014058633612716
  fold_deviation:
    transform: flange_T_cam
    rot_rms_deg: 0.005633039074157888
    rot_max_deg: 0.016085241893665007
    trans_rms_mm: 0.07224735805563041
    trans_max_mm: 0.12429124903221561
  outlier_z: 3.0
  flagged: []
  folds:
  - fold: 0
    held_out: [0]
    train_rot_rms_deg: 0.03008867971186946
    train_trans_rms_mm: 0.43384842092348275
  - fold: 1
    held_out: [1]
    train_rot_rms_deg: 0.030314325613790775
    train_trans_rms_mm: 0.4402309806860908
  - fold: 2
    held_out: [2]
    train_rot_rms_deg: 0.030300170404749173
    train_trans_rms_mm: 0.45194566205556475
  - fold: 3
    held_out: [3]
    train_rot_rms_deg: 0.029951684878467926
    train_trans_rms_mm: 0.4551612902701529
  - fold: 4
    held_out: [4]
    train_rot_rms_deg: 0.02857738740941078
    train_trans_rms_mm: 0.4521123163212988
  - fold: 5
    held_out: [5]
    train_rot_rms_deg: 0.02969061186164683
    train_trans_rms_mm: 0.4143695705265568
  - fold: 6
    held_out: [6]
    train_rot_rms_deg: 0.03033991736768013
    train_trans_rms_mm: 0.4495308852504154
  - fold: 7
    held_out: [7]
    train_rot_rms_deg: 0.02904749693592848
    train_trans_rms_mm: 0.45508348520988967
  - fold: 8
    held_out: [8]
    train_rot_rms_deg: 0.03016907161558854
    train_trans_rms_mm: 0.42538689320041184
  - fold: 9
    held_out: [9]
    train_rot_rms_deg: 0.029345244591588014
    train_trans_rms_mm: 0.43873043092049235
  - fold: 10
    held_out: [10]
    train_rot_rms_deg: 0.02946754626850835
    train_trans_rms_mm: 0.4397881641092312
  - fold: 11
    held_out: [11]
    train_rot_rms_deg: 0.025320159864569047
    train_trans_rms_mm: 0.41165229076539345
  - fold: 12
    held_out: [12]
    train_rot_rms_deg: 0.030376055845423206
    train_trans_rms_mm: 0.45586035635495215
  - fold: 13
    held_out: [13]
    train_rot_rms_deg: 0.027638190658986126
    train_trans_rms_mm: 0.42765622691781846
  - fold: 14
    held_out: [14]
    train_rot_rms_deg: 0.02965233429331584
    train_trans_rms_mm: 0.4377039298796706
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
    loop_rot_rms_deg: 0.07288781102810458
    loop_trans_rms_mm: 0.6417104070008544
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.1734025178397293
        trans_mm: 1.6529179636144828
      base_T_target:
        rot_deg: 0.15980420991773928
        trans_mm: 1.0431551283951916
  - n_poses: 4
    loop_rot_rms_deg: 0.04203955286602535
    loop_trans_rms_mm: 0.559698528485773
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.05107351274376346
        trans_mm: 0.12768992054018244
      base_T_target:
        rot_deg: 0.046239845259576716
        trans_mm: 0.4187590681020988
  - n_poses: 5
    loop_rot_rms_deg: 0.040850023216328156
    loop_trans_rms_mm: 0.5713012506733707
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.04343181343146898
        trans_mm: 0.34844222090245264
      base_T_target:
        rot_deg: 0.04471425853987112
        trans_mm: 0.33403947596252004
  - n_poses: 6
    loop_rot_rms_deg: 0.03621840213910486
    loop_trans_rms_mm: 0.5024326722125773
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.041692504891724845
        trans_mm: 0.4316665706003873
      base_T_target:
        rot_deg: 0.051654948822019986
        trans_mm: 0.3355738379017366
  - n_poses: 7
    loop_rot_rms_deg: 0.033058969618194003
    loop_trans_rms_mm: 0.4789486456304425
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.018005809855621727
        trans_mm: 0.20991689049907106
      base_T_target:
        rot_deg: 0.035327734989171834
        trans_mm: 0.2587865762618007
  - n_poses: 8
    loop_rot_rms_deg: 0.032284557007331204
    loop_trans_rms_mm: 0.4745794961831815
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.013742653896798226
        trans_mm: 0.1836782045366515
      base_T_target:
        rot_deg: 0.029071788685149112
        trans_mm: 0.3933339530832429
  - n_poses: 10
    loop_rot_rms_deg: 0.030649707533195753
    loop_trans_rms_mm: 0.4656098682681759
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.013073923654770237
        trans_mm: 0.27832188846917383
      base_T_target:
        rot_deg: 0.023930658674072597
        trans_mm: 0.5097419496910327
  - n_poses: 11
    loop_rot_rms_deg: 0.030348747724363252
    loop_trans_rms_mm: 0.44561571381964554
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.012469804924703284
        trans_mm: 0.19756065673084178
      base_T_target:
        rot_deg: 0.023047107078845448
        trans_mm: 0.3585733540836843
  - n_poses: 13
    loop_rot_rms_deg: 0.030073931946451464
    loop_trans_rms_mm: 0.44325287836697974
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.013123935058594932
        trans_mm: 0.13051834906886065
      base_T_target:
        rot_deg: 0.021654432614929425
        trans_mm: 0.22074283743877351
  - n_poses: 15
    loop_rot_rms_deg: 0.029520541449030144
    loop_trans_rms_mm: 0.44159461795392824
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.012566287878944354
        trans_mm: 0.25404561725859093
      base_T_target:
        rot_deg: 0.022381952197863323
        trans_mm: 0.24903367337501495
comparison:
- solver: kronecker
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029318904452676448
  loop_trans_rms_mm: 0.43905463073105117
  reproj_rms_px: 0.6568816976446841
  repeat_positioning_mm: 0.4341502445122365
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.017117402628448238
      trans_mm: 0.2696682660575589
    base_T_target:
      rot_deg: 0.026791136915409818
      trans_mm: 0.30126171034653626
  raw_orthogonality: 0.0016575723830894833
- solver: kronecker
  refine: true
  status: ok
  loop_rot_rms_deg: 0.029520552658890614
  loop_trans_rms_mm: 0.44159472366023117
  reproj_rms_px: 0.6680319756516234
  repeat_positioning_mm: 0.4360304993924167
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012566366366280961
      trans_mm: 0.25404986155868603
    base_T_target:
      rot_deg: 0.02238176587121165
      trans_mm: 0.24903469162996708
  raw_orthogonality: 0.0016575723830894833
- solver: tsai
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029123906964627057
  loop_trans_rms_mm: 0.4385469013351502
  reproj_rms_px: 0.6534183116990048
  repeat_positioning_mm: 0.43330858113504805
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.0234813583697498
      trans_mm: 0.2937933124675284
    base_T_target:
      rot_deg: 0.03399705202867202
      trans_mm: 0.32003736758308676
- solver: tsai
  refine: true
  status: ok
  loop_rot_rms_deg: 0.029520550827909244
  loop_trans_rms_mm: 0.4415947015111028
  reproj_rms_px: 0.6680319255045283
  repeat_positioning_mm: 0.43603047777194065
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012566401816546181
      trans_mm: 0.25404990590720133
    base_T_target:
      rot_deg: 0.02238180169547624
      trans_mm: 0.24903461518309242
- solver: park
  refine: false
  status: ok
  loop_rot_rms_deg: 0.0291228899342986
  loop_trans_rms_mm: 0.43867772904043645
  reproj_rms_px: 0.653867707843787
  repeat_positioning_mm: 0.43341214021643787
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.02277036819907889
      trans_mm: 0.28982393141261426
    base_T_target:
      rot_deg: 0.033422014789534715
      trans_mm: 0.3192601067203476
- solver: park
  refine: true
  status: ok
  loop_rot_rms_deg: 0.02952054886082527
  loop_trans_rms_mm: 0.4415946921590348
  reproj_rms_px: 0.668031896007715
  repeat_positioning_mm: 0.4360304700308525
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.01256643311602835
      trans_mm: 0.2540501924868908
    base_T_target:
      rot_deg: 0.022381837614372065
      trans_mm: 0.249034838090288
- solver: horaud
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029122760029147054
  loop_trans_rms_mm: 0.43861244197750415
  reproj_rms_px: 0.6536198500106989
  repeat_positioning_mm: 0.4333375504949486
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.02290091037941038
      trans_mm: 0.2899993367795873
    base_T_target:
      rot_deg: 0.033550913252218574
      trans_mm: 0.320141437988489
- solver: horaud
  refine: true
  status: ok
  loop_rot_rms_deg: 0.029520553064002697
  loop_trans_rms_mm: 0.44159473073446526
  reproj_rms_px: 0.6680320060830737
  repeat_positioning_mm: 0.4360305023568429
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012566372222030707
      trans_mm: 0.2540497460651653
    base_T_target:
      rot_deg: 0.022381761546745742
      trans_mm: 0.24903431601167292
- solver: andreff
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029136394632934267
  loop_trans_rms_mm: 0.44000339697443436
  reproj_rms_px: 0.6626166301434849
  repeat_positioning_mm: 0.43496725956453686
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.021357283695310248
      trans_mm: 0.2913447677014544
    base_T_target:
      rot_deg: 0.03182634094651054
      trans_mm: 0.24264604667616613
  raw_orthogonality: 0.0010240515949909855
- solver: andreff
  refine: true
  status: ok
  loop_rot_rms_deg: 0.02952055579813754
  loop_trans_rms_mm: 0.44159474693099265
  reproj_rms_px: 0.6680320337746696
  repeat_positioning_mm: 0.43603051781878954
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012566314668113678
      trans_mm: 0.25404955594161444
    base_T_target:
      rot_deg: 0.022381709700245805
      trans_mm: 0.24903454288225724
  raw_orthogonality: 0.0010240515949909855
- solver: daniilidis
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029165607400358822
  loop_trans_rms_mm: 0.43902267351709756
  reproj_rms_px: 0.6474247434963438
  repeat_positioning_mm: 0.4347921225769282
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.020652593668001724
      trans_mm: 0.26052520257695977
    base_T_target:
      rot_deg: 0.030731018747623955
      trans_mm: 0.3568805405168852
- solver: daniilidis
  refine: true
  status: ok
  loop_rot_rms_deg: 0.029520549118912276
  loop_trans_rms_mm: 0.4415946954408301
  reproj_rms_px: 0.6680318951367616
  repeat_positioning_mm: 0.43603047327653943
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.01256641877603576
      trans_mm: 0.25404988836024656
    base_T_target:
      rot_deg: 0.02238182806724144
      trans_mm: 0.2490346859417754
- solver: shah
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029122760029146762
  loop_trans_rms_mm: 0.43811414570174334
  reproj_rms_px: 0.6489463843509148
  repeat_positioning_mm: 0.43342508297688676
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.02290091071902673
      trans_mm: 0.2644940221750205
    base_T_target:
      rot_deg: 0.03355091398185854
      trans_mm: 0.33301989623951495
- solver: shah
  refine: true
  status: ok
  loop_rot_rms_deg: 0.029520552605911257
  loop_trans_rms_mm: 0.4415947201341861
  reproj_rms_px: 0.6680319617948522
  repeat_positioning_mm: 0.43603049520573495
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012566367756833804
      trans_mm: 0.2540498225112947
    base_T_target:
      rot_deg: 0.02238176913957541
      trans_mm: 0.24903467740115523
- solver: li
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029135361248735274
  loop_trans_rms_mm: 1.2228596238885
  reproj_rms_px: 1.4685053386394291
  repeat_positioning_mm: 0.5301154521998405
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.024421675249151717
      trans_mm: 0.8212970760533546
    base_T_target:
      rot_deg: 0.03452497282622554
      trans_mm: 0.7346231385025217
- solver: li
  refine: true
  status: ok
  loop_rot_rms_deg: 0.029520553842864415
  loop_trans_rms_mm: 0.44159472733290966
  reproj_rms_px: 0.6680319964366829
  repeat_positioning_mm: 0.43603050129522414
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012566364383139877
      trans_mm: 0.25404969606582534
    base_T_target:
      rot_deg: 0.02238174552852981
      trans_mm: 0.24903441615904595
- solver: sylvester
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029349640379083386
  loop_trans_rms_mm: 0.4393104405541043
  reproj_rms_px: 0.6577377630192023
  repeat_positioning_mm: 0.43441260848244356
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.016326126505659188
      trans_mm: 0.2667908000365682
    base_T_target:
      rot_deg: 0.02598152258815225
      trans_mm: 0.2989081542740395
- solver: sylvester
  refine: true
  status: ok
  loop_rot_rms_deg: 0.02952055378875634
  loop_trans_rms_mm: 0.4415947334650526
  reproj_rms_px: 0.6680320052685521
  repeat_positioning_mm: 0.4360305067976813
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.01256635154702105
      trans_mm: 0.2540496684850416
    base_T_target:
      rot_deg: 0.022381750745734806
      trans_mm: 0.24903438016783896
plots: [report_summary.png]
provenance:
  tool: handeye 0.1.0
  command: handeye evaluate calibration.yaml poses.yaml --output report.yaml --ground-truth ground_truth.yaml
    --solvers all
  parameters:
    ground-truth: ground_truth.yaml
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
    calibration.yaml: sha256:ab83bea58d618e7e3f77a0a2ed1e8f00d90fa5fa34698ba1b381a2271afc41bb
    ground_truth.yaml: sha256:3fa31e1d2244c6cd8da2b40d9583a901d1f2750efdbcd870a51966277e8512ea
    poses.yaml: sha256:6313cd342491cda0cddf6a32887ee2c86f310702143ebd2382d6147cdabf0bc8
