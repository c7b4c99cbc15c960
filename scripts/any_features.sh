#!/usr/bin/env bash
# One table for any features: each embedder scored under the paper, crw and dino presets on every reported set
# (DAVIS J&F on davis-mini, JHMDB-mini and BADJA PCK), as Hydra multiruns (each writes its sweep_table.md/.csv and
# sweep_plot.png), then one table and one plot over all of them:
#   bash scripts/any_features.sh [OUT] [EMBEDDER ...]
# EMBEDDER: identity (the first frame's labels copied to every frame: no features, one run, the reference every row
# must beat; its one job in OUT/identity/0), shipped, random, vit-s8, vit-s16, dinov2-s14; default: identity shipped random vit-s8 dinov2-s14.
# Extra evaluation overrides for every run: VIDCOLOR_EVAL_ARGS="davis.sequences=[dog]" (e.g. a smaller scope);
# the sets: VIDCOLOR_TASKS='[jhmdb]' (default [davis,jhmdb,badja]).
# The features are scored as they are: adapt=none for every run (the shipped model's stored preset would otherwise
# train it on each video's first mask, and the random weights with it: no longer the floor the table needs).
# Writes OUT/<embedder>/ (the multiruns), OUT/any_features.md and OUT/any_features.png. One embedder by hand:
#   vidcolor eval -m propagator=paper,crw,dino 'tasks=[davis,jhmdb,badja]' embedder=vit embedder.path=DIR
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-outputs/any_features}
shift || true
EMBEDDERS=("$@")
[ ${#EMBEDDERS[@]} -gt 0 ] || EMBEDDERS=(identity shipped random vit-s8 dinov2-s14)
V=.venv/bin/vidcolor; [ -x "$V" ] || V=vidcolor
PY=.venv/bin/python; [ -x "$PY" ] || PY=python3
EXTRA=${VIDCOLOR_EVAL_ARGS:-}
TASKS=${VIDCOLOR_TASKS:-[davis,jhmdb,badja]}
mkdir -p "$OUT"
for E in "${EMBEDDERS[@]}"; do
  PRESETS=paper,crw,dino NAME="$E-\${hydra:runtime.choices.propagator}"
  case "$E" in
    identity) ARGS=(method=identity); PRESETS=paper NAME=identity ;;  # no features, no propagator: one job
    shipped) ARGS=() ;;                                            # the shipped model (its stored preset overridden)
    random) ARGS=(random_weights=true) ;;                          # its architecture, random weights
    vit-s8|vit-s16|dinov2-s14)
      $PY scripts/random_vit.py --arch "$E" "$OUT/configs/$E" >/dev/null
      ARGS=(embedder=vit "embedder.path=$OUT/configs/$E" embedder.random_init=true) ;;
    *) echo "any_features.sh: unknown embedder $E (identity shipped random vit-s8 vit-s16 dinov2-s14)" >&2; exit 2 ;;
  esac
  # shellcheck disable=SC2086
  $V eval -m "propagator=$PRESETS" "tasks=$TASKS" adapt=none "${ARGS[@]}" "name=$NAME" progress=false \
    davis.overlays=false "hydra.sweep.dir=$OUT/$E" $EXTRA
done
RUNS=()
for E in "${EMBEDDERS[@]}"; do for J in "$OUT/$E"/[0-9]*; do RUNS+=("$J"); done; done
$PY scripts/results_table.py --plot "$OUT/any_features.png" "${RUNS[@]}" | tee "$OUT/any_features.md"
