schema: handeye/report/1
calibration: calibration.yaml
poses: poses.yaml
ground_truth: ground_truth.yaml
metrics:
  configuration: eye_in_hand
  dof: 6
  solver: kronecker+refine
  n_poses: 15
  loop_rot_rms_deg: 0.02952054739711168
  loop_rot_max_deg: 0.052395300218591026
  loop_trans_rms_mm: 0.44159509450378615
  loop_trans_max_mm: 0.7011010783985788
  reproj_rms_px: 0.6680333049179347
  reproj_max_px: 1.4180414902699787
  reproj_rms_px_by_camera:
    cam0: 0.66317244300679
    cam1: 0.6728590519533512
  n_corners: 720
  repeat_positioning:
    point: board centre (mean of the board points)
    point_in_target_m: [0.14000000000000004, 0.10000000000000002, 0.0]
    frame: base
    rms_mm: 0.43603075501521305
    max_mm: 0.7207670880663641
  raw_orthogonality: 0.0016575723679975241
  error_vs_truth:
    source: ground truth
    flange_T_cam:
      rot_deg: 0.01256642368152368
      trans_mm: 0.25405485313716936
    base_T_target:
      rot_deg: 0.022381879510354242
      trans_mm: 0.24903218141635297
per_pose:
- index: 0
  source:
    file: images/cam0_0000.jpg
  rot_deg: 0.01897779998802738
  trans_mm: 0.5054811456550637
  reproj_rms_px: 0.7882083722991537
  repeat_mm: 0.49155138218968314
  held_out_rot_deg: 0.021343981490158637
  held_out_trans_mm: 0.5672329695978533
  held_out_reproj_rms_px: 0.8856555579652394
  held_out_z: 0.3423961516302365
- index: 1
  source:
    file: images/cam0_0001.jpg
  rot_deg: 0.01930825097205339
  trans_mm: 0.43908360435972926
  reproj_rms_px: 0.5980160159478005
  repeat_mm: 0.4339140197529846
  held_out_rot_deg: 0.02312656079981505
  held_out_trans_mm: 0.48283933860682693
  held_out_reproj_rms_px: 0.6492908022442235
  held_out_z: 0.043386751507150545
- index: 2
  source:
    file: images/cam0_0002.jpg
  rot_deg: 0.018225972624871817
  trans_mm: 0.26612212402494717
  reproj_rms_px: 0.35386431528825296
  repeat_mm: 0.21522313242343935
  held_out_rot_deg: 0.02071844194841669
  held_out_trans_mm: 0.3227200524857381
  held_out_reproj_rms_px: 0.43431201109631506
  held_out_z: -0.6870068939039963
- index: 3
  source:
    file: images/cam0_0003.jpg
  rot_deg: 0.021419227951367536
  trans_mm: 0.14469850894735242
  reproj_rms_px: 0.08425981665100378
  repeat_mm: 0.11948800066104133
  held_out_rot_deg: 0.022016975918288627
  held_out_trans_mm: 0.15561735667118898
  held_out_reproj_rms_px: 0.09245775287098328
  held_out_z: -0.5730604354418342
- index: 4
  source:
    file: images/cam0_0004.jpg
  rot_deg: 0.041678062514799115
  trans_mm: 0.29266315918349645
  reproj_rms_px: 0.3922811377197507
  repeat_mm: 0.2816503871514599
  held_out_rot_deg: 0.04568512885044324
  held_out_trans_mm: 0.310785528023514
  held_out_reproj_rms_px: 0.4153067756103105
  held_out_z: 1.0299171550331174
- index: 5
  source:
    file: images/cam0_0005.jpg
  rot_deg: 0.02616778442531968
  trans_mm: 0.7011010783985788
  reproj_rms_px: 1.2814908502415883
  repeat_mm: 0.7207670880663641
  held_out_rot_deg: 0.029524085950102936
  held_out_trans_mm: 0.7943665179485405
  held_out_reproj_rms_px: 1.4576101765860892
  held_out_z: 0.9937372379555225
- index: 6
  source:
    file: images/cam0_0006.jpg
  rot_deg: 0.013651773527460229
  trans_mm: 0.26474743159266606
  reproj_rms_px: 0.3181588593987656
  repeat_mm: 0.28270205694280687
  held_out_rot_deg: 0.014511510698576457
  held_out_trans_mm: 0.3233650971901581
  held_out_reproj_rms_px: 0.4185199423536859
  held_out_z: -0.6744907594765953
