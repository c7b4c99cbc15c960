# An exported embedder, torch.export programs (.pt2): tracking runs on the exported programs, not the training code.
#   vidcolor export format=export out=DIR   then   vidcolor track embedder=export embedder.path=DIR ...
defaults:
  - /aliases/embedder
kind: export
path: ???            # a folder from `vidcolor export format=export` (its embedder.json declares input and stride)
