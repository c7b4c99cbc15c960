# vidcolor export [ckpt=PATH] [format=export|torchscript|onnx] out=DIR: the embedding net as exported programs + a
# parity check on a real clip. Then `vidcolor track embedder=FORMAT embedder.path=DIR ...` (or ckpt=DIR) and
# `vidcolor eval embedder=FORMAT embedder.path=DIR ...` run on the exported programs, not the training code.
defaults:
  - paths: default
  - hydra: default
  - _self_

ckpt: ${paths.default_model}   # default: the shipped model
format: export                 # export (torch.export, .pt2) | torchscript (.pt) | onnx (.onnx)
out: ${paths.output_dir}/export
parity_video: ${paths.data_dir}/davis-mini/JPEGImages/480p/dog   # a real clip (a video file or a frame folder)
parity_frames: 4
parity_size: [256, 256]        # the paper preset's input size; null = as read
tolerance: 1.0e-4
