# @package _global_
# About a minute on 2 CPU cores: a narrow net on kinetics-mini at 128x128; writes centroids and last.ckpt.
defaults:
  - override /data: kinetics_mini
  - override /trainer: cpu

data:
  size: 128
  batch_size: 2
  num_workers: 0
  clips_per_epoch: 40     # one epoch = the 20 steps, so validation (val/loss, val/acc) runs once at the end
model:
  net:
    dim: 64
    backbone_channels: 32
    head_channels: 32
trainer:
  max_steps: 20
  log_every_n_steps: 5
callbacks:
  model_checkpoint:
    every_n_train_steps: 10
  snapshots:
    every_n_train_steps: 20
