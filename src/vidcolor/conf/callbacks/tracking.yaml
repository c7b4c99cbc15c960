# default callbacks + tracking validation through the shared propagator (conf/propagator/<preset>):
#   vidcolor train callbacks=tracking [callbacks.davis_val.every_n_epochs=5]
# Logs val/davis/{J,F,JF} and val/jhmdb/pck@0.1, @0.2; roots default to the real data beside the repository.
defaults:
  - default
  - _self_

davis_val:
  _target_: vidcolor.lit.callbacks.DavisValidation
  root: ${paths.data_dir}/davis-mini
  sequences: null          # null = the whole ImageSets/2017/<split>.txt
  split: val
  max_frames: 30           # first N frames of each sequence (null = all): keeps validation affordable
  every_n_epochs: 1
  on_start: true           # also score the random init, the no-learning reference of the same run
  propagator: ${propagator}
  adapt: null              # test-time adaptation per sequence (conf/adapt/ fields, e.g. {kind: first_mask}); null: off

jhmdb_val:
  _target_: vidcolor.lit.callbacks.JhmdbValidation
  root: ${paths.data_dir}/jhmdb-mini
  videos: null
  protocol: crw
  max_frames: null
  every_n_epochs: 1
  on_start: true
  keypoints: {encode: binary, decode: argmax}
  propagator: ${propagator}
  adapt: null
