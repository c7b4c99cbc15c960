# @package _global_
# The shipped recipe (cpu_track) on kinetics-mini WITHOUT the 10 davis-tune videos: a model that has never seen the
# sequences settings are chosen on (docs/adapt_study.md). Same color bins as the motion study's reference
# (colors.path=assets/study/motion/centroids_seed0.npy), so the videos are the only difference.
#   vidcolor train experiment=cpu_track_unseen colors.path=assets/study/motion/centroids_seed0.npy \
#       hydra.run.dir=outputs/study6/unseen
defaults:
  - cpu_track

data:
  exclude_videos: [car-turn, hockey, kite-walk, lucia, motocross-bumps, rhino, stroller, surf, swing, tennis]
