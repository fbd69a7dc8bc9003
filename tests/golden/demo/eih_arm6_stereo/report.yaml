schema: handeye/report/1
calibration: calibration.yaml
poses: poses.yaml
ground_truth: ground_truth.yaml
metrics:
  configuration: eye_in_hand
  dof: 6
  solver: kronecker+refine
  n_poses: 15
  loop_rot_rms_deg: 0.029521020489815992
  loop_rot_max_deg: 0.05239111260674507
  loop_trans_rms_mm: 0.44159894902772406
  loop_trans_max_mm: 0.7011166374457671
  reproj_rms_px: 0.6680454679526595
  reproj_max_px: 1.4180805706661694
  reproj_rms_px_by_camera:
    cam0: 0.6631848173252255
    cam1: 0.6728710073806738
  n_corners: 720
  repeat_positioning:
    point: board centre (mean of the board points)
    point_in_target_m: [0.14000000000000004, 0.10000000000000002, 0.0]
    frame: base
    rms_mm: 0.4360340509613876
    max_mm: 0.7207808213769068
  raw_orthogonality: 0.0016575723679975241
  error_vs_truth:
    source: ground truth
    flange_T_cam:
      rot_deg: 0.01256105762778388
      trans_mm: 0.2540378367259764
    base_T_target:
      rot_deg: 0.02237350967935458
      trans_mm: 0.2489974386991389
per_pose:
- index: 0
  source:
    file: images/cam0_0000.jpg
  rot_deg: 0.018978901766328497
  trans_mm: 0.5054887134001074
  reproj_rms_px: 0.7882101516556033
  repeat_mm: 0.4915452238485761
  held_out_rot_deg: 0.021344247052724412
  held_out_trans_mm: 0.5672347553745163
  held_out_reproj_rms_px: 0.8856487809389367
  held_out_z: 0.3423879094352018
- index: 1
  source:
    file: images/cam0_0001.jpg
  rot_deg: 0.019310231944108282
  trans_mm: 0.4390970510603197
  reproj_rms_px: 0.598045782382737
  repeat_mm: 0.4339265729479685
  held_out_rot_deg: 0.02312823422167682
  held_out_trans_mm: 0.4828636665732341
  held_out_reproj_rms_px: 0.6493415808767984
  held_out_z: 0.043470914366514006
- index: 2
  source:
    file: images/cam0_0002.jpg
  rot_deg: 0.01822920240267813
  trans_mm: 0.2661407365965145
  reproj_rms_px: 0.3538783541894221
  repeat_mm: 0.21523681405794687
  held_out_rot_deg: 0.020721950400533325
  held_out_trans_mm: 0.3227382101986316
  held_out_reproj_rms_px: 0.43432637903944993
  held_out_z: -0.6869135326869724
- index: 3
  source:
    file: images/cam0_0003.jpg
  rot_deg: 0.021417139499666317
  trans_mm: 0.14469193444526582
  reproj_rms_px: 0.08426529815359118
  repeat_mm: 0.11948679721808156
  held_out_rot_deg: 0.0220143768391806
  held_out_trans_mm: 0.15561011805821715
  held_out_reproj_rms_px: 0.09246559607912086
  held_out_z: -0.5732374770793373
- index: 4
  source:
    file: images/cam0_0004.jpg
  rot_deg: 0.04168089364946984
  trans_mm: 0.2926740451637009
  reproj_rms_px: 0.39228662929385083
  repeat_mm: 0.28166513814784166
  held_out_rot_deg: 0.0456876527332451
  held_out_trans_mm: 0.3108054387474208
  held_out_reproj_rms_px: 0.4153197114452182
  held_out_z: 1.0299221171822766
- index: 5
  source:
    file: images/cam0_0005.jpg
  rot_deg: 0.026168198616593318
  trans_mm: 0.7011166374457671
  reproj_rms_px: 1.2815263327241366
  repeat_mm: 0.7207808213769068
  held_out_rot_deg: 0.0295247644479174
  held_out_trans_mm: 0.7943887538294114
  held_out_reproj_rms_px: 1.4576592924259457
  held_out_z: 0.9937674438717499
- index: 6
  source:
    file: images/cam0_0006.jpg
  rot_deg: 0.013652476090503273
  trans_mm: 0.2647555831224759
  reproj_rms_px: 0.31819528388510643
  repeat_mm: 0.2827111730699893
  held_out_rot_deg: 0.014512267074515363
  held_out_trans_mm: 0.3233652097822413
  held_out_reproj_rms_px: 0.4185430969838908
  held_out_z: -0.6744907594765952
