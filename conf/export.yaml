# vidcolor export [ckpt=PATH] out=DIR: the embedding net as torch.export programs + a parity check on a real clip.
#   Then `vidcolor track ckpt=DIR ...` / `vidcolor eval ckpt=DIR ...` run on the exported programs.
defaults:
  - paths: default
  - hydra: default
  - _self_

ckpt: ${paths.default_model}   # default: the shipped model
out: ${paths.output_dir}/export
parity_video: ${paths.data_dir}/davis-mini/JPEGImages/480p/dog   # a real clip (a video file or a frame folder)
parity_frames: 4
parity_size: [256, 256]        # the paper preset's input size; null = as read
tolerance: 1.0e-4
