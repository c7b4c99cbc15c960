#!/usr/bin/env bash
# Install vidcolor from a wheel into a fresh venv outside the checkout and run the README's quick start and the
# commands there: the configs and the shipped model must come from the wheel (package data), not the checkout.
#   bash scripts/wheel_check.sh [WORK_DIR]        (default: a new temporary folder; kept, its path printed)
# Offline: the wheel is built without build isolation, installed without dependencies; the dependencies (torch,
# Hydra, ...) come from the Python running this script (its site-packages, added by one .pth file), which is why
# its own vidcolor (an editable checkout install) must not be importable in the new venv, and is checked not to be.
set -euo pipefail
REPO=$(cd "$(dirname "$0")/.." && pwd)
PY=${PYTHON:-$REPO/.venv/bin/python}
[ -x "$PY" ] || PY=python3
WORK=${1:-$(mktemp -d /tmp/vidcolor-wheel.XXXXXX)}
mkdir -p "$WORK"
WORK=$(cd "$WORK" && pwd)
case "$WORK" in "$REPO"*) echo "wheel_check: WORK_DIR must lie outside the checkout" >&2; exit 2;; esac
rm -rf "$WORK/dist" "$WORK/venv" "$WORK/run"

echo "== build the wheel (no build isolation, no network)"
(cd "$REPO" && "$PY" -m pip wheel -q --no-deps --no-build-isolation -w "$WORK/dist" .)
WHEEL=$(ls "$WORK"/dist/vidcolor-*.whl)
echo "   $WHEEL"

echo "== a fresh venv outside the checkout, vidcolor from the wheel (not editable)"
"$PY" -m venv "$WORK/venv"
V=$WORK/venv/bin
"$V/python" -m pip install -q --no-deps --no-index "$WHEEL"
DEPS=$("$PY" -c "import os, torch; print(os.path.dirname(os.path.dirname(torch.__file__)))")
SITE=$("$V/python" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
echo "$DEPS" > "$SITE/vidcolor_check_deps.pth"      # torch, Hydra, ... from $PY (a path line: its .pth files unread)

echo "== run from $WORK/run (user data: a copy of the bundled sample; nothing else of the checkout)"
mkdir -p "$WORK/run/assets"
cp -r "$REPO/assets/sample" "$WORK/run/assets/sample"
cd "$WORK/run"
unset PYTHONPATH VIDCOLOR_MODEL VIDCOLOR_ROOT
"$V/python" - "$REPO" <<'PY'
import sys
from pathlib import Path

import vidcolor
from vidcolor import resources

repo = Path(sys.argv[1])
where = Path(vidcolor.__file__).resolve()
assert repo not in where.parents, f"vidcolor imported from the checkout: {where}"
assert Path(resources.conf_dir()).is_relative_to(where.parent), resources.conf_dir()
assert Path(resources.shipped_model(required=True)).is_relative_to(where.parent), resources.shipped_model()
assert Path(resources.sample_dir()).is_relative_to(where.parent), resources.sample_dir()   # the quick start's
print(f"   vidcolor {vidcolor.__version__} from {where.parent}")
print(f"   configs {resources.conf_dir()}")
print(f"   model   {resources.shipped_model()}")
print(f"   sample  {resources.sample_dir()}")
PY

echo "== the README's quick start"
"$V/python" - "$REPO/README.md" > quickstart.py <<'PY'
import re
import sys

text = open(sys.argv[1]).read()
print(re.search(r"```python\n(.*?)```", text, re.S).group(1))
PY
cat quickstart.py
echo "-- output:"
"$V/python" quickstart.py
echo "-- masks it wrote:"
ls outputs/quickstart outputs/quickstart/masks | head -8
echo "   ... $(ls outputs/quickstart/masks | wc -l) masks"

echo "== the commands"
SEQ=assets/sample/davis/JPEGImages/480p/dog
MASK=assets/sample/davis/Annotations/480p/dog/00000.png
echo '[{"name": "a", "x": 330, "y": 150}]' > points.json
"$V/vidcolor" --help | head -3
"$V/vidcolor" track video=$SEQ mask=$MASK out=outputs/track max_frames=8
"$V/vidcolor" track-points video=$SEQ points=points.json out=outputs/points max_frames=8 adapt=none
"$V/vidcolor" colorize video=$SEQ out=outputs/colorize max_frames=8 max_side=240 progress=false
"$V/vidcolor" embed-pca video=$SEQ out=outputs/pca max_frames=4 max_side=240 progress=false
"$V/vidcolor" eval tasks=[davis] davis.root=assets/sample/davis davis.overlays=false adapt=none hydra.run.dir=outputs/eval \
  2>&1 | grep -iE "J&F|propagator" | head -3
"$V/vidcolor" track video=missing.mp4 mask=$MASK out=outputs/bad 2>&1 | tail -1 || true

echo "== the same masks from the checkout"
(cd "$REPO" && PYTHONPATH="$REPO/src" "$PY" -m vidcolor.cli.main track video="$WORK/run/$SEQ" \
  mask="$WORK/run/$MASK" out="$WORK/run/outputs/track_checkout" max_frames=8 > /dev/null 2>&1)
cmp <(cd outputs/track/masks && sha256sum *.png) <(cd outputs/track_checkout/masks && sha256sum *.png)
echo "   wheel and checkout: identical masks ($(ls outputs/track/masks | wc -l) frames)"
echo "wheel_check: ok ($WORK)"
