# @package _global_
# SLURM through hydra-submitit-launcher (pip install vidcolor[cluster]); one task per GPU, Lightning reads SLURM's env:
#   vidcolor train -m experiment=paper trainer=ddp trainer.devices=4 trainer.num_nodes=2 launcher=submitit_slurm
defaults:
  - override /hydra/launcher: submitit_slurm

hydra:
  launcher:
    nodes: ${trainer.num_nodes}
    tasks_per_node: ${trainer.devices}
    gpus_per_node: ${trainer.devices}
    cpus_per_task: 8
    mem_gb: 64
    timeout_min: 4320
    partition: null
    submitit_folder: ${hydra.sweep.dir}/.submitit/%j
