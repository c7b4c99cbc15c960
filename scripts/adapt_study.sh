#!/usr/bin/env bash
# The adaptation study's rows (docs/adapt_study.md): each row one `vidcolor eval` of CKPT on davis-tune (the
# choosing set, all 10 sequences) at propagator=cpu_track with the row's adapt overrides, into
# outputs/study6/<prefix><name>/; rows run in two lanes at once (one per core), 1 torch thread each.
#   bash scripts/adapt_study.sh CKPT PREFIX 'name1:adapt=first_mask adapt.steps=25' 'name2:adapt=none' ...
#   (a '--' among the rows: those before it are one lane, those after it the other)
# then: python scripts/adapt_table.py outputs/study6  (the table and the plot)
set -euo pipefail
cd "$(dirname "$0")/.."
ckpt=$1; prefix=$2; shift 2
VIDCOLOR=${VIDCOLOR:-.venv/bin/vidcolor}
ROOT=${ROOT:-davis-tune}
mkdir -p outputs/study6
row() {  # name:overrides
  local name=${1%%:*} over=${1#*:} dir="outputs/study6/$prefix${1%%:*}"
  if [ -f "$dir/summary.json" ]; then echo "$prefix$name: done before"; return; fi
  # shellcheck disable=SC2086
  OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 $VIDCOLOR eval ckpt="$ckpt" "davis.root=\${paths.data_dir}/$ROOT" \
      davis.overlays=false progress=false name="$prefix$name" propagator=cpu_track hydra.run.dir="$dir" $over \
      > "$dir.log" 2>&1 && echo "$prefix$name: $(grep -o 'J&F-Mean [0-9.]*' "$dir.log" | tail -1)" \
      || echo "$prefix$name: FAILED (see $dir.log)"
}
lane() { for r in "$@"; do row "$r"; done; }
# a row '--' splits the rows into the two lanes as given; else they alternate
rows=("$@"); a=(); b=(); split=0
for r in "${rows[@]}"; do [ "$r" = "--" ] && split=1; done
for i in "${!rows[@]}"; do
  r=${rows[$i]}; [ "$r" = "--" ] && { split=2; continue; }
  if (( split == 2 )) || { (( split == 0 )) && (( i % 2 == 1 )); }; then b+=("$r"); else a+=("$r"); fi
done
lane "${a[@]}" & lane "${b[@]+"${b[@]}"}" & wait