- index: 7
  source:
    file: images/cam0_0007.jpg
  rot_deg: 0.03427504043660578
  trans_mm: 0.23794863850189304
  reproj_rms_px: 0.21433139767070816
  repeat_mm: 0.1501071008832804
  held_out_rot_deg: 0.039088247880020445
  held_out_trans_mm: 0.26158082208903327
  held_out_reproj_rms_px: 0.22375299151237682
  held_out_z: 0.6744907594765952
- index: 8
  source:
    file: images/cam0_0008.jpg
  rot_deg: 0.01693137146462854
  trans_mm: 0.5425362073202786
  reproj_rms_px: 0.8413720097981168
  repeat_mm: 0.5197674972695173
  held_out_rot_deg: 0.02003295643308637
  held_out_trans_mm: 0.6232260782614967
  held_out_reproj_rms_px: 0.95408529660298
  held_out_z: 0.5361336882549221
- index: 9
  source:
    file: images/cam0_0009.jpg
  rot_deg: 0.02790127596444434
  trans_mm: 0.42246133220033755
  reproj_rms_px: 0.7467513338181139
  repeat_mm: 0.46512668548733577
  held_out_rot_deg: 0.031151307894719184
  held_out_trans_mm: 0.4632607869035867
  held_out_reproj_rms_px: 0.8024261415121474
  held_out_z: 0.18516886044897643
- index: 10
  source:
    file: images/cam0_0010.jpg
  rot_deg: 0.027459706023906644
  trans_mm: 0.434585428207007
  reproj_rms_px: 0.5576511746887255
  repeat_mm: 0.36449258330549766
  held_out_rot_deg: 0.029806531921842804
  held_out_trans_mm: 0.4702124423407845
  held_out_reproj_rms_px: 0.5973244057582879
  held_out_z: 0.08554061336848977
- index: 11
  source:
    file: images/cam0_0011.jpg
  rot_deg: 0.052395300218591026
  trans_mm: 0.6241142948049038
  reproj_rms_px: 0.7470277363828806
  repeat_mm: 0.5879975840145901
  held_out_rot_deg: 0.06474172096245309
  held_out_trans_mm: 0.7631950421135685
  held_out_reproj_rms_px: 0.8534075165494731
  held_out_z: 1.9989055077485038
- index: 12
  source:
    file: images/cam0_0012.jpg
  rot_deg: 0.009937714740873906
  trans_mm: 0.1648345262192125
  reproj_rms_px: 0.31348318229267985
  repeat_mm: 0.18321890943404148
  held_out_rot_deg: 0.011233668676353586
  held_out_trans_mm: 0.19508786230061134
  held_out_reproj_rms_px: 0.3658277734917913
  held_out_z: -1.558316386467867
- index: 13
  source:
    file: images/cam0_0013.jpg
  rot_deg: 0.04891042690078262
  trans_mm: 0.5929740594721453
  reproj_rms_px: 0.9496328627985895
  repeat_mm: 0.6503165626280452
  held_out_rot_deg: 0.05260104383200441
  held_out_trans_mm: 0.6478196104644262
  held_out_reproj_rms_px: 1.0366676933458665
  held_out_z: 1.3897026496081586
