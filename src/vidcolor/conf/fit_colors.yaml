# vidcolor fit-colors [root=DIR] [k=16] [out=PATH.npy]
#   The k-means color bins of Sec. 3.4 (16 clusters of Lab ab) from random training clips of <root>/<split>/<class>/
#   <video>; writes <out> (K 2 float32, a b) and <out minus .npy>.png (the bins' colors at L=60, left to right).
#   Pass the result to training with colors.path=<out>.
defaults:
  - paths: default
  - data: kinetics_mini    # the training clips' settings (data.*): the bins are fitted on clips made as they are
  - hydra: default
  - _self_

root: ${data.root}
split: ${data.split}
k: 16                    # num_colors
clips: 200               # random training clips sampled
pixels_per_clip: 1000    # ab values drawn per clip, at the feature resolution
seed: 0
# the clips as the training pipeline makes them (data=..., or data.size=... as for the training run)
num_frames: ${data.num_frames}
fps: ${data.fps}
size: ${data.size}
stride: 8                 # ab averaged over stride x stride cells: the net's output stride (EmbeddingNet.stride)
folder_fps: 30.0
cache_dir: null          # where the video index is cached (default: $XDG_CACHE_HOME/vidcolor, never the data root)
out: ${paths.output_dir}/centroids.npy
