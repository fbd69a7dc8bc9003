schema: handeye/poseset/1
configuration: eye_in_hand
configuration: eye_to_hand