- index: 7
  source:
    file: images/cam0_0007.jpg
  rot_deg: 0.03427665642314863
  trans_mm: 0.2379553386505417
  reproj_rms_px: 0.21433557055691194
  repeat_mm: 0.15011427534118857
  held_out_rot_deg: 0.03908977191102149
  held_out_trans_mm: 0.2615892862182448
  held_out_reproj_rms_px: 0.2237599528495144
  held_out_z: 0.6744907594765952
- index: 8
  source:
    file: images/cam0_0008.jpg
  rot_deg: 0.016931890528093012
  trans_mm: 0.542537157215665
  reproj_rms_px: 0.8413981433199331
  repeat_mm: 0.5197595075282826
  held_out_rot_deg: 0.02003399113585723
  held_out_trans_mm: 0.623228261099405
  held_out_reproj_rms_px: 0.9541214900833694
  held_out_z: 0.5361289409684616
- index: 9
  source:
    file: images/cam0_0009.jpg
  rot_deg: 0.027902956212811313
  trans_mm: 0.4224525103032913
  reproj_rms_px: 0.7467493573194272
  repeat_mm: 0.46511688422175235
  held_out_rot_deg: 0.031152084390676973
  held_out_trans_mm: 0.4632473963098192
  held_out_reproj_rms_px: 0.8024243104103637
  held_out_z: 0.18521844178016572
- index: 10
  source:
    file: images/cam0_0010.jpg
  rot_deg: 0.02746068875434795
  trans_mm: 0.43458642484394233
  reproj_rms_px: 0.5576603539171109
  repeat_mm: 0.36448715165697293
  held_out_rot_deg: 0.029807525731003433
  held_out_trans_mm: 0.4702145386757026
  held_out_reproj_rms_px: 0.5973375093498718
  held_out_z: 0.08560608777492847
- index: 11
  source:
    file: images/cam0_0011.jpg
  rot_deg: 0.05239111260674507
  trans_mm: 0.624112986506512
  reproj_rms_px: 0.7470419705342896
  repeat_mm: 0.5879952739034037
  held_out_rot_deg: 0.0647357717560819
  held_out_trans_mm: 0.7631975875984331
  held_out_reproj_rms_px: 0.853433643892383
  held_out_z: 1.9984319428714508
- index: 12
  source:
    file: images/cam0_0012.jpg
  rot_deg: 0.009933865602300106
  trans_mm: 0.1648594151956478
  reproj_rms_px: 0.3134993767193531
  repeat_mm: 0.18323145878034722
  held_out_rot_deg: 0.01122951038658826
  held_out_trans_mm: 0.19512208810964854
  held_out_reproj_rms_px: 0.3658527566200698
  held_out_z: -1.5580123282757492
- index: 13
  source:
    file: images/cam0_0013.jpg
  rot_deg: 0.048912503489616434
  trans_mm: 0.5929723805352184
  reproj_rms_px: 0.9496371654655937
  repeat_mm: 0.6503268327212576
  held_out_rot_deg: 0.05260281374768581
  held_out_trans_mm: 0.6478157702083129
  held_out_reproj_rms_px: 1.0366699558001868
  held_out_z: 1.3896175398507582
