#!/usr/bin/env bash
# make demo: train briefly on real video, then track, score, colorize and draw pictures.
#   VIDCOLOR_DEMO_VIDEOS  training videos (Kinetics-style root)   default: assets/sample/kinetics (bundled)
#   VIDCOLOR_DEMO_DAVIS   DAVIS-2017-layout root to track/score   default: assets/sample/davis (bundled)
#   extra arguments are passed to `vidcolor train` (e.g. trainer.max_steps=100)
set -euo pipefail
cd "$(dirname "$0")/.."
V=.venv/bin/vidcolor
VIDEOS=${VIDCOLOR_DEMO_VIDEOS:-assets/sample/kinetics}
DAVIS=${VIDCOLOR_DEMO_DAVIS:-assets/sample/davis}
OUT=${VIDCOLOR_DEMO_OUT:-outputs/demo}
rm -rf "$OUT"

echo "== 1/4 train (experiment=demo) on $VIDEOS"
$V train experiment=demo data.root="$VIDEOS" hydra.run.dir="$OUT/train" "$@"
CKPT=$OUT/train/checkpoints/last.ckpt

echo "== 2/4 track and score DAVIS segments on $DAVIS: trained net, random weights, identity"
$V eval ckpt="$CKPT" name=trained davis.root="$DAVIS" hydra.run.dir="$OUT/eval_trained"
$V eval ckpt=random +net.backbone_channels=64 +net.head_channels=64 name=random davis.root="$DAVIS" \
  hydra.run.dir="$OUT/eval_random"
$V eval method=identity davis.root="$DAVIS" hydra.run.dir="$OUT/eval_identity"
echo "   ... and the shipped model (assets/models/cpu_track: no ckpt given), at its davis-tune setting"
echo "   (its own tracker here: adapt=none; the track below runs its default, adapting to the first mask first)"
$V eval name=shipped propagator=cpu_track adapt=none davis.root="$DAVIS" hydra.run.dir="$OUT/eval_shipped"

SEQ=$(head -n 1 "$DAVIS/ImageSets/2017/val.txt")
echo "== 3/4 colorize $SEQ from its first frame, and the embedding PCA"
$V colorize video="$DAVIS/JPEGImages/480p/$SEQ" ckpt="$CKPT" out="$OUT/colorize"
$V embed-pca video="$DAVIS/JPEGImages/480p/$SEQ" ckpt="$CKPT" out="$OUT/pca"
$V embed-pca video="$DAVIS/JPEGImages/480p/$SEQ" out="$OUT/pca_shipped"
$V track video="$DAVIS/JPEGImages/480p/$SEQ" mask="$DAVIS/Annotations/480p/$SEQ/00000.png" out="$OUT/track_shipped"

echo "== 4/4 results"
.venv/bin/python scripts/results_table.py "$OUT"/eval_* | tee "$OUT/results.md"
echo
echo "pictures: $OUT/eval_trained/davis/overlays/*.png, $OUT/eval_*/davis/j_over_time.png,"
echo "          $OUT/colorize/strip.png, $OUT/colorize/colorized.mp4, $OUT/pca/pca_strip.png,"
echo "          shipped model: $OUT/track_shipped/strip.png + overlay.mp4, $OUT/pca_shipped/pca_strip.png"
