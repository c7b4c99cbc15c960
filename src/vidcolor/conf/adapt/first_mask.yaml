# adapt=first_mask: conf/adapt/none.yaml holds every field and what it means.
defaults:
  - none
  - _self_

kind: first_mask
