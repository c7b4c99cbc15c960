#!/usr/bin/env bash
# The GPU check, in one call of at most 8 minutes on a machine with one GPU and 16 cores that reaches nothing and
# has torch, lightning, torchmetrics, opencv and numpy (docs/GPU.md). It writes OUT/device_check.md (and .json):
# pytest -m cuda, the training throughput of experiment=paper (fp32, bf16-mixed, + channels_last, + compile), the
# loader's clips/s with 16 workers on the prepared kinetics-mini, a short real run, its `vidcolor eval` on a cut of
# davis-mini, and its checkpoint loaded on the CPU.
#
# 1. Here, beforehand (network and ../shared/data): the wheels the GPU machine lacks and the data that travels,
#    into .device/ (git-ignored, ~60 MiB: carry it):
#        bash scripts/device_check.sh --stage
#    It runs `pip wheel` / `pip download` for hydra-core, omegaconf, antlr4-python3-runtime (a pure-Python wheel
#    built here), PyAV and Pillow into .device/wheels (DEVICE_PYTHON=3.X: wheels for that Python; DEVICE_WHEELS_EXTRA
#    adds more, e.g. matplotlib, which `vidcolor eval` draws its plots with), and `scripts/device_check.py stage`:
#    kinetics-mini through `vidcolor prepare-videos` (crf DEVICE_CRF=23), 3 davis-mini sequences x 12 frames, and
#    the color bins fitted here.
# 2. There, in one call carrying .device:   bash scripts/device_check.sh [--out DIR]   (default outputs/device_check)
#    The wheels are installed offline (pip --no-index) when their modules are missing.
# CPU mode (tiny sizes, well under a minute; tests/test_device_check.py runs it in the default suite):
#        bash scripts/device_check.sh --cpu --out DIR
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
DEVICE_DIR=${DEVICE_DIR:-.device}
MODE=cuda
OUT=outputs/device_check
while [ $# -gt 0 ]; do
  case "$1" in
    --stage) MODE=stage ;;
    --cpu) MODE=cpu ;;
    --out) OUT=$2; shift ;;
    *) echo "device_check.sh: unknown argument $1 (use --stage, --cpu, --out DIR)" >&2; exit 2 ;;
  esac
  shift
done
export PYTHONPATH="$PWD/src${PYTHONPATH:+:$PYTHONPATH}"

if [ "$MODE" = stage ]; then
  WHEELS="$DEVICE_DIR/wheels"
  mkdir -p "$WHEELS"
  PYV=${DEVICE_PYTHON:-$($PY -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')}
  $PY -m pip wheel -q --no-deps -w "$WHEELS" hydra-core==1.3.8 omegaconf==2.3.1 antlr4-python3-runtime==4.9.3
  $PY -m pip download -q --no-deps --only-binary=:all: --python-version "$PYV" \
    --platform manylinux_2_28_x86_64 --platform manylinux2014_x86_64 --platform manylinux_2_17_x86_64 \
    -d "$WHEELS" av==18.1.1 pillow ${DEVICE_WHEELS_EXTRA:-}
  $PY scripts/device_check.py stage "$DEVICE_DIR/data"
  du -sh "$DEVICE_DIR"
  exit 0
fi

if [ "$MODE" = cuda ] && ! $PY -c 'import hydra, omegaconf, av, PIL' 2>/dev/null; then
  $PY -m pip install -q --no-index --find-links "$DEVICE_DIR/wheels" hydra-core omegaconf av pillow \
    ${DEVICE_WHEELS_EXTRA:-}
fi
if [ "$MODE" = cpu ]; then
  DATA="$OUT/data"
  $PY scripts/device_check.py stage "$DATA" --quick
else
  DATA="$DEVICE_DIR/data"
fi
exec $PY scripts/device_check.py run --mode "$MODE" --data "$DATA" --out "$OUT"
