defaults:
  - cpu
  - _self_
accelerator: gpu
devices: 1
benchmark: true           # fixed input size: let cuDNN pick its kernels once
