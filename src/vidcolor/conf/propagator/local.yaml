# The paper's propagator restricted to a local square window (|dy|, |dx| <= 12 cells, i.e. +-96 px at stride 8) and
# top-10, for speed and to stop labels jumping to far-away look-alikes.
defaults:
  - paper
  - _self_

topk: 10
radius: 12
radius_shape: square
