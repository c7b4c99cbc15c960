#!/usr/bin/env bash
# Score one checkpoint on davis-tune (the sequences kept for CHOOSING settings; never report them as results)
# under the propagator presets given, as one Hydra multirun: outputs/study/tune_<name>/sweep_table.md.
#   bash scripts/tune_eval.sh outputs/study/base/checkpoints/last.ckpt base [paper,local] [extra overrides...]
set -euo pipefail
cd "$(dirname "$0")/.."
ckpt=$1; name=$2; presets=${3:-paper,local}; shift $(( $# < 3 ? $# : 3 ))
VIDCOLOR=${VIDCOLOR:-.venv/bin/vidcolor}
$VIDCOLOR eval -m ckpt="$ckpt" "davis.root=\${paths.data_dir}/davis-tune" davis.overlays=false progress=false \
    name="$name" propagator="$presets" hydra.sweep.dir="outputs/study/tune_$name" "$@" > "outputs/study/tune_$name.log" 2>&1
cat "outputs/study/tune_$name/sweep_table.md"
