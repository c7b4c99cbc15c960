# The paper's propagator with the inference temperature chosen on davis-tune (never on the reported sequences)
# for the shipped model (assets/models/cpu_track): T = 0.05 (davis-tune J&F 25.9 vs 22.3 at the paper's 0.5).
# The default of `vidcolor track`; `eval` keeps the paper's preset unless told otherwise.
defaults:
  - paper
  - _self_

temperature: 0.05
