- parent: base
  child: cam
  translation_m: [1, 2]
  quat_xyzw: [0, 0, 0, 2]
