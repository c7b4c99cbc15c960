# @package _global_
# The paper's training (Sec. 4.4): 4 frames of 256x256 at 6 fps, batch 32, Adam, lr 1e-3 for 60k iterations then
# 1e-4, 400k iterations, Gaussian random init, 16 color clusters.
defaults:
  - override /trainer: gpu

data:
  size: 256
  batch_size: 32
model:
  optimizer:
    lr: 0.001
  scheduler:
    milestones: [60000]
    gamma: 0.1
colors:
  k: 16
trainer:
  max_steps: 400000
