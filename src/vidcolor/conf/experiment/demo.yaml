# @package _global_
# `make demo`: a few minutes on 2 CPU cores on the bundled real sample (assets/sample/kinetics, 4 DAVIS-2016
# train videos, CC BY-NC): a narrow net at 128x128. Point it elsewhere with data.root=... (e.g. kinetics-mini).
defaults:
  - override /data: kinetics
  - override /trainer: cpu

data:
  root: ${paths.sample_dir}/kinetics
  size: 128
  batch_size: 4
  num_workers: 1
  clips_per_epoch: 400
model:
  net:
    dim: 64
    backbone_channels: 64
    head_channels: 64
trainer:
  max_steps: 300
  log_every_n_steps: 10
callbacks:
  model_checkpoint:
    every_n_train_steps: 100
  snapshots:
    every_n_train_steps: 300
