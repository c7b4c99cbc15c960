# @package _global_
# The paper's training (Sec. 4.4 and Appendix B) on one GPU. Its other settings are already the defaults of
# data/kinetics.yaml and model/colorization.yaml: 4 frames of 256x256 at 6 fps, batch 32, Adam with lr 1e-3 for
# 60k iterations then 1e-4 (MultiStepLR per step), Gaussian random init, 16 color clusters, 3 reference frames.
defaults:
  - override /trainer: gpu

trainer:
  max_steps: 400000
data:                     # speed only (the same clips and batches): the colour work on the GPU, pinned batches
  color_on_device: true
  pin_memory: true
