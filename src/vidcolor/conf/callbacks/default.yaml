# last.ckpt every `every_n_train_steps` (the resume point, written atomically) + kept snapshots + logging.
model_checkpoint:
  _target_: vidcolor.lit.checkpointing.RoleCheckpoint   # ModelCheckpoint + a role in its state key (the two may share a period)
  role: last
  dirpath: ${paths.output_dir}/checkpoints
  filename: "step_{step:07d}"
  auto_insert_metric_name: false
  every_n_train_steps: 1000
  save_top_k: 0             # no numbered files from this one: only last.ckpt
  save_last: true
  enable_version_counter: false   # always last.ckpt (never last-v1.ckpt): the one resume point of the run dir
  save_on_train_epoch_end: false
snapshots:
  _target_: vidcolor.lit.checkpointing.RoleCheckpoint
  role: snapshots
  dirpath: ${paths.output_dir}/checkpoints
  filename: "step_{step:07d}"
  auto_insert_metric_name: false
  every_n_train_steps: 20000
  save_top_k: -1            # keep every snapshot (20 for the paper's 400k steps)
  save_last: false
  save_on_train_epoch_end: false
progress_bar:
  _target_: lightning.pytorch.callbacks.TQDMProgressBar
  refresh_rate: 10
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: step
data_counts:                # videos used / skipped, clip decodes replaced: logged at start, every epoch and at the end
  _target_: vidcolor.lit.callbacks.DataCounts
