# Where runs write, relative to the working directory: outputs/<command>/<date>_<time> (e.g. outputs/train/...).
# The process does not chdir (Hydra 1.3 default).
run:
  dir: outputs/${hydra.job.name}/${now:%Y-%m-%d}_${now:%H-%M-%S}
sweep:
  dir: multirun/${hydra.job.name}/${now:%Y-%m-%d}_${now:%H-%M-%S}
  subdir: ${hydra.job.num}
job:
  chdir: false
callbacks:
  run_dir:                 # the run folder made and checked before Hydra's mkdir: one line if it cannot be made
    _target_: vidcolor.cli.guards.RunDirCheck
