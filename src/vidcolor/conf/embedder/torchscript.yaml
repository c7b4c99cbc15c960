# An exported embedder, TorchScript (.pt): tracking runs on the exported programs, not the training code.
#   vidcolor export format=torchscript out=DIR   then   vidcolor track embedder=torchscript embedder.path=DIR ...
defaults:
  - /aliases/embedder
kind: torchscript
path: ???            # a folder from `vidcolor export format=torchscript` (its embedder.json declares input and stride)
                     # or your own TorchScript file of a 2D frame network N C H W -> N D h w, declared below
input: gray          # your own file only: gray | rgb (src/vidcolor/inference.py, the input contract)
mean: null           # rgb: per-channel mean (null: ImageNet's)
std: null
stride: 8            # its output stride (h = ceil(H / stride))
