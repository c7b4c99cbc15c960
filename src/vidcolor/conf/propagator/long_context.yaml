# The paper's propagator with a longer memory: frame 0 (the ground truth) always in context plus the 10 previous
# frames; each frame embedded once in its causal 4-frame clip (a 12-frame clip per target is too dear).
defaults:
  - paper
  - _self_

window: 10
keep_first: true
embed_mode: causal
