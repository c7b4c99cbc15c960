# Data-parallel on one or more nodes: data.batch_size is PER PROCESS (paper: 32 in total, e.g. 8 x 4 GPUs).
defaults:
  - gpu
  - _self_
strategy: ddp
devices: 4
num_nodes: 1              # > 1 on SLURM: add launcher=submitit_slurm (tasks per node = devices)
sync_batchnorm: true      # BatchNorm statistics over the whole batch, as on one device
