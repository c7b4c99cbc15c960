# An exported embedder, ONNX (.onnx, run by onnxruntime: pip install -e '.[onnx]'): tracking runs on the exported programs, not the training code.
#   vidcolor export format=onnx out=DIR   then   vidcolor track embedder=onnx embedder.path=DIR ...
defaults:
  - /aliases/embedder
kind: onnx
path: ???            # a folder from `vidcolor export format=onnx` (its embedder.json declares input and stride)
                     # or your own ONNX file of a 2D frame network N C H W -> N D h w, declared below
input: gray          # your own file only: gray | rgb (src/vidcolor/inference.py, the input contract)
mean: null           # rgb: per-channel mean (null: ImageNet's)
std: null
stride: 8            # its output stride (h = ceil(H / stride))
