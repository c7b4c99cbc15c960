# The paper's propagator with the inference temperature chosen on davis-tune (never on the reported sequences)
# for the shipped model (assets/models/cpu_track): T = 0.05 (chosen at 300 iterations over 0.05-0.5 and
# paper/local/long_context/crw presets, confirmed at 900 and 1200; davis-tune J&F 31.0 vs 23.2 at the paper's 0.5
# with v1, 32.0 vs 27.3 with the shipped v2: assets/models/cpu_track/card.md).
# Stored in the shipped model (scripts/ship_model.py --preset cpu_track): every command runs it with this unless the
# command line gives propagator=NAME; also `track`'s default for models that store no preset.
defaults:
  - paper
  - _self_

temperature: 0.05
# With masks given on later frames too (corrections, davis.annotations=K): also propagate back from each later one,
# the two directions merged by distance (chosen on davis-tune, K = 3 uniform frames: J&F 45.4 vs 42.5 by confidence
# and 38.6 forward only; docs/annotations.md). One annotation on frame 0 is unchanged by it.
backward: distance
