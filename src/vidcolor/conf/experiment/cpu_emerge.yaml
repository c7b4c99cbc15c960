# @package _global_
# Does tracking emerge at CPU scale? (issue: a real small-scale experiment.) Trains on the 36 real videos of
# kinetics-mini in about an hour on 2 CPU cores (~2 s an iteration); evaluate on davis-mini / jhmdb-mini / BADJA (disjoint videos).
# What differs from the paper (experiment=paper), and why:
#   - a 4x narrower net (ResNet-18 stage widths 16/16/32/64, 3D head 64 channels; same depth, same dilations,
#     D = 64): ~16x fewer FLOPs, the only way to take thousands of steps here;
#   - batch 8 instead of 32, and 1500 iterations instead of 400k (no lr drop: it would come at 60k);
#   - 36 videos instead of Kinetics' 300k, so random resized crops + flips (same for all 4 frames) are on.
# Everything else is the paper's: 4 gray frames at 6 fps, 256x256, 3 references + 1 target, 16 k-means bins,
# quantized cross-entropy (Eq. 3), Adam lr 1e-3, Gaussian init.
defaults:
  - override /data: kinetics_mini
  - override /trainer: cpu

data:
  size: 256
  batch_size: 8
  num_workers: 1
  clips_per_epoch: 4000     # 500 iterations an "epoch" (validation period)
  augment: true
model:
  net:
    dim: 64
    backbone_channels: 64
    head_channels: 64
trainer:
  max_steps: 1500
  log_every_n_steps: 20
callbacks:
  model_checkpoint:
    every_n_train_steps: 250
  snapshots:
    every_n_train_steps: 1000