- index: 14
  source:
    file: images/cam0_0014.jpg
  rot_deg: 0.026638304360861117
  trans_mm: 0.5011317667705046
  reproj_rms_px: 0.7105645083905638
  repeat_mm: 0.4883412280998916
  held_out_rot_deg: 0.028775352138685407
  held_out_trans_mm: 0.5682892805658158
  held_out_reproj_rms_px: 0.7702894188297759
  held_out_z: 0.33050488784455806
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
  held_out_rot_rms_deg: 0.03344090435403232
  held_out_trans_rms_mm: 0.5014058454108667
  fold_deviation:
    transform: flange_T_cam
    rot_rms_deg: 0.005633038334359827
    rot_max_deg: 0.016085197569271306
    trans_rms_mm: 0.07224716049320015
    trans_max_mm: 0.1242816414138475
  outlier_z: 3.0
  flagged: []
  folds:
  - fold: 0
    held_out: [0]
    train_rot_rms_deg: 0.030088677241081614
    train_trans_rms_mm: 0.4338484023486577
  - fold: 1
    held_out: [1]
    train_rot_rms_deg: 0.0303143236902092
    train_trans_rms_mm: 0.4402309680549263
  - fold: 2
    held_out: [2]
    train_rot_rms_deg: 0.030300167878214632
    train_trans_rms_mm: 0.4519456433189064
  - fold: 3
    held_out: [3]
    train_rot_rms_deg: 0.029951682826951518
    train_trans_rms_mm: 0.45516127238861254
  - fold: 4
    held_out: [4]
    train_rot_rms_deg: 0.02857738439195823
    train_trans_rms_mm: 0.45211229698333144
  - fold: 5
    held_out: [5]
    train_rot_rms_deg: 0.029690610465201755
    train_trans_rms_mm: 0.4143695559870572
  - fold: 6
    held_out: [6]
    train_rot_rms_deg: 0.030339915180665138
    train_trans_rms_mm: 0.449530868840202
  - fold: 7
    held_out: [7]
    train_rot_rms_deg: 0.029047494442427012
    train_trans_rms_mm: 0.4550834662083005
  - fold: 8
    held_out: [8]
    train_rot_rms_deg: 0.03016906981484746
    train_trans_rms_mm: 0.42538687723908564
  - fold: 9
    held_out: [9]
    train_rot_rms_deg: 0.029345242849913956
    train_trans_rms_mm: 0.43873041746453734
  - fold: 10
    held_out: [10]
    train_rot_rms_deg: 0.029467544098531
    train_trans_rms_mm: 0.43978814548221834
  - fold: 11
    held_out: [11]
    train_rot_rms_deg: 0.025320155644774186
    train_trans_rms_mm: 0.41165227403342947
  - fold: 12
    held_out: [12]
    train_rot_rms_deg: 0.03037605321542318
    train_trans_rms_mm: 0.4558603364600881
  - fold: 13
    held_out: [13]
    train_rot_rms_deg: 0.027638188403294614
    train_trans_rms_mm: 0.4276562061211295
  - fold: 14
    held_out: [14]
    train_rot_rms_deg: 0.029652332549649732
    train_trans_rms_mm: 0.4377039049814865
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
    loop_rot_rms_deg: 0.0728877951789907
    loop_trans_rms_mm: 0.6417103699909482
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.17340247705016112
        trans_mm: 1.6529174997961684
      base_T_target:
        rot_deg: 0.1598041706449794
        trans_mm: 1.0431549471357207
  - n_poses: 4
    loop_rot_rms_deg: 0.04203956037676563
    loop_trans_rms_mm: 0.559698584802138
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.051073560070477184
        trans_mm: 0.12769029035663446
      base_T_target:
        rot_deg: 0.046239901050619224
        trans_mm: 0.4187593491867621
  - n_poses: 5
    loop_rot_rms_deg: 0.0408500207778769
    loop_trans_rms_mm: 0.5713012586493593
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.04343179361289798
        trans_mm: 0.34844222692093774
      base_T_target:
        rot_deg: 0.04471424592717907
        trans_mm: 0.3340395989391715
  - n_poses: 6
    loop_rot_rms_deg: 0.036218399162446624
    loop_trans_rms_mm: 0.5024326709571644
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.04169249174330705
        trans_mm: 0.431666575784601
      base_T_target:
        rot_deg: 0.05165493981840677
        trans_mm: 0.33557390242687385
  - n_poses: 7
    loop_rot_rms_deg: 0.03305896988670683
    loop_trans_rms_mm: 0.4789486423664928
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.018005811903873722
        trans_mm: 0.2099170021312381
      base_T_target:
        rot_deg: 0.035327740714724755
        trans_mm: 0.2587866380026842
  - n_poses: 8
    loop_rot_rms_deg: 0.032284557783786305
    loop_trans_rms_mm: 0.4745794934081713
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.013742680978842436
        trans_mm: 0.18367801442588869
      base_T_target:
        rot_deg: 0.029071816541707506
        trans_mm: 0.39333410249790424
  - n_poses: 10
    loop_rot_rms_deg: 0.030649706105632144
    loop_trans_rms_mm: 0.46560987288303335
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.013073945291565144
        trans_mm: 0.2783218510171611
      base_T_target:
        rot_deg: 0.0239306810567953
        trans_mm: 0.5097420905600237
  - n_poses: 11
    loop_rot_rms_deg: 0.03034874690732032
    loop_trans_rms_mm: 0.4456157107691178
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.012469817027806964
        trans_mm: 0.19756067185602214
      base_T_target:
        rot_deg: 0.023047122262618513
        trans_mm: 0.35857349583113385
  - n_poses: 13
    loop_rot_rms_deg: 0.030073930136650683
    loop_trans_rms_mm: 0.4432528709810659
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.013123945910676303
        trans_mm: 0.13051836581898602
      base_T_target:
        rot_deg: 0.02165445281175364
        trans_mm: 0.22074301810600924
  - n_poses: 15
    loop_rot_rms_deg: 0.0295205392615394
    loop_trans_rms_mm: 0.4415946000074676
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.012566306824335807
        trans_mm: 0.2540456650217968
      base_T_target:
        rot_deg: 0.022381981143878963
        trans_mm: 0.2490337635283065
