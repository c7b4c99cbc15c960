# The paper's propagator with the inference temperature chosen on davis-tune (never on the reported sequences)
# for the shipped model (assets/models/cpu_track): T = 0.05 (davis-tune J&F 31.0 vs 23.2 at the paper's 0.5;
# chosen at 300 iterations over 0.05-0.5 and paper/local/long_context/crw presets, confirmed at 900 and 1200).
# Stored in the shipped model (scripts/ship_model.py --preset cpu_track): every command runs it with this unless the
# command line gives propagator=NAME; also `track`'s default for models that store no preset.
defaults:
  - paper
  - _self_

temperature: 0.05
