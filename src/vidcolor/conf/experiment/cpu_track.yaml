# @package _global_
# The CPU-scale recipe that makes tracking emerge here (issue 12's study; docs/STUDY.md "Making tracking emerge"): the
# cpu_emerge run (narrow net, batch 8, 256x256, kinetics-mini, ~2.5 s an iteration on 2 cores) plus the changes
# below, each a recipe option that is off in experiment=paper. Retrain the shipped model from scratch with
#   vidcolor train experiment=cpu_track hydra.run.dir=outputs/cpu_track
defaults:
  - cpu_emerge

data:
  clips_per_epoch: 2400     # validation (val/perplexity, val/shift_acc, ...) every 300 iterations
  target_shift: 0.25        # the target frame's own crop: moved by up to 1/4 of the references' crop ...
  target_scale: 0.15        # ... and scaled by up to 1.15, so "copy from the same place" is wrong
  photo_prob: 0.5           # half the clips: one frame of the clip under a known random motion (photo_clip)
model:
  net:
    coords: false           # no (x, y) location channels: position is not a feature
    temporal: false         # every frame embedded alone: a target's embedding carries nothing of its references
  match_weight: 1.0         # + the pointer's cross-entropy at the known match of those moved-photo clips
  radius: 6                 # training attention within +-6 cells (second screen: +3 J&F on davis-tune at 600 and 900)
trainer:
  max_steps: 900            # the shipped model (assets/models/cpu_track/card.md): 900 beat 1200 / 1500 on davis-tune;
                            # lr is constant, so a longer run resumed from a snapshot continues this one exactly
callbacks:
  model_checkpoint:
    every_n_train_steps: 100
  snapshots:
    every_n_train_steps: 300