comparison:
- solver: kronecker
  refine: false
  status: ok
  loop_rot_rms_deg: 0.02931890369416465
  loop_trans_rms_mm: 0.4390546265085833
  reproj_rms_px: 0.6568816971959499
  repeat_positioning_mm: 0.43415024332972063
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.01711740131686484
      trans_mm: 0.2696682409086596
    base_T_target:
      rot_deg: 0.02679113642080252
      trans_mm: 0.30126169757533733
  raw_orthogonality: 0.0016575723679975241
- solver: kronecker
  refine: true
  status: ok
  loop_rot_rms_deg: 0.02952054739711168
  loop_trans_rms_mm: 0.44159509450378615
  reproj_rms_px: 0.6680333049179347
  repeat_positioning_mm: 0.43603075501521305
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.01256642368152368
      trans_mm: 0.25405485313716936
    base_T_target:
      rot_deg: 0.022381879510354242
      trans_mm: 0.24903218141635297
  raw_orthogonality: 0.0016575723679975241
- solver: tsai
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029123906181466576
  loop_trans_rms_mm: 0.4385468972923307
  reproj_rms_px: 0.6534183120905469
  repeat_positioning_mm: 0.4333085803152021
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.023481358561570062
      trans_mm: 0.2937932907923108
    base_T_target:
      rot_deg: 0.03399705210747243
      trans_mm: 0.32003735189812815
- solver: tsai
  refine: true
  status: ok
  loop_rot_rms_deg: 0.029520547377839247
  loop_trans_rms_mm: 0.44159509430587274
  reproj_rms_px: 0.6680333043409338
  repeat_positioning_mm: 0.43603075484273457
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012566423941953779
      trans_mm: 0.2540548538676067
    base_T_target:
      rot_deg: 0.022381879861300663
      trans_mm: 0.24903218262977983
- solver: park
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029122889153012636
  loop_trans_rms_mm: 0.438677724718292
  reproj_rms_px: 0.6538677072405501
  repeat_positioning_mm: 0.4334121391046437
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.022770369268822487
      trans_mm: 0.2898239128248143
    base_T_target:
      rot_deg: 0.03342201565523174
      trans_mm: 0.31926009408681527
- solver: park
  refine: true
  status: ok
  loop_rot_rms_deg: 0.029520547380046752
  loop_trans_rms_mm: 0.4415950943275979
  reproj_rms_px: 0.6680333044037923
  repeat_positioning_mm: 0.4360307548617524
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012566423912032498
      trans_mm: 0.25405485377014575
    base_T_target:
      rot_deg: 0.022381879820973654
      trans_mm: 0.24903218249357717
- solver: horaud
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029122759247865126
  loop_trans_rms_mm: 0.4386124376571914
  reproj_rms_px: 0.6536198494228153
  repeat_positioning_mm: 0.4333375493881371
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.022900911401171946
      trans_mm: 0.28999931791056294
    base_T_target:
      rot_deg: 0.033550914078757814
      trans_mm: 0.3201414254305298
- solver: horaud
  refine: true
  status: ok
  loop_rot_rms_deg: 0.029520547379115848
  loop_trans_rms_mm: 0.44159509431859423
  reproj_rms_px: 0.6680333043776997
  repeat_positioning_mm: 0.4360307548537321
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012566423924435676
      trans_mm: 0.25405485380713544
    base_T_target:
      rot_deg: 0.02238187983777113
      trans_mm: 0.24903218254783957
- solver: andreff
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029136393852525706
  loop_trans_rms_mm: 0.44000339495421825
  reproj_rms_px: 0.6626166329248098
  repeat_positioning_mm: 0.43496726058255264
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.021357284200034802
      trans_mm: 0.2913447699449335
    base_T_target:
      rot_deg: 0.03182634146395735
      trans_mm: 0.2426460576883985
  raw_orthogonality: 0.0010240515890396046
