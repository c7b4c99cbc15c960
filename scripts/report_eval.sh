#!/usr/bin/env bash
# Report one study checkpoint on the REPORTING data (davis-mini J&F, BADJA PCK) at the setting chosen on davis-tune
# (the paper preset at T 0.05 = propagator=cpu_track unless told otherwise): outputs/study/report_<name>/.
#   bash scripts/report_eval.sh outputs/study/radius6/checkpoints/step_0001200.ckpt radius6_1200 [overrides...]
set -euo pipefail
cd "$(dirname "$0")/.."
ckpt=$1; name=$2; shift 2
VIDCOLOR=${VIDCOLOR:-.venv/bin/vidcolor}
out=outputs/study/report_$name
$VIDCOLOR eval ckpt="$ckpt" name="$name" 'tasks=[davis,badja]' propagator=cpu_track davis.overlays=false \
    progress=false hydra.run.dir="$out" "$@" > "$out.log" 2>&1
.venv/bin/python - "$out" <<'PY'
import json, sys
s = json.load(open(f"{sys.argv[1]}/summary.json"))
d, b = s["tasks"].get("davis", {}), s["tasks"].get("badja", {})
print(f"{sys.argv[1]}: davis-mini J&F {100 * d['J&F-Mean']:.1f} (J {100 * d['J-Mean']:.1f}, F {100 * d['F-Mean']:.1f}), "
      f"BADJA PCK@0.2 {100 * b.get('pck@0.2', float('nan')):.1f}")
PY
