# The 36 real videos of <paths.data_dir>/kinetics-mini (../shared/data beside the repository): small runs and tests.
defaults:
  - kinetics
  - _self_
root: ${paths.data_dir}/kinetics-mini
num_workers: 1
