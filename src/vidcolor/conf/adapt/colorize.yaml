# adapt=colorize: conf/adapt/none.yaml holds every field and what it means.
defaults:
  - none
  - _self_

kind: colorize
