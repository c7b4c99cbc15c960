_target_: lightning.pytorch.Trainer
default_root_dir: ${paths.output_dir}
accelerator: cpu
devices: 1
num_nodes: 1
precision: 32-true        # trainer.precision=bf16-mixed on GPUs that have it (the loss itself runs in float32)
max_steps: 400000         # iterations (Sec. 4.4); epochs are the datamodule's clips per epoch
max_epochs: null
log_every_n_steps: 50
check_val_every_n_epoch: 1
num_sanity_val_steps: 0
deterministic: false
use_distributed_sampler: false  # the training sampler shards itself over ranks and resumes exactly (data.loader.EpochSampler)
speed:                    # vidcolor.lit.speed.DeviceSpeed: speed-only options applied to the net (trainer=gpu sets them)
  channels_last: false
  compile: false
  compile_mode: null
  compile_backend: inductor