- index: 14
  source:
    file: images/cam0_0014.jpg
  rot_deg: 0.026638897140931296
  trans_mm: 0.501120673767012
  reproj_rms_px: 0.7105528423123809
  repeat_mm: 0.4883447096330532
  held_out_rot_deg: 0.02877502399510308
  held_out_trans_mm: 0.5682871488200909
  held_out_reproj_rms_px: 0.7702727925905727
  held_out_z: 0.33048135290190483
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
  held_out_rot_rms_deg: 0.03344088857426573
  held_out_trans_rms_mm: 0.5014117833028899
  fold_deviation:
    transform: flange_T_cam
    rot_rms_deg: 0.0056331041703105164
    rot_max_deg: 0.016083979175157147
    trans_rms_mm: 0.07225236012762973
    trans_max_mm: 0.12429613749699277
  outlier_z: 3.0
  flagged: []
  folds:
  - fold: 0
    held_out: [0]
    train_rot_rms_deg: 0.030089284846351885
    train_trans_rms_mm: 0.4338528951441895
  - fold: 1
    held_out: [1]
    train_rot_rms_deg: 0.03031470623051134
    train_trans_rms_mm: 0.4402332014518094
  - fold: 2
    held_out: [2]
    train_rot_rms_deg: 0.03030071991968596
    train_trans_rms_mm: 0.4519501126325086
  - fold: 3
    held_out: [3]
    train_rot_rms_deg: 0.02995226127333871
    train_trans_rms_mm: 0.4551658096259907
  - fold: 4
    held_out: [4]
    train_rot_rms_deg: 0.028577776551975277
    train_trans_rms_mm: 0.4521164518387358
  - fold: 5
    held_out: [5]
    train_rot_rms_deg: 0.029690996254100134
    train_trans_rms_mm: 0.41437317593394335
  - fold: 6
    held_out: [6]
    train_rot_rms_deg: 0.030340415558197824
    train_trans_rms_mm: 0.4495348054285334
  - fold: 7
    held_out: [7]
    train_rot_rms_deg: 0.02904807470843407
    train_trans_rms_mm: 0.45508774123679874
  - fold: 8
    held_out: [8]
    train_rot_rms_deg: 0.030169479093479123
    train_trans_rms_mm: 0.42539006967559845
  - fold: 9
    held_out: [9]
    train_rot_rms_deg: 0.02934552328674832
    train_trans_rms_mm: 0.4387332665482872
  - fold: 10
    held_out: [10]
    train_rot_rms_deg: 0.0294680127156309
    train_trans_rms_mm: 0.43979204111285075
  - fold: 11
    held_out: [11]
    train_rot_rms_deg: 0.025321263059119737
    train_trans_rms_mm: 0.4116562078147617
  - fold: 12
    held_out: [12]
    train_rot_rms_deg: 0.030376598523884774
    train_trans_rms_mm: 0.45586508932129194
  - fold: 13
    held_out: [13]
    train_rot_rms_deg: 0.027638615074498527
    train_trans_rms_mm: 0.4276613988442507
  - fold: 14
    held_out: [14]
    train_rot_rms_deg: 0.029652561868328212
    train_trans_rms_mm: 0.437709381850933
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
    loop_rot_rms_deg: 0.0728906347019882
    loop_trans_rms_mm: 0.6417532898755504
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.17340783996464157
        trans_mm: 1.6531268281516605
      base_T_target:
        rot_deg: 0.1598079646764926
        trans_mm: 1.0433758612660655
  - n_poses: 4
    loop_rot_rms_deg: 0.04203816596143917
    loop_trans_rms_mm: 0.5596872148558758
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.051063358083401275
        trans_mm: 0.1276120307423521
      base_T_target:
        rot_deg: 0.04622819197940986
        trans_mm: 0.4187048859702572
  - n_poses: 5
    loop_rot_rms_deg: 0.04085115364605724
    loop_trans_rms_mm: 0.5713015432406123
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.04343649179255868
        trans_mm: 0.3484033239363888
      base_T_target:
        rot_deg: 0.04471618069912007
        trans_mm: 0.3340045939103178
  - n_poses: 6
    loop_rot_rms_deg: 0.03621980629171691
    loop_trans_rms_mm: 0.5024309866086532
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.0416982420097598
        trans_mm: 0.43168558711242067
      base_T_target:
        rot_deg: 0.051660188872175127
        trans_mm: 0.3355449948664153
  - n_poses: 7
    loop_rot_rms_deg: 0.03305933924372588
    loop_trans_rms_mm: 0.47894997634451375
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.018006553460055027
        trans_mm: 0.20992861116978695
      base_T_target:
        rot_deg: 0.03532886463578706
        trans_mm: 0.25877134743549357
  - n_poses: 8
    loop_rot_rms_deg: 0.032284811528775804
    loop_trans_rms_mm: 0.4745798256081497
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.013735747833818101
        trans_mm: 0.1837543475000115
      base_T_target:
        rot_deg: 0.029065341431062142
        trans_mm: 0.39327559732012274
  - n_poses: 10
    loop_rot_rms_deg: 0.03065024310695483
    loop_trans_rms_mm: 0.4656053837702645
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.01306815078419584
        trans_mm: 0.2783123371601346
      base_T_target:
        rot_deg: 0.02392502759920157
        trans_mm: 0.5096805180067417
  - n_poses: 11
    loop_rot_rms_deg: 0.030349050408698362
    loop_trans_rms_mm: 0.4456143777018227
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.012466110023137345
        trans_mm: 0.19752640625252949
      base_T_target:
        rot_deg: 0.023042814236515073
        trans_mm: 0.3585092921609368
  - n_poses: 13
    loop_rot_rms_deg: 0.030074395732664214
    loop_trans_rms_mm: 0.44325400791868147
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.013121120458873864
        trans_mm: 0.13047664245843946
      base_T_target:
        rot_deg: 0.02164853874644126
        trans_mm: 0.2206663358252552
  - n_poses: 15
    loop_rot_rms_deg: 0.02952099585234406
    loop_trans_rms_mm: 0.4415988220305123
    error_vs_truth:
      flange_T_cam:
        rot_deg: 0.012561370478679614
        trans_mm: 0.2540368471879039
      base_T_target:
        rot_deg: 0.022373930312132747
        trans_mm: 0.24899454792351627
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
  loop_rot_rms_deg: 0.029521020489815992
  loop_trans_rms_mm: 0.44159894902772406
  reproj_rms_px: 0.6680454679526595
  repeat_positioning_mm: 0.4360340509613876
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.01256105762778388
      trans_mm: 0.2540378367259764
    base_T_target:
      rot_deg: 0.02237350967935458
      trans_mm: 0.2489974386991389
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
  loop_rot_rms_deg: 0.02952102048757904
  loop_trans_rms_mm: 0.4415989488940254
  reproj_rms_px: 0.6680454675154933
  repeat_positioning_mm: 0.4360340508828098
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012561057685070773
      trans_mm: 0.25403783683728076
    base_T_target:
      rot_deg: 0.02237350972033942
      trans_mm: 0.24899744062603196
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
  loop_rot_rms_deg: 0.029521020487804018
  loop_trans_rms_mm: 0.4415989488941865
  reproj_rms_px: 0.6680454675084824
  repeat_positioning_mm: 0.4360340508810777
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012561057676098676
      trans_mm: 0.25403783656030404
    base_T_target:
      rot_deg: 0.022373509714645322
      trans_mm: 0.2489974404568627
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
  loop_rot_rms_deg: 0.029521020487686025
  loop_trans_rms_mm: 0.4415989488947198
  reproj_rms_px: 0.6680454675114429
  repeat_positioning_mm: 0.4360340508809439
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.01256105767776738
      trans_mm: 0.2540378365806912
    base_T_target:
      rot_deg: 0.022373509716799297
      trans_mm: 0.2489974404457748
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
  loop_rot_rms_deg: 0.029521020489830067
  loop_trans_rms_mm: 0.441598948846581
  reproj_rms_px: 0.6680454672617196
  repeat_positioning_mm: 0.4360340508307381
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012561057617571512
      trans_mm: 0.25403783298137567
    base_T_target:
      rot_deg: 0.022373509669920966
      trans_mm: 0.24899743848130826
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
  loop_rot_rms_deg: 0.02952102048839883
  loop_trans_rms_mm: 0.4415989476556637
  reproj_rms_px: 0.6680454627984063
  repeat_positioning_mm: 0.43603405000213424
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012561057503458688
      trans_mm: 0.254037812773387
    base_T_target:
      rot_deg: 0.022373509601133972
      trans_mm: 0.24899744212972866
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
  loop_rot_rms_deg: 0.029521020487116002
  loop_trans_rms_mm: 0.44159894787327303
  reproj_rms_px: 0.6680454636620556
  repeat_positioning_mm: 0.43603405016431424
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.01256105756174583
      trans_mm: 0.25403781836787714
    base_T_target:
      rot_deg: 0.022373509644290586
      trans_mm: 0.2489974429090107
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
  loop_rot_rms_deg: 0.02952102048838948
  loop_trans_rms_mm: 0.4415989517668879
  reproj_rms_px: 0.6680454786375501
  repeat_positioning_mm: 0.4360340530310775
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012561058076154681
      trans_mm: 0.25403790298503465
    base_T_target:
      rot_deg: 0.022373509941448946
      trans_mm: 0.24899744793555567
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
  loop_rot_rms_deg: 0.029521020490118358
  loop_trans_rms_mm: 0.44159894903111774
  reproj_rms_px: 0.6680454679583648
  repeat_positioning_mm: 0.43603405096316394
  error_vs_truth:
    flange_T_cam:
      rot_deg: 0.012561057619905645
      trans_mm: 0.25403783657169976
    base_T_target:
      rot_deg: 0.022373509673214442
      trans_mm: 0.24899743858116996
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
    calibration.yaml: sha256:49b9e25c52188f2704299ef4e5f16bb51c7393e7d6d4cf9737dbbc9bbb34c1e3
    ground_truth.yaml: sha256:3fa31e1d2244c6cd8da2b40d9583a901d1f2750efdbcd870a51966277e8512ea
    poses.yaml: sha256:c57940392fbae80b4974755197f4536498e317a3e7a5f0400a0930d0feaacd09
