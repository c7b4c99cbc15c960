#!/usr/bin/env bash
# The README's results table, from one command:
#   bash scripts/results.sh CKPT [OUT]          (make results ARGS="CKPT")
# Runs identity, optical flow, the checkpoint's architecture with random weights, and the trained checkpoint
# on davis-mini (J&F), jhmdb-mini and BADJA (PCK) under ../shared/data (or $VIDCOLOR_DATA), then prints and
# writes OUT/results.md. Extra evaluation overrides: VIDCOLOR_EVAL_ARGS="propagator=crw".
set -euo pipefail
cd "$(dirname "$0")/.."
CKPT=${1:?usage: scripts/results.sh CKPT [OUT]}
OUT=${2:-outputs/results}
V=.venv/bin/vidcolor
[ -x "$V" ] || V=vidcolor
TASKS='tasks=[davis,jhmdb,badja]'
EXTRA=${VIDCOLOR_EVAL_ARGS:-}
mkdir -p "$OUT"
$V eval method=identity name=identity "$TASKS" progress=false hydra.run.dir="$OUT/identity" $EXTRA
$V eval method=flow name=flow-farneback "$TASKS" progress=false hydra.run.dir="$OUT/flow" $EXTRA
$V eval ckpt="$CKPT" random_weights=true name=random-weights "$TASKS" progress=false hydra.run.dir="$OUT/random" $EXTRA
$V eval ckpt="$CKPT" name=trained "$TASKS" progress=false hydra.run.dir="$OUT/trained" $EXTRA
PY=.venv/bin/python; [ -x "$PY" ] || PY=python3
$PY scripts/results_table.py "$OUT/identity" "$OUT/flow" "$OUT/random" "$OUT/trained" | tee "$OUT/results.md"
PY=.venv/bin/python; [ -x "$PY" ] || PY=python3
$PY scripts/compare_plots.py "$OUT" "$OUT/flow" "$OUT/identity" "$OUT/random" "$OUT/trained"
