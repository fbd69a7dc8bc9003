schema: handeye/poseset/1
frames: &f [*f]