- solver: andreff
  refine: true
  status: ok
  loop_rot_rms_deg: 0.02952054738571459
  loop_trans_rms_mm: 0.44159509438069816
  reproj_rms_px: 0.668033304553538
  repeat_positioning_mm: 0.4360307549083281
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012566423835351623
      trans_mm: 0.254054853406957
    base_T_target:
      rot_deg: 0.022381879717709868
      trans_mm: 0.249032182081314
  raw_orthogonality: 0.0010240515890396046
- solver: daniilidis
  refine: false
  status: ok
  loop_rot_rms_deg: 0.02916560662693584
  loop_trans_rms_mm: 0.43902266962016645
  reproj_rms_px: 0.6474247437844051
  repeat_positioning_mm: 0.4347921218421563
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.02065259270646134
      trans_mm: 0.260525183043669
    base_T_target:
      rot_deg: 0.030731018122214522
      trans_mm: 0.3568805314935307
- solver: daniilidis
  refine: true
  status: ok
  loop_rot_rms_deg: 0.02952054735367249
  loop_trans_rms_mm: 0.4415950939992943
  reproj_rms_px: 0.6680333034085651
  repeat_positioning_mm: 0.4360307545795315
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012566424259642602
      trans_mm: 0.2540548536280637
    base_T_target:
      rot_deg: 0.02238188029415282
      trans_mm: 0.24903218408710912
- solver: shah
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029122759247865077
  loop_trans_rms_mm: 0.4381141423293698
  reproj_rms_px: 0.6489463849214315
  repeat_positioning_mm: 0.4334250828982531
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.02290091174089421
      trans_mm: 0.2644940644468367
    base_T_target:
      rot_deg: 0.03355091480857639
      trans_mm: 0.33301994045492195
- solver: shah
  refine: true
  status: ok
  loop_rot_rms_deg: 0.02952054735308445
  loop_trans_rms_mm: 0.4415950940058818
  reproj_rms_px: 0.6680333034368658
  repeat_positioning_mm: 0.43603075458436424
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.01256642426937918
      trans_mm: 0.25405485391441457
    base_T_target:
      rot_deg: 0.02238188030585569
      trans_mm: 0.24903218415343154
- solver: li
  refine: false
  status: ok
  loop_rot_rms_deg: 0.029135360467914772
  loop_trans_rms_mm: 1.2228597800081251
  reproj_rms_px: 1.4685055041014268
  repeat_positioning_mm: 0.5301154751527728
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.024421676229243173
      trans_mm: 0.821297188260045
    base_T_target:
      rot_deg: 0.03452497365361972
      trans_mm: 0.7346232668209088
- solver: li
  refine: true
  status: ok
  loop_rot_rms_deg: 0.02952054752310113
  loop_trans_rms_mm: 0.4415950959041662
  reproj_rms_px: 0.668033309092816
  repeat_positioning_mm: 0.43603075624294196
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012566422035619624
      trans_mm: 0.25405485159920405
    base_T_target:
      rot_deg: 0.022381877247823083
      trans_mm: 0.24903217418149062
- solver: sylvester
  refine: false
  status: ok
  loop_rot_rms_deg: 0.02934963962945123
  loop_trans_rms_mm: 0.4393104359548596
  reproj_rms_px: 0.6577377614098453
  repeat_positioning_mm: 0.4344126069110474
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.01632612568600844
      trans_mm: 0.26679077514379934
    base_T_target:
      rot_deg: 0.025981522517579722
      trans_mm: 0.29890814423890255
- solver: sylvester
  refine: true
  status: ok
  loop_rot_rms_deg: 0.029520547400487512
  loop_trans_rms_mm: 0.44159509453719653
  reproj_rms_px: 0.6680333050144591
  repeat_positioning_mm: 0.4360307550445859
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.01256642363591775
      trans_mm: 0.25405485299813135
    base_T_target:
      rot_deg: 0.022381879449030903
      trans_mm: 0.2490321812128029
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
    calibration.yaml: sha256:898fe10b05252107a2dcf34d32d2277d243e2ca10343dff2db4e66e2d364f5fc
    ground_truth.yaml: sha256:3fa31e1d2244c6cd8da2b40d9583a901d1f2750efdbcd870a51966277e8512ea
    poses.yaml: sha256:c57940392fbae80b4974755197f4536498e317a3e7a5f0400a0930d0feaacd09
