# vidcolor fit-colors [root=DIR] [k=16] [out=PATH.npy]
#   The k-means color bins of Sec. 3.4 (16 clusters of Lab ab) from random training clips of <root>/<split>/<class>/
#   <video>; writes <out> (K 2 float32, a b) and <out minus .npy>.png (the bins' colors at L=60, left to right).
#   Pass the result to training with colors.path=<out>.
defaults:
  - paths: default
  - hydra: default
  - _self_

root: ${paths.data_dir}/kinetics-mini
split: train
k: 16                    # num_colors
clips: 200               # random training clips sampled
pixels_per_clip: 1000    # ab values drawn per clip, at the feature resolution
seed: 0
# the clips as the training pipeline makes them (keep equal to data.* of the training run)
num_frames: 4
fps: 6.0
size: 256
stride: 8
folder_fps: 30.0
cache_dir: null          # where the video index is cached (default: <root>/.vidcolor_index.json)
out: ${paths.output_dir}/centroids.npy
