#!/usr/bin/env bash
# J&F against the number of annotated frames (issue 30; docs/annotations.md): the shipped model with each choice of
# frames (suggest, uniform, worst), the identity and flow baselines with the pointer's frames, K = 1 .. KMAX rounds
# in one run each, then the table and the plot.
#   bash scripts/annotation_study.sh [ROOT] [OUT] [KMAX] [CHOICES]
#   ROOT: a DAVIS root (../shared/data/davis-mini: the reported figures; davis-tune to choose settings)
#   CHOICES: "suggest uniform worst" (default) or a subset; BASELINES=0 leaves out identity and flow.
set -euo pipefail
ROOT=${1:-../shared/data/davis-mini}
OUT=${2:-outputs/annotations/$(basename "$ROOT")}
KMAX=${3:-5}
CHOICES=${4:-suggest uniform worst}
BASELINES=${BASELINES:-1}
VIDCOLOR=${VIDCOLOR:-vidcolor}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} MKL_NUM_THREADS=${MKL_NUM_THREADS:-1}
common=("tasks=[davis]" "davis.root=$ROOT" "davis.overlays=false" "progress=false" "davis.annotations=$KMAX")
runs=()
for choice in $CHOICES; do
  "$VIDCOLOR" eval "${common[@]}" "davis.annotation_choice=$choice" name="pointer-$choice" \
    "hydra.run.dir=$OUT/pointer-$choice"
  runs+=("pointer-$choice=$OUT/pointer-$choice")
  if [ "$BASELINES" = 1 ]; then
    for method in identity flow; do
      "$VIDCOLOR" eval "${common[@]}" method=$method name="$method-$choice" \
        "davis.annotation_frames=$OUT/pointer-$choice/davis/annotated_frames.json" "hydra.run.dir=$OUT/$method-$choice"
      runs+=("$method-$choice=$OUT/$method-$choice")
    done
  fi
done
ks=$(seq 1 "$KMAX" | tr '\n' ' ')
python scripts/annotation_table.py "$OUT" "${runs[@]}" --ks $ks
