#!/usr/bin/env bash
# `make demo`: the whole pipeline on both sample sessions, into OUT (default out/).
# detect -> filter -> solve -> evaluate (against the simulator's ground truth) -> grasp.
set -euo pipefail
HANDEYE=${HANDEYE:-.venv/bin/handeye}
OUT=${1:-out}

run() {  # name recording ground_truth objects grasp-workspace-options...
  local name=$1 rec=$2 truth=$3 objects=$4
  shift 4
  local d=sample_data/$name o=$OUT/$name
  mkdir -p "$o"
  echo; echo "=== $name: detect";   "$HANDEYE" detect "$d/$rec" -o "$o/detections.yaml"
  echo "=== $name: filter";         "$HANDEYE" filter "$o/detections.yaml" -o "$o/poses.yaml"
  echo "=== $name: solve";          "$HANDEYE" solve "$o/poses.yaml" -o "$o/calibration.yaml" --export ros
  echo "=== $name: evaluate";       "$HANDEYE" evaluate "$o/calibration.yaml" "$o/poses.yaml" -o "$o/report.yaml" \
                                        --ground-truth "$d/$truth" --solvers all
  echo "=== $name: grasp";          "$HANDEYE" grasp "$o/calibration.yaml" "$d/$objects" -o "$o/targets.yaml" "$@"
}

"$HANDEYE" --version
# the parallel robot's cylinder comes with the recording (through the pose set)
run e2h_parallel4 session.mcap session.ground_truth.yaml session.objects.yaml --workspace "$OUT/e2h_parallel4/poses.yaml"
# the arm's reach, as a box in its base frame
run eih_arm6_stereo session session/ground_truth.yaml session/objects.yaml --workspace-box-mm 200,800,-500,500,-50,700
# intrinsics then hand-eye from one recording: the rig calibrated from the session's own views
o=$OUT/eih_arm6_stereo_own_intrinsics
mkdir -p "$o"
echo; echo "=== eih_arm6_stereo: intrinsics from the recording, then detect, filter, solve with them"
"$HANDEYE" intrinsics sample_data/eih_arm6_stereo/session -o "$o/cameras.yaml" --coverage "$o/coverage.png"
"$HANDEYE" detect sample_data/eih_arm6_stereo/session --intrinsics "$o/cameras.yaml" -o "$o/detections.yaml"
"$HANDEYE" filter "$o/detections.yaml" -o "$o/poses.yaml"
"$HANDEYE" solve "$o/poses.yaml" -o "$o/calibration.yaml"
echo; echo "reports (YAML + Markdown), plots (PNG) and ROS launch files are in $OUT/"
